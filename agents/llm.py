"""LLM partners: one seat played by an OpenAI-compatible chat-completions endpoint (spec `llm:<persona>`).

Each step the agent sends the shared game manual and its persona (`agents/prompts/*.md`, our wording of
the paper's synthetic-partner design) as the system message and a text rendering of the state as the
user message, and plays the one action word of the reply. Settings come from the environment
(`LLMSettings.from_env`):

    IBTS_LLM_BASE_URL     endpoint, e.g. https://api.openai.com/v1 or a local vLLM / llama.cpp server
    IBTS_LLM_MODEL        model name
    IBTS_LLM_API_KEY      key (local servers take any)
    IBTS_LLM_CACHE        response cache file (JSON lines); with no base URL, play from the cache alone
    IBTS_LLM_TOKEN_BUDGET spending cap: prompt + completion tokens of one process's uncached calls
    IBTS_LLM_TIMEOUT_S, IBTS_LLM_RETRIES, IBTS_LLM_MAX_CONCURRENT, IBTS_LLM_RATE_PER_S, IBTS_LLM_TEMPERATURE
    IBTS_LLM_CONSTRAIN    limit the reply to the six action words where the server can: "grammar" (llama.cpp's
                          servers: a GBNF grammar), "guided_choice" (vLLM); unset: plain chat completions

A reply that is not exactly one action word, a call that still fails after its retries (timeouts and
API errors are retried with exponential backoff), and a call refused by the token budget all play STAY
and are counted in `LLMClient.stats`, with every call's latency and token use.

The cache maps (model, messages, sampling settings) to the reply, so a rerun with the same cache file
replays the same games without an endpoint; the file can be shipped beside a result. Agents sharing a
client act together (`batch_key`): `act_batch` asks for all of their games at once, concurrently on the
client's event loop, within `max_concurrent` requests in flight and `rate_per_s` request starts.
"""

from __future__ import annotations

import asyncio
import hashlib
import json
import logging
import os
import threading
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from agents.policy import History
from overcooked.enums import Action
from overcooked.layouts import Layout
from overcooked.rules import RulesConfig

log = logging.getLogger(__name__)

ACTION_WORDS = ("north", "south", "east", "west", "stay", "interact")
"""The reply words, in action-index order (`overcooked.enums.Action`)."""
PROMPTS = Path(__file__).parent / "prompts"
PERSONAS = tuple(sorted(p.stem for p in PROMPTS.glob("*.md") if p.stem != "manual"))
_FACING = ("north", "south", "east", "west")
_TERRAIN = {" ": "open floor", "X": "a counter", "O": "an onion dispenser", "D": "a dish dispenser", "P": "a pot",
            "S": "a serving counter"}


CONSTRAINTS = ("", "grammar", "guided_choice")
"""`IBTS_LLM_CONSTRAIN` values: none, llama.cpp's GBNF grammar, vLLM's guided choice."""


class LLMConfigError(ValueError):
    """Settings that cannot make an LLM agent; the message names the setting."""


@dataclass(frozen=True)
class LLMSettings:
    """How to reach the model, and the limits of one evaluation."""

    base_url: str | None
    """None: offline, every reply must come from the cache."""
    model: str
    api_key: str = "none"
    timeout_s: float = 30.0
    retries: int = 3
    """Attempts after the first for a timeout, connection error or API error."""
    backoff_s: float = 0.5
    """First retry delay; doubled for each further retry [s]."""
    temperature: float = 0.0
    max_tokens: int = 8
    max_concurrent: int = 16
    rate_per_s: float = 50.0
    """Request starts per second at most."""
    cache: Path | None = None
    token_budget: int | None = None
    constrain: str = ""
    """"grammar" (llama.cpp) or "guided_choice" (vLLM): the server may only write one action word; "": no limit."""

    def sampling(self) -> dict[str, Any]:
        """The request's settings beside the messages (and part of its cache key)."""
        out: dict[str, Any] = {"temperature": self.temperature, "max_tokens": self.max_tokens}
        if self.constrain == "grammar":
            out["extra_body"] = {"grammar": "root ::= " + " | ".join(f'"{word}"' for word in ACTION_WORDS)}
        elif self.constrain == "guided_choice":
            out["extra_body"] = {"guided_choice": list(ACTION_WORDS)}
        return out

    @classmethod
    def from_env(cls, env: dict[str, str] | None = None) -> LLMSettings:
        env = dict(os.environ if env is None else env)
        base_url, model, cache = env.get("IBTS_LLM_BASE_URL"), env.get("IBTS_LLM_MODEL"), env.get("IBTS_LLM_CACHE")
        if not model:
            raise LLMConfigError("IBTS_LLM_MODEL is not set: name the model the LLM partners use")
        if not base_url and not cache:
            raise LLMConfigError("IBTS_LLM_BASE_URL is not set (and no IBTS_LLM_CACHE to replay from): "
                                 "give the OpenAI-compatible endpoint, e.g. http://127.0.0.1:8080/v1")

        def number(name: str, default: float, kind: type = float) -> Any:
            try:
                value = kind(env[name]) if name in env else default
            except ValueError:
                raise LLMConfigError(f"{name}={env[name]!r} is not a {kind.__name__}") from None
            if value is not None and value < 0:
                raise LLMConfigError(f"{name} must not be negative, got {value}")
            return value

        budget = env.get("IBTS_LLM_TOKEN_BUDGET")
        constrain = env.get("IBTS_LLM_CONSTRAIN", "")
        if constrain not in CONSTRAINTS:
            raise LLMConfigError(f"IBTS_LLM_CONSTRAIN={constrain!r}: use one of {', '.join(CONSTRAINTS[1:])} "
                                 "(or leave it unset)")
        return cls(constrain=constrain, base_url=base_url or None, model=model,
                   api_key=env.get("IBTS_LLM_API_KEY", "none"),
                   timeout_s=number("IBTS_LLM_TIMEOUT_S", 30.0), retries=number("IBTS_LLM_RETRIES", 3, int),
                   temperature=number("IBTS_LLM_TEMPERATURE", 0.0),
                   max_concurrent=max(1, number("IBTS_LLM_MAX_CONCURRENT", 16, int)),
                   rate_per_s=number("IBTS_LLM_RATE_PER_S", 50.0), cache=Path(cache) if cache else None,
                   token_budget=number("IBTS_LLM_TOKEN_BUDGET", 0, int) if budget else None)


