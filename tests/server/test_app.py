"""REST and websocket protocol through FastAPI's TestClient, on a fresh SQLite database per test."""

import json
import time

import pytest
from fastapi.testclient import TestClient

from server.__main__ import migrate, verify
from server.app import create_app
from server.config import Settings

SECRET = "test-secret"
AUTH = {"Authorization": f"Bearer {SECRET}"}


@pytest.fixture
def settings(database_url):
    settings = Settings(database_url=database_url, admin_secret=SECRET, grace_s=0.2)
    migrate(settings)
    return settings


@pytest.fixture
def client(settings):
    with TestClient(create_app(settings)) as client:
        yield client


def new_game(client, seats=("human", "human", "agent:greedy"), layout="cramped_room_3", horizon=5):
    response = client.post("/api/games", json={"layout": layout, "seats": list(seats), "horizon": horizon},
                           headers=AUTH)
    assert response.status_code == 200, response.text
    return response.json()


def hello(ws, token):
    ws.send_text(json.dumps({"type": "hello", "seat_token": token, "protocol_version": 1}))
    welcome = ws.receive_json()
    state = ws.receive_json()
    return welcome, state


def test_two_humans_and_an_agent_play_to_the_end_and_every_step_is_stored(client, settings):
    game = new_game(client)
    tokens = game["seat_tokens"]
    assert tokens[2] is None and all(tokens[:2])
    with client.websocket_connect("/ws") as a, client.websocket_connect("/ws") as b:
        welcome, state = hello(a, tokens[0])
        assert welcome["seat"] == 0 and welcome["seat_kinds"] == ["human", "human", "agent"]
        assert state["type"] == "state" and state["t"] == 0
        hello(b, tokens[1])
        for t in range(5):
            a.send_text(json.dumps({"type": "action", "t": t, "action": 4}))
            assert a.receive_json() == {"type": "ack", "t": t}
            b.send_text(json.dumps({"type": "action", "t": t, "action": 2}))
            assert b.receive_json() == {"type": "ack", "t": t}
            after = [a.receive_json(), b.receive_json()]
            assert [m["type"] for m in after] == ["state", "state"] and after[0]["t"] == t + 1
        final = [a.receive_json(), b.receive_json()]  # game over: the final state, then the result
        assert final[0] == final[1] and final[0]["type"] == "game_over"
        assert final[0]["score"] == 20 * final[0]["deliveries"] == after[0]["score"]
        assert after[0]["waiting_for"] == [] and after[0]["deliveries"] == final[0]["deliveries"]
    trajectory = client.get(f"/api/games/{game['game_id']}/trajectory", headers=AUTH).json()
    assert [s["t"] for s in trajectory["steps"]] == list(range(5)) and trajectory["status"] == "finished"
    assert trajectory["steps"][0]["sources"] == ["human", "human", "agent"]
    assert trajectory["steps"][0]["actions"][:2] == [4, 2]
    assert verify(settings) == 0


def test_errors_name_the_problem_and_leave_the_game_alone(client):
    game = new_game(client, seats=("human", "agent:greedy"), layout="cramped_room")
    with client.websocket_connect("/ws") as ws:
        hello(ws, game["seat_tokens"][0])
        for frame, code in [("not json", "malformed"), ('{"type": "dance"}', "unknown_type"),
                            ('{"type": "action", "t": 9, "action": 1}', "step_not_open"),
                            ('{"type": "action", "t": 0, "action": 8}', "malformed"),
                            ("x" * 5000, "frame_too_large"),
                            ('{"type": "hello", "seat_token": "a", "protocol_version": 1}', "malformed")]:
            ws.send_text(frame)
            reply = ws.receive_json()
            assert reply["type"] == "error" and reply["code"] == code, (frame[:30], reply)
        ws.send_text('{"type": "ping"}')
        assert ws.receive_json() == {"type": "pong"}
        ws.send_text('{"type": "action", "t": 0, "action": 4}')
        assert ws.receive_json() == {"type": "ack", "t": 0}
        assert ws.receive_json()["t"] == 1  # the next state comes after the ack
        ws.send_text('{"type": "action", "t": 0, "action": 4}')  # step 1 is open now
        assert ws.receive_json()["code"] == "step_not_open"
    steps = client.get(f"/api/games/{game['game_id']}/trajectory", headers=AUTH).json()["steps"]
    assert len(steps) == 1


@pytest.mark.parametrize(("token", "version", "code"), [("nope", 1, "bad_token"), ("real", 7, "bad_version"),
                                                        ("x" * 200, 1, "bad_hello"), ("x" * 5000, 1, "bad_hello")])
def test_bad_hello_is_refused(client, token, version, code):
    game = new_game(client, seats=("human", "agent:random"), layout="cramped_room")
    token = game["seat_tokens"][0] if token == "real" else token
    with client.websocket_connect("/ws") as ws:
        ws.send_text(json.dumps({"type": "hello", "seat_token": token, "protocol_version": version}))
        assert ws.receive_json()["code"] == code


def test_admin_routes_need_the_secret_and_validate_games(client, settings):
    assert client.get("/api/games").status_code == 401
    assert client.get("/api/games", headers={"Authorization": "Bearer wrong"}).status_code == 401
    bad = [({"layout": "nowhere", "seats": ["human", "human"]}, "unknown layout"),
           ({"layout": "cramped_room", "seats": ["human"]}, "has 2 seats"),
           ({"layout": "cramped_room", "seats": ["human", "agent:grееdy"]}, "unknown agent spec"),
           ({"layout": "cramped_room", "seats": ["human", "robot"]}, "expected 'human'")]
    for body, message in bad:
        response = client.post("/api/games", json=body, headers=AUTH)
        assert response.status_code == 422 and message in response.text
    assert client.get("/api/games", headers=AUTH).json() == []
    health = client.get("/healthz").json()
    assert health["database"] == "ok" and health["version"]


