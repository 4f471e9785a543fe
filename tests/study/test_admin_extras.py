"""The admin login's rate limit, the replay list and replay data, and the monitor's view of finished games."""

import io
import json
import zipfile

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import select

from server import messages
from server.__main__ import migrate
from server.app import create_app
from server.config import Settings
from server.deps import LoginLimiter
from server.models import AdminAction
from study.protocol import DEMO_CONFIG

SECRET = "test-secret"
AUTH = {"Authorization": f"Bearer {SECRET}"}


@pytest.fixture
def client(tmp_path):
    config = tmp_path / "study.toml"  # 2-step block and practice games, so a test plays one through
    config.write_text(DEMO_CONFIG.read_text().replace("horizon = 60", "horizon = 2"))
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'db.sqlite3'}", admin_secret=SECRET, study_config=config)
    migrate(settings)
    with TestClient(create_app(settings)) as client:
        yield client


def other(client, host="10.0.0.2"):
    """A client of the same app from another address."""
    return TestClient(client.app, client=(host, 50000))


def test_wrong_secrets_are_limited_per_address_then_429_with_retry_after(client):
    for _ in range(5):
        assert client.post("/api/admin/login", json={"secret": "guess"}).status_code == 401
    limited = client.post("/api/admin/login", json={"secret": SECRET})  # even the right one: nothing to learn
    assert limited.status_code == 429
    assert 0 < int(limited.headers["Retry-After"]) <= 60 and "try again in" in limited.json()["detail"]
    assert other(client).post("/api/admin/login", json={"secret": SECRET}).status_code == 200
    with client.app.state.sessions() as db:
        kinds = [a.action for a in db.scalars(select(AdminAction).order_by(AdminAction.id))]
    assert kinds.count("login_refused") == 5 and kinds.count("login_limited") == 1 and kinds.count("login") == 1
    # the run's audit log shows them: in the monitor, and in the export (read from the address not locked out)
    admin = other(client)
    run = admin.get("/api/admin/runs", headers=AUTH).json()[0]["id"]
    log = [row["action"] for row in admin.get(f"/api/admin/runs/{run}/monitor", headers=AUTH).json()["log"]]
    assert log.count("login_refused") == 5 and "login_limited" in log
    with zipfile.ZipFile(io.BytesIO(admin.get(f"/api/admin/runs/{run}/export", headers=AUTH).content)) as archive:
        exported = archive.read(next(n for n in archive.namelist() if "admin_action" in n)).decode()
    assert exported.count("login_refused") == 5


def test_the_limit_lifts_after_its_window(client):
    now = [1000.0]
    client.app.state.login_limiter = LoginLimiter(tries=5, window_s=60, clock=lambda: now[0])
    for _ in range(5):
        client.post("/api/admin/login", json={"secret": "guess"})
        now[0] += 1
    refused = client.post("/api/admin/login", json={"secret": SECRET})
    assert refused.status_code == 429 and refused.headers["Retry-After"] == "55"
    now[0] += 56
    assert client.post("/api/admin/login", json={"secret": SECRET}).status_code == 200


def test_wrong_bearer_secrets_count_but_missing_ones_and_sessions_do_not(client):
    for _ in range(10):  # the admin page asks /session before anyone logs in
        assert client.get("/api/admin/session").status_code == 401
    assert client.post("/api/admin/login", json={"secret": SECRET}).status_code == 200
    script = other(client, "10.0.0.3")
    for _ in range(5):
        assert script.get("/api/admin/runs", headers={"Authorization": "Bearer guess"}).status_code == 401
    assert script.get("/api/admin/runs", headers=AUTH).status_code == 429
    assert client.get("/api/admin/runs").status_code == 200  # the logged-in session is not affected


def hello(ws, token):
    ws.send_text(json.dumps({"type": "hello", "seat_token": token, "protocol_version": messages.PROTOCOL_VERSION}))
    return [ws.receive_json(), ws.receive_json()]


def play_through(client, token, horizon=2):
    """Play every step of a 1h1a game on its websocket (STAY), until game over."""
    with client.websocket_connect("/ws") as ws:
        seen = hello(ws, token)
        t = 0
        while t < horizon:
            ws.send_text(json.dumps({"type": "action", "t": t, "action": 4}))
            while (message := ws.receive_json())["type"] not in ("state", "game_over"):
                seen.append(message)
            seen.append(message)
            if message["type"] == "game_over":
                break
            t = message["t"]
        while seen[-1]["type"] != "game_over":
            seen.append(ws.receive_json())
    return seen


def to_first_game(client, run):
    code = client.post(f"/api/study/runs/{run}/enroll", json={"condition": "1h1a"}).json()["code"]
    view = client.get(f"/api/study/p/{code}").json()
    client.post(f"/api/study/p/{code}/advance", json={"phase_index": 0, "consent_version": view["consent"]["version"]})
    client.post(f"/api/study/p/{code}/answer", json={"phase_index": 1, "item_id": "age", "value": 40})
    client.post(f"/api/study/p/{code}/answer", json={"phase_index": 1, "item_id": "gender", "value": "Man"})
    client.post(f"/api/study/p/{code}/advance", json={"phase_index": 1})
    client.post(f"/api/study/p/{code}/advance", json={"phase_index": 2})
    practice = client.post(f"/api/study/p/{code}/practice").json()["game"]
    return code, practice, client.post(f"/api/study/p/{code}/advance", json={"phase_index": 3}).json()["game"]