def system_prompt(persona: str) -> str:
    """The game manual followed by one persona's profile."""
    if persona not in PERSONAS:
        raise LLMConfigError(f"unknown persona {persona!r}; known: {', '.join(PERSONAS)}")
    return (PROMPTS / "manual.md").read_text().strip() + "\n\n" + (PROMPTS / f"{persona}.md").read_text().strip()


def parse_action(text: str | None) -> int | None:
    """The action index of a reply that is one action word, or None.

    Case, surrounding space, quotes, backticks and a final full stop do not matter (real models write them).

    Examples:
        >>> parse_action(" North "), parse_action("interact"), parse_action("`Interact.`"), parse_action("go north")
        (0, 5, 5, None)
    """
    word = (text or "").strip().strip("`'\"*").rstrip(".!").strip().lower()
    return ACTION_WORDS.index(word) if word in ACTION_WORDS else None


def _held(held: dict[str, Any] | None) -> str:
    if held is None:
        return "nothing"
    return {"onion": "an onion", "dish": "a dish", "soup": "a soup (ready to serve)"}[held["name"]]


def render_state(layout: Layout, snapshot: dict[str, Any], seat: int, history: History, rules: RulesConfig) -> str:
    """The state as the model reads it: grid, chefs (facing, held item, last action), pots, counters, time."""
    rows = [list(row) for row in layout.terrain_rows()]
    for k, player in enumerate(snapshot["players"]):
        x, y = player["pos"]
        rows[y][x] = str(k + 1)
    lines = ["Kitchen (x grows to the east, y to the south; digits are chefs, X counters, O onions, D dishes, "
             "P pots, S serving):"]
    lines += ["  " + "".join(row) for row in rows]
    last = history.actions[-1] if history.actions else None
    for k, player in enumerate(snapshot["players"]):
        x, y = player["pos"]
        dx, dy = ((0, -1), (0, 1), (1, 0), (-1, 0))[player["orient"]]
        ahead = layout.terrain_rows()[y + dy][x + dx] if 0 <= y + dy < layout.height and 0 <= x + dx < layout.width \
            else "X"
        who = "You are chef" if k == seat else "Chef"
        text = (f"{who} {k + 1} at ({x}, {y}), facing {_FACING[player['orient']]} "
                f"(towards {_TERRAIN.get(ahead, 'a counter')}), holding {_held(player['held'])}")
        if k != seat and last is not None:
            text += f"; last action: {ACTION_WORDS[last[k]]}"
        lines.append(text + ".")
    for pot in snapshot["pots"]:
        x, y = pot["pos"]
        if pot["status"] == "empty":
            state = "empty"
        elif pot["status"] == "idle":
            state = f"{pot['num_onions']} onion{'s' if pot['num_onions'] > 1 else ''}, waiting for 3"
        elif pot["status"] == "cooking":
            state = f"3 onions cooking, ready in {pot['cook_time_remaining']} steps"
        else:
            state = "soup ready: bring a dish"
        lines.append(f"Pot at ({x}, {y}): {state}.")
    items = [f"{_held(obj)} at ({obj['pos'][0]}, {obj['pos'][1]})" for obj in snapshot["counter_objects"]]
    lines.append("On counters: " + ("; ".join(items) if items else "nothing") + ".")
    lines.append(f"Steps left: {rules.horizon - snapshot['timestep']} of {rules.horizon}.")
    lines.append("Your action (one word):")
    return "\n".join(lines)


