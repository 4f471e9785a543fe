"""LLM partners against a real OpenAI-compatible HTTP server on the loopback interface, with scripted replies."""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import replace
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest

from agents.llm import LLMAgent, LLMClient, LLMConfigError, LLMSettings, cache_key, render_state
from agents.match import play_game
from agents.policy import History
from agents.specs import AgentSpecError, load_agent
from overcooked.enums import Action
from overcooked.layouts import get_layout
from overcooked.rules import RulesConfig
from overcooked.snapshot import to_snapshot
from overcooked.state import reset

CRAMPED = get_layout("cramped_room")
Script = Callable[[dict, int], tuple[int, str, float]]
"""(request body, request number) -> (HTTP status, reply text, delay before answering [s])."""


class FakeEndpoint:
    """/v1/chat/completions on 127.0.0.1, answering from a script; counts requests and the most in flight."""

    def __init__(self, script: Script, models: list[str] | None = None) -> None:
        """`models`: what GET /v1/models lists (None: no such route, as some servers)."""
        self.script, self.bodies, self.in_flight, self.most_in_flight = script, [], 0, 0
        self.models = models
        self.lock = threading.Lock()
        endpoint = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args) -> None:
                pass

            def do_GET(self) -> None:
                if endpoint.models is None or self.path != "/v1/models":
                    self.send_error(404)
                    return
                data = json.dumps({"object": "list", "data": [{"id": m, "object": "model", "created": 0,
                                                               "owned_by": "test"} for m in endpoint.models]})
                self.send_response(200)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                self.wfile.write(data.encode())

            def do_POST(self) -> None:
                body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
                with endpoint.lock:
                    number = len(endpoint.bodies)
                    endpoint.bodies.append(body)
                    endpoint.in_flight += 1
                    endpoint.most_in_flight = max(endpoint.most_in_flight, endpoint.in_flight)
                counted = True
                try:
                    status, text, delay = endpoint.script(body, number)
                    time.sleep(delay)
                    if status != 200:
                        payload = {"error": {"message": "scripted failure", "type": "server_error"}}
                    else:
                        payload = {"id": f"c{number}", "object": "chat.completion", "created": 0,
                                   "model": body["model"],
                                   "choices": [{"index": 0, "finish_reason": "stop",
                                                "message": {"role": "assistant", "content": text}}],
                                   "usage": {"prompt_tokens": 100, "completion_tokens": 1, "total_tokens": 101}}
                    data = json.dumps(payload).encode()
                    with endpoint.lock:  # no longer in flight once the reply starts: the client may send again
                        endpoint.in_flight -= 1
                        counted = False
                    self.send_response(status)
                    self.send_header("Content-Type", "application/json")
                    self.send_header("Content-Length", str(len(data)))
                    self.end_headers()
                    self.wfile.write(data)
                except (BrokenPipeError, ConnectionResetError):  # the client gave up (a timeout test)
                    pass
                finally:
                    if counted:
                        with endpoint.lock:
                            endpoint.in_flight -= 1

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)
        self.thread.start()
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}/v1"

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()


@pytest.fixture
def endpoint() -> Iterator[Callable[[Script], FakeEndpoint]]:
    made: list[FakeEndpoint] = []

    def make(script: Script) -> FakeEndpoint:
        made.append(FakeEndpoint(script))
        return made[-1]

    yield make
    for server in made:
        server.close()


def _settings(url: str | None, **changes) -> LLMSettings:
    base = LLMSettings(base_url=url, model="scripted-model", timeout_s=5.0, retries=2, backoff_s=0.01,
                       rate_per_s=1000.0)
    return replace(base, **changes)


def _agent(client: LLMClient, persona: str = "agreeable", seat: int = 0) -> LLMAgent:
    agent = LLMAgent(persona, client)
    agent.reset(layout=CRAMPED, seat=seat, n_agents=2, seed=0, rules=RulesConfig())
    return agent


def _history() -> History:
    return History(snapshots=[to_snapshot(CRAMPED, reset(CRAMPED, 1), RulesConfig())])


def test_a_valid_reply_is_played_and_the_request_carries_manual_persona_and_state(endpoint):
    server = endpoint(lambda body, n: (200, " West\n", 0.0))
    client = LLMClient(_settings(server.url))
    assert _agent(client, "neurotic").act(_history()) == Action.WEST
    (body,) = server.bodies
    system, user = body["messages"]
    assert body["model"] == "scripted-model" and body["temperature"] == 0.0 and body["max_tokens"] == 8
    assert "Answer with exactly one word" in system["content"] and "Your personality: neurotic" in system["content"]
    assert "You are chef 1" in user["content"] and "Steps left: 400 of 400." in user["content"]
    stats = client.stats.to_dict()
    assert (stats["calls"], stats["prompt_tokens"], stats["completion_tokens"], stats["invalid"]) == (1, 100, 1, 0)
    assert stats["latency_s"]["p50"] > 0
    client.close()