def test_the_replay_list_and_replays_show_actions_sources_and_events(client):
    run = client.app.state.study_run_id
    code, practice, game = to_first_game(client, run)
    assert play_through(client, game["token"])[-1]["type"] == "game_over"
    listed = client.get(f"/api/admin/runs/{run}/games", headers=AUTH).json()
    assert [g["game_id"] for g in listed] == [game["game_id"], practice["game_id"]]  # newest first
    finished, partial = listed
    assert finished["status"] == "finished" and finished["steps"] == 2 and finished["participants"] == [code]
    assert finished["kind"] == "block" and finished["block"] == 0 and finished["partner"] in ("MEP", "GAMMA", "IBTS")
    assert partial["kind"] == "practice" and partial["steps"] == 0 and partial["status"] == "running"
    replay = client.get(f"/api/admin/games/{game['game_id']}/replay", headers=AUTH).json()
    assert [f["t"] for f in replay["frames"]] == [0, 1, 2]
    assert replay["frames"][0]["actions"] is None and replay["frames"][1]["actions"][0] == 4
    assert replay["frames"][1]["sources"] == ["human", "agent"]
    kinds = [(e["kind"], e["seat"], e["t"]) for e in replay["events"]]
    assert ("connected", 0, 0) in kinds  # at the step that was open when it happened
    from overcooked.layouts import parse_layout
    from overcooked.measures import replay as measured

    layout = parse_layout(replay["layout"]["grid"], name=replay["layout"]["name"])
    expected = measured(layout, [f["actions"] for f in replay["frames"][1:]])
    assert [m["seat"] for m in replay["measures"]] == [0, 1]
    assert [m["idle"] for m in replay["measures"]] == expected["idle"][0].tolist()
    assert replay["measures"][0]["idle"] == 1.0  # the participant stayed put in both steps
    assert client.get(f"/api/admin/runs/{run}/games").status_code == 401


def test_the_monitor_says_nothing_is_awaited_in_a_finished_game_and_shows_each_seats_liveness(client):
    run = client.app.state.study_run_id
    code, _, game = to_first_game(client, run)
    with client.websocket_connect("/ws") as ws:  # a live game first: seat 0 is online
        hello(ws, game["token"])
        line = next(p for p in client.get(f"/api/admin/runs/{run}/monitor", headers=AUTH).json()["participants"]
                    if p["code"] == code)["game"]
        assert line["waiting_for"] == [0] and line["status"] == "running"
        human, ai = line["seats"]
        assert human["kind"] == "human" and human["connected"] and not human["absent"]
        assert ai["kind"] == "agent"
    play_through(client, game["token"])
    line = next(p for p in client.get(f"/api/admin/runs/{run}/monitor", headers=AUTH).json()["participants"]
                if p["code"] == code)["game"]
    assert line["status"] == "finished" and line["waiting_for"] == [] and not line["paused"]
    live = client.get(f"/api/admin/games/{game['game_id']}/live", headers=AUTH).json()
    assert live["waiting_for"] == [] and live["status"] == "finished"


def test_the_summary_gives_the_points_participants_saw_beside_the_score(client):
    run = client.app.state.study_run_id
    _, _, game = to_first_game(client, run)
    play_through(client, game["token"])
    (row,) = client.get(f"/api/admin/runs/{run}/summary", headers=AUTH).json()
    assert row["games_done"] == 1 and row["units"] == 1 and row["layout"] == "forced_coordination"
    assert row["mean_points"] == 0.0 and row["sem_points"] is None and isinstance(row["mean_score"], float)
    # how the team worked, as the replay viewer measures the same game: the human stayed, so it idled throughout
    replay = client.get(f"/api/admin/games/{game['game_id']}/replay", headers=AUTH).json()
    human = next(m for m, kind in zip(replay["measures"], replay["seat_kinds"], strict=True) if kind == "human")
    assert row["human_idle"] == human["idle"] == 1.0
    assert row["hand_offs"] == sum(m["hand_offs_given"] for m in replay["measures"]) == 0
    ai = next(m for m, kind in zip(replay["measures"], replay["seat_kinds"], strict=True) if kind != "human")
    # the human did none of the chain: the AI's share is all of it, or none at all (not 0) while nobody did any
    assert row["ai_share"] == (1.0 if ai["chain"] > 0 else None)
    work = client.app.state.study.work
    assert list(work) == [(game["game_id"], 2)]  # replayed once, then kept: a finished game does not change
    assert client.get(f"/api/admin/runs/{run}/summary", headers=AUTH).json() == [row]


def test_after_a_restart_the_monitor_shows_a_running_games_stored_steps_until_it_is_loaded_again(tmp_path):
    config = tmp_path / "study.toml"
    config.write_text(DEMO_CONFIG.read_text().replace("horizon = 60", "horizon = 6"))
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'db.sqlite3'}", admin_secret=SECRET, study_config=config)
    migrate(settings)

    def line(client, run, code):
        people = client.get(f"/api/admin/runs/{run}/monitor", headers=AUTH).json()["participants"]
        return next(p for p in people if p["code"] == code)["game"]

    with TestClient(create_app(settings)) as client:
        run = client.app.state.study_run_id
        code, _, game = to_first_game(client, run)
        with client.websocket_connect("/ws") as ws:
            hello(ws, game["token"])
            for t in range(2):
                ws.send_text(json.dumps({"type": "action", "t": t, "action": 4}))
                while ws.receive_json()["type"] != "state":
                    pass
        assert (line(client, run, code)["t"], line(client, run, code)["live"]) == (2, True)
    with TestClient(create_app(settings)) as client:  # a new process: no room in memory yet
        shown = line(client, run, code)
        assert (shown["status"], shown["t"], shown["live"], shown["seats"]) == ("running", 2, False, [])
        with client.websocket_connect("/ws") as ws:  # the participant reconnects: the room is rebuilt
            hello(ws, game["token"])
            shown = line(client, run, code)
            assert (shown["t"], shown["live"], shown["waiting_for"]) == (2, True, [0])