def cache_key(model: str, messages: Sequence[dict[str, str]], sampling: dict[str, Any]) -> str:
    payload = json.dumps({"model": model, "messages": list(messages), "sampling": sampling}, sort_keys=True)
    return hashlib.sha256(payload.encode()).hexdigest()


class ResponseCache:
    """Replies by request key, kept in a JSON-lines file that only grows (one line per new reply)."""

    def __init__(self, path: Path | None) -> None:
        self.path, self.replies, self.lock = path, {}, threading.Lock()
        if path is not None and path.exists():
            for number, line in enumerate(path.read_text().splitlines(), start=1):
                try:
                    record = json.loads(line)
                    self.replies[record["key"]] = record["reply"]
                except (json.JSONDecodeError, KeyError, TypeError) as error:
                    raise LLMConfigError(f"{path}:{number}: not a cache record: {error}") from None

    def get(self, key: str) -> str | None:
        return self.replies.get(key)

    def put(self, key: str, model: str, reply: str) -> None:
        with self.lock:
            self.replies[key] = reply
            if self.path is not None:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                with open(self.path, "a") as handle:
                    handle.write(json.dumps({"key": key, "model": model, "reply": reply}) + "\n")


@dataclass
class LLMStats:
    """What an evaluation's calls cost and how they went."""

    requests: int = 0
    """Actions asked for (cached or not)."""
    cache_hits: int = 0
    calls: int = 0
    """HTTP requests sent, retries included."""
    retries: int = 0
    failures: int = 0
    """Actions that got no reply after every retry (played as STAY)."""
    invalid: int = 0
    """Replies that were not one action word (played as STAY)."""
    over_budget: int = 0
    """Actions refused because the token budget was spent (played as STAY)."""
    truncated: int = 0
    """Replies cut by `max_tokens` (finish reason "length"): the model had more to say than one word."""
    prompt_tokens: int = 0
    completion_tokens: int = 0
    latencies_s: list[float] = field(default_factory=list)
    replies: dict[str, int] = field(default_factory=dict)
    """How often each reply text came back (cached or not), as the model wrote it."""

    def to_dict(self) -> dict[str, Any]:
        out = {k: v for k, v in asdict(self).items() if k not in ("latencies_s", "replies")}
        answered = self.requests - self.failures - self.over_budget
        out["invalid_rate"] = self.invalid / answered if answered else None
        if self.latencies_s:
            out["latency_s"] = {"mean": float(np.mean(self.latencies_s)),
                                **{f"p{q}": float(np.percentile(self.latencies_s, q)) for q in (50, 95, 99)}}
        out["replies"] = dict(sorted(self.replies.items(), key=lambda kv: (-kv[1], kv[0])))
        return out