def test_a_reply_that_is_not_one_action_word_plays_stay_and_is_counted(endpoint):
    server = endpoint(lambda body, n: (200, "I will go north.", 0.0))
    client = LLMClient(_settings(server.url))
    assert _agent(client).act(_history()) == Action.STAY
    assert (client.stats.invalid, client.stats.failures, len(server.bodies)) == (1, 0, 1)
    client.close()


def test_failures_are_retried_with_backoff_then_given_up(endpoint):
    flaky = endpoint(lambda body, n: (500, "", 0.0) if n < 2 else (200, "interact", 0.0))
    client = LLMClient(_settings(flaky.url, retries=3))
    assert _agent(client).act(_history()) == Action.INTERACT
    assert (len(flaky.bodies), client.stats.retries, client.stats.failures) == (3, 2, 0)
    client.close()
    down = endpoint(lambda body, n: (503, "", 0.0))
    client = LLMClient(_settings(down.url, retries=1))
    assert _agent(client).act(_history()) == Action.STAY
    assert (len(down.bodies), client.stats.failures) == (2, 1)
    client.close()


def test_a_slow_endpoint_times_out_and_plays_stay(endpoint):
    server = endpoint(lambda body, n: (200, "north", 1.0))
    client = LLMClient(_settings(server.url, timeout_s=0.2, retries=1))
    assert _agent(client).act(_history()) == Action.STAY  # the reply would have been north, had it been waited for
    assert client.stats.failures == 1 and client.stats.calls == 2 and not client.stats.latencies_s
    client.close()


def test_games_of_many_agents_are_asked_concurrently_within_the_limit(endpoint):
    server = endpoint(lambda body, n: (200, "stay", 0.3))
    client = LLMClient(_settings(server.url))
    agents = [_agent(client) for _ in range(8)]
    assert LLMAgent.act_batch(agents, [_history()] * 8) == [Action.STAY] * 8
    assert server.most_in_flight >= 4  # the games were asked at once, not one after another (serial: 1)
    client.close()
    limited = endpoint(lambda body, n: (200, "stay", 0.1))
    client = LLMClient(_settings(limited.url, max_concurrent=2))
    LLMAgent.act_batch([_agent(client) for _ in range(6)], [_history()] * 6)
    assert limited.most_in_flight == 2
    client.close()


def test_the_token_budget_stops_new_calls(endpoint):
    server = endpoint(lambda body, n: (200, "north", 0.0))
    client = LLMClient(_settings(server.url, token_budget=150))
    agent = _agent(client)
    history = _history()
    assert agent.act(history) == Action.NORTH  # 101 tokens spent
    agent.reset(layout=CRAMPED, seat=1, n_agents=2, seed=0, rules=RulesConfig())  # a new prompt: not cached
    assert agent.act(history) == Action.NORTH  # 202 tokens spent
    history.append([0, 0], history.snapshots[0] | {"timestep": 1})
    assert agent.act(history) == Action.STAY
    assert (client.stats.over_budget, len(server.bodies)) == (1, 2)
    client.close()


def test_a_cached_evaluation_replays_the_same_game_offline(endpoint, tmp_path):
    words = ["north", "south", "east", "west", "interact", "stay"]
    server = endpoint(lambda body, n: (200, words[n % len(words)], 0.0))
    cache = tmp_path / "replies.jsonl"
    online = LLMClient(_settings(server.url, cache=cache))
    first = play_game(CRAMPED, [LLMAgent("agreeable", online), LLMAgent("extraverted", online)],
                      rules=RulesConfig(horizon=6))
    online.close()
    assert len(server.bodies) == 12 and len(cache.read_text().splitlines()) == 12
    offline = LLMClient(_settings(None, cache=cache))
    second = play_game(CRAMPED, [LLMAgent("agreeable", offline), LLMAgent("extraverted", offline)],
                       rules=RulesConfig(horizon=6))
    assert second.history.actions == first.history.actions and len(server.bodies) == 12
    assert (offline.stats.cache_hits, offline.stats.calls) == (12, 0)
    offline.close()