def test_admin_api_is_off_without_a_secret(tmp_path):
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'db.sqlite3'}", admin_secret=None)
    migrate(settings)
    with TestClient(create_app(settings)) as client:
        assert client.get("/api/games", headers=AUTH).status_code == 503


def test_reconnect_resumes_the_same_step_and_newer_tab_supersedes(client):
    game = new_game(client, seats=("human", "agent:greedy"), layout="cramped_room", horizon=10)
    token = game["seat_tokens"][0]
    with client.websocket_connect("/ws") as ws:
        hello(ws, token)
        ws.send_text('{"type": "action", "t": 0, "action": 4}')
        ws.receive_json()
        ws.receive_json()
    with client.websocket_connect("/ws") as first:
        _, state = hello(first, token)
        assert state["t"] == 1
        with client.websocket_connect("/ws") as second:
            hello(second, token)
            assert first.receive_json()["type"] == "superseded"
            second.send_text('{"type": "action", "t": 1, "action": 4}')
            assert second.receive_json()["type"] == "ack"


def test_a_restarted_server_resumes_from_the_database(settings):
    with TestClient(create_app(settings)) as client:
        game = new_game(client, seats=("human", "agent:greedy"), layout="forced_coordination", horizon=20)
        with client.websocket_connect("/ws") as ws:
            hello(ws, game["seat_tokens"][0])
            for t in range(3):
                ws.send_text(json.dumps({"type": "action", "t": t, "action": 5}))
                ws.receive_json()
                ws.receive_json()
    with TestClient(create_app(settings)) as client:  # a new process: nothing in memory
        with client.websocket_connect("/ws") as ws:
            _, state = hello(ws, game["seat_tokens"][0])
            assert state["t"] == 3
        steps = client.get(f"/api/games/{game['game_id']}/trajectory", headers=AUTH).json()["steps"]
        assert [s["t"] for s in steps] == [0, 1, 2]


def test_migrations_reach_head_and_match_the_models(database_url):
    from alembic import command
    from alembic.config import Config

    url = database_url
    config = Config("alembic.ini")
    config.set_main_option("sqlalchemy.url", url)
    config.attributes["configure_logger"] = False
    command.upgrade(config, "head")
    command.check(config)  # raises if the models and the migrations differ
    command.downgrade(config, "base")
    command.upgrade(config, "head")


def test_a_flooding_client_is_throttled_and_the_game_survives(client, settings):
    game = new_game(client, seats=("human", "agent:greedy"), layout="cramped_room", horizon=3)
    with client.websocket_connect("/ws") as ws:
        hello(ws, game["seat_tokens"][0])
        flood = int(4 * settings.rate_per_s)
        start = time.monotonic()
        for _ in range(flood):
            ws.send_text('{"type": "ping"}')
        replies = [ws.receive_json() for _ in range(flood)]
        elapsed = time.monotonic() - start  # the bucket refills while the server works through the flood
        kinds = [r["type"] if r["type"] != "error" else r["code"] for r in replies]
        assert set(kinds) == {"pong", "rate_limited"}
        assert kinds.count("pong") <= 2 * settings.rate_per_s + settings.rate_per_s * elapsed + 1
    with client.websocket_connect("/ws") as ws:  # the game goes on
        _, state = hello(ws, game["seat_tokens"][0])
        ws.send_text('{"type": "action", "t": 0, "action": 4}')
        assert ws.receive_json() == {"type": "ack", "t": 0}


def test_shipped_policies_are_warmed_up_at_start(client):
    assert any("agents/zoo" in spec for spec in client.app.state.warmed)



def test_a_server_game_s_agents_act_as_in_the_same_seeded_game_played_offline(client):
    """The server seeds a game's agents as `agents.match` does (`agent_seed`): its stored actions are reproducible."""
    from agents.match import play_games
    from agents.policy import Agent
    from agents.specs import load_agent
    from overcooked.enums import Action
    from overcooked.layouts import get_layout
    from overcooked.rules import RulesConfig
    from server.models import Game

    class Stay(Agent):
        def act(self, history):
            return int(Action.STAY)

    game = new_game(client, seats=("human", "agent:random"), layout="cramped_room", horizon=6)
    with client.app.state.sessions() as db:  # a study game's seed, before its room is built on the first hello
        db.get(Game, game["game_id"]).seed = seed = 7
        db.commit()
    with client.websocket_connect("/ws") as ws:
        hello(ws, game["seat_tokens"][0])
        for t in range(6):
            ws.send_text(json.dumps({"type": "action", "t": t, "action": int(Action.STAY)}))
            while ws.receive_json()["type"] not in ("state", "game_over"):
                pass
    trajectory = client.get(f"/api/games/{game['game_id']}/trajectory", headers=AUTH).json()
    stored = [step["actions"][1] for step in trajectory["steps"]]
    (offline,) = play_games(get_layout("cramped_room"), [[Stay(), load_agent("random")]],
                            rules=RulesConfig(horizon=6), seeds=[seed])
    assert stored == [joint[1] for joint in offline.history.actions]