class LLMClient:
    """One endpoint, its cache and its limits, with a private event loop so any thread can ask."""

    def __init__(self, settings: LLMSettings) -> None:
        self.settings, self.stats, self.cache = settings, LLMStats(), ResponseCache(settings.cache)
        self.loop = asyncio.new_event_loop()
        self.thread = threading.Thread(target=self.loop.run_forever, name="llm-client", daemon=True)
        self.thread.start()
        self.api: Any = None
        self.slots: asyncio.Semaphore | None = None
        self.next_start = 0.0
        asyncio.run_coroutine_threadsafe(self._open(), self.loop).result()

    async def _open(self) -> None:
        self.slots = asyncio.Semaphore(self.settings.max_concurrent)
        if self.settings.base_url:
            from openai import AsyncOpenAI  # the `llm` extra; only needed when an endpoint is configured

            self.api = AsyncOpenAI(base_url=self.settings.base_url, api_key=self.settings.api_key,
                                   timeout=self.settings.timeout_s, max_retries=0)
            await self._check_model()

    async def _check_model(self) -> None:
        """Refuse a model the server does not list.

        llama.cpp's servers answer under any model name, so without this check a result could name a model that
        never played. A server without `/models` is not checked.
        """
        try:
            listed = [m.id async for m in await self.api.models.list()]
        except Exception as error:  # noqa: BLE001 - no model list (or no server yet): the first call will tell
            log.info("no model list from %s (%s); IBTS_LLM_MODEL is not checked", self.settings.base_url, error)
            return
        if listed and self.settings.model not in listed:
            raise LLMConfigError(f"IBTS_LLM_MODEL={self.settings.model!r} is not served at {self.settings.base_url}; "
                                 f"it serves {', '.join(listed)}")

    def ask_many(self, conversations: Sequence[list[dict[str, str]]]) -> list[str | None]:
        """One reply (or None when there is none) per conversation, all asked concurrently."""
        async def gather() -> list[str | None]:
            return list(await asyncio.gather(*(self._ask(messages) for messages in conversations)))

        return asyncio.run_coroutine_threadsafe(gather(), self.loop).result()

    async def _pace(self) -> None:
        if self.settings.rate_per_s <= 0:
            return
        now = self.loop.time()
        start = max(now, self.next_start)
        self.next_start = start + 1.0 / self.settings.rate_per_s
        await asyncio.sleep(start - now)

    async def _ask(self, messages: list[dict[str, str]]) -> str | None:
        settings, stats = self.settings, self.stats
        stats.requests += 1
        key = cache_key(settings.model, messages, settings.sampling())
        cached = self.cache.get(key)
        if cached is not None:
            stats.cache_hits += 1
            stats.replies[cached] = stats.replies.get(cached, 0) + 1
            return cached
        if self.api is None:  # offline: the cache is all there is
            stats.failures += 1
            return None
        if settings.token_budget is not None and stats.prompt_tokens + stats.completion_tokens >= settings.token_budget:
            stats.over_budget += 1
            return None
        assert self.slots is not None
        for attempt in range(settings.retries + 1):
            if attempt:
                stats.retries += 1
                await asyncio.sleep(settings.backoff_s * 2 ** (attempt - 1))
            async with self.slots:
                await self._pace()
                stats.calls += 1
                started = time.perf_counter()
                try:
                    reply = await self.api.chat.completions.create(
                        model=settings.model, messages=messages, **settings.sampling())
                except Exception as error:  # openai's APIError family, timeouts, refused connections
                    log.warning("LLM call failed (attempt %d of %d): %s", attempt + 1, settings.retries + 1, error)
                    continue
                stats.latencies_s.append(time.perf_counter() - started)
            if reply.usage is not None:
                stats.prompt_tokens += reply.usage.prompt_tokens
                stats.completion_tokens += reply.usage.completion_tokens
            text = reply.choices[0].message.content if reply.choices else None
            if text is None:
                continue
            if reply.choices[0].finish_reason == "length":
                stats.truncated += 1
            self.cache.put(key, settings.model, text)
            stats.replies[text] = stats.replies.get(text, 0) + 1
            return str(text)
        stats.failures += 1
        return None

    def close(self) -> None:
        async def shut() -> None:
            if self.api is not None:
                await self.api.close()

        asyncio.run_coroutine_threadsafe(shut(), self.loop).result()
        self.loop.call_soon_threadsafe(self.loop.stop)
        self.thread.join(timeout=5)


_CLIENTS: dict[LLMSettings, LLMClient] = {}
_CLIENTS_LOCK = threading.Lock()


def shared_client(settings: LLMSettings) -> LLMClient:
    """One client per settings in a process, so every LLM agent of an evaluation shares limits and cache."""
    with _CLIENTS_LOCK:
        if settings not in _CLIENTS:
            _CLIENTS[settings] = LLMClient(settings)
        return _CLIENTS[settings]


class LLMAgent:
    """A seat played by a persona-conditioned LLM, one chat completion per step."""

    is_remote = True
    """It waits on a network call, not a core: the server runs it on threads of its own (`server.inference`)."""

    def __init__(self, persona: str, client: LLMClient) -> None:
        self.persona, self.client = persona, client
        self.system = system_prompt(persona)

    def reset(self, *, layout: Layout, seat: int, n_agents: int, seed: int, rules: RulesConfig) -> None:
        self.layout, self.seat, self.rules = layout, seat, rules

    def messages(self, history: History) -> list[dict[str, str]]:
        state = render_state(self.layout, history.snapshots[-1], self.seat, history, self.rules)
        return [{"role": "system", "content": self.system}, {"role": "user", "content": state}]

    def batch_key(self) -> tuple[object, ...]:
        return ("llm", id(self.client))

    def act(self, history: History) -> int:
        return type(self).act_batch([self], [history])[0]

    @staticmethod
    def act_batch(agents: list[LLMAgent], histories: list[History]) -> list[int]:
        """Every agent's action, its game's request sent with all the others at once."""
        client = agents[0].client
        replies = client.ask_many([agent.messages(history) for agent, history in zip(agents, histories, strict=True)])
        actions = []
        for reply in replies:
            action = parse_action(reply)
            if action is None and reply is not None:
                client.stats.invalid += 1
            actions.append(int(Action.STAY) if action is None else action)
        return actions


def load_llm(persona: str) -> LLMAgent:
    """The `agents.specs` loader for `llm:<persona>`, with settings from the environment."""
    return LLMAgent(persona, shared_client(LLMSettings.from_env()))