def test_the_spec_grammar_builds_llm_agents_from_the_environment(endpoint, monkeypatch):
    server = endpoint(lambda body, n: (200, "east", 0.0))
    monkeypatch.setenv("IBTS_LLM_BASE_URL", server.url)
    monkeypatch.setenv("IBTS_LLM_MODEL", "scripted-model")
    agent = load_agent("llm:extraverted")
    assert isinstance(agent, LLMAgent) and agent.persona == "extraverted"
    agent.reset(layout=CRAMPED, seat=1, n_agents=2, seed=0, rules=RulesConfig())
    assert agent.act(_history()) == Action.EAST
    with pytest.raises(AgentSpecError, match="unknown persona 'grumpy'; known: agreeable, extraverted, neurotic"):
        load_agent("llm:grumpy")
    monkeypatch.delenv("IBTS_LLM_MODEL")
    with pytest.raises(AgentSpecError, match="IBTS_LLM_MODEL is not set"):
        load_agent("llm:agreeable")
    with pytest.raises(LLMConfigError, match="IBTS_LLM_BASE_URL is not set"):
        LLMSettings.from_env({"IBTS_LLM_MODEL": "m"})


def test_a_model_the_server_does_not_list_is_refused_before_any_game():
    server = FakeEndpoint(lambda body, n: (200, "stay", 0.0), models=["smollm2-135m-instruct"])
    try:
        with pytest.raises(LLMConfigError, match="IBTS_LLM_MODEL='scripted-model' is not served at .* it serves "
                                                  "smollm2-135m-instruct"):
            LLMClient(_settings(server.url))
        client = LLMClient(_settings(server.url, model="smollm2-135m-instruct"))
        assert _agent(client).act(_history()) == Action.STAY and len(server.bodies) == 1
        client.close()
    finally:
        server.close()


def test_settings_refuse_bad_numbers():
    with pytest.raises(ValueError, match="IBTS_LLM_TIMEOUT_S='soon' is not a float"):
        LLMSettings.from_env({"IBTS_LLM_MODEL": "m", "IBTS_LLM_BASE_URL": "http://x/v1", "IBTS_LLM_TIMEOUT_S": "soon"})
    settings = LLMSettings.from_env({"IBTS_LLM_MODEL": "m", "IBTS_LLM_CACHE": "/tmp/c.jsonl",
                                     "IBTS_LLM_TOKEN_BUDGET": "5000"})
    assert settings.base_url is None and settings.token_budget == 5000


@pytest.mark.parametrize(("constrain", "field", "value"), [
    ("grammar", "grammar", 'root ::= "north" | "south" | "east" | "west" | "stay" | "interact"'),
    ("guided_choice", "guided_choice", ["north", "south", "east", "west", "stay", "interact"]),
])
def test_a_constrained_request_asks_the_server_for_one_action_word(endpoint, constrain, field, value):
    server = endpoint(lambda body, n: (200, "Interact.", 0.0))
    client = LLMClient(_settings(server.url, constrain=constrain))
    assert _agent(client).act(_history()) == Action.INTERACT  # a final full stop is no reason to stay put
    assert server.bodies[0][field] == value
    plain = LLMClient(_settings(server.url))
    _agent(plain).act(_history())
    assert field not in server.bodies[1]
    assert cache_key("m", [], client.settings.sampling()) != cache_key("m", [], plain.settings.sampling())
    client.close()
    plain.close()
    with pytest.raises(ValueError, match="IBTS_LLM_CONSTRAIN='json': use one of grammar, guided_choice"):
        LLMSettings.from_env({"IBTS_LLM_MODEL": "m", "IBTS_LLM_BASE_URL": "http://x/v1", "IBTS_LLM_CONSTRAIN": "json"})


def test_the_state_text_names_chefs_pots_counters_and_time():
    layout = get_layout("forced_coordination")
    rules = RulesConfig(horizon=60)
    snapshot = to_snapshot(layout, reset(layout, 1), rules)
    snapshot["players"][1]["held"] = {"name": "onion"}
    snapshot["pots"][0].update(status="cooking", num_onions=3, cooking_tick=5, cook_time_remaining=15)
    snapshot["counter_objects"] = [{"pos": [2, 1], "name": "dish"}]
    snapshot["timestep"] = 10
    history = History(snapshots=[snapshot], actions=[[Action.EAST, Action.WEST]])
    text = render_state(layout, snapshot, 0, history, rules)
    assert "  XXXPX\n  O X1P\n  O2X X" in text
    assert "You are chef 1 at (3, 1), facing north (towards a pot), holding nothing." in text
    assert "Chef 2 at (1, 2), facing north (towards open floor), holding an onion; last action: west." in text
    assert "Pot at (3, 0): 3 onions cooking, ready in 15 steps." in text and "Pot at (4, 1): empty." in text
    assert "On counters: a dish at (2, 1)." in text and "Steps left: 50 of 60." in text
