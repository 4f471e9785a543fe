"""A store that stops taking writes mid-game: no acknowledged step is lost, the game waits, and goes on by itself.

The faults: commits that fail (an event hook on the server's sessions, on SQLite and PostgreSQL), an
immutable SQLite file (`chattr +i`, where the file system has it), and a PostgreSQL server restarted
mid-game (`pg_ctlcluster ... restart`; marked `pg_restart`, run alone by .ci/run after `make test`,
since it cuts every other test's connections).
"""

import glob
import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import event
from sqlalchemy.exc import OperationalError

from server.__main__ import migrate
from server.app import create_app
from server.config import Settings
from server.game_loop import STORE_DOWN
from tests.server.test_app import AUTH, SECRET, hello, new_game

HORIZON = 6


def stored_steps(client, game_id):
    response = client.get(f"/api/games/{game_id}/trajectory", headers=AUTH)
    assert response.status_code == 200, response.text
    return response.json()["steps"]


def act(ws, t, action=4):
    ws.send_text(json.dumps({"type": "action", "t": t, "action": action}))
    assert ws.receive_json() == {"type": "ack", "t": t}


def until(ws, kind):
    """The messages up to and including the first of `kind`."""
    seen = []
    while not seen or seen[-1]["type"] != kind:
        seen.append(ws.receive_json())
    return seen


def play_through_an_outage(client, break_store, mend_store):
    """Play 3 steps, break the store, act at t = 3 (acked, then the game pauses), mend it: the game goes on."""
    game = new_game(client, seats=("human", "agent:greedy"), layout="cramped_room", horizon=HORIZON)
    with client.websocket_connect("/ws") as ws:
        hello(ws, game["seat_tokens"][0])
        for t in range(3):
            act(ws, t)
            assert ws.receive_json()["t"] == t + 1
        break_store()
        act(ws, 3, action=5)  # taken, not yet stored: its step's write is refused
        paused = ws.receive_json()
        assert paused["type"] == "paused" and paused["reason"] == STORE_DOWN, paused
        health = client.get("/healthz").json()["database"]
        assert health.startswith("error"), health  # a refused write, or (a stopped server) a refused read too
        mend_store()
        after = until(ws, "resumed")  # the retry stores step 3, shows step 4, then resumes
        assert [m["t"] for m in after if m["type"] == "state"] == [4]
        assert ws.receive_json()["t"] == 4  # the open step, sent again with the resume
        assert client.get("/healthz").json()["database"] == "ok"
        act(ws, 4)
        assert ws.receive_json()["t"] == 5
    steps = stored_steps(client, game["game_id"])
    assert [s["t"] for s in steps] == [0, 1, 2, 3, 4]  # every acked step, each once
    assert steps[3]["actions"][0] == 5 and steps[3]["sources"][0] == "human"


@pytest.fixture
def settings(database_url):
    settings = Settings(database_url=database_url, admin_secret=SECRET, grace_s=30)
    migrate(settings)
    return settings


def test_commits_that_fail_pause_the_game_and_lose_no_acked_step(settings):
    with TestClient(create_app(settings)) as client:
        refusing = {"on": False}

        def refuse(session):
            if refusing["on"]:
                raise OperationalError("COMMIT", {}, OSError("database or disk is full"))

        event.listen(client.app.state.sessions, "before_commit", refuse)
        play_through_an_outage(client, lambda: refusing.update(on=True), lambda: refusing.update(on=False))


def _chattr(path: Path, flag: str) -> bool:
    return shutil.which("chattr") is not None and subprocess.run(
        ["chattr", flag, str(path)], capture_output=True).returncode == 0


def test_an_immutable_sqlite_file_pauses_the_game_and_loses_no_acked_step(tmp_path):
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'db.sqlite3'}", admin_secret=SECRET, grace_s=30)
    migrate(settings)
    with TestClient(create_app(settings)) as client:
        files: list[Path] = []

        def freeze():
            # the database and its write-ahead log, listed when the store breaks (the log exists once steps are
            # written; listed earlier it may not, and writes would go on into it); not the shared-memory index,
            # which SQLite maps into memory (a write to an immutable mapped page is a bus error, not an I/O error)
            files.extend(Path(p) for p in glob.glob(str(tmp_path / "db.sqlite3*")) if not p.endswith("-shm"))
            if not all(_chattr(p, "+i") for p in files):
                pytest.skip("chattr +i is not available on this file system")

        try:
            play_through_an_outage(client, freeze, lambda: [_chattr(p, "-i") for p in files])
        finally:
            for path in files:
                _chattr(path, "-i")


@pytest.mark.pg_restart
def test_a_postgresql_server_restarted_mid_game_loses_no_acked_step(database_url):
    if not database_url.startswith("postgresql"):
        pytest.skip("the restart is PostgreSQL's")
    versions = sorted(os.listdir("/usr/lib/postgresql")) if os.path.isdir("/usr/lib/postgresql") else []
    if not versions or shutil.which("pg_ctlcluster") is None:
        pytest.skip("no local PostgreSQL cluster to restart")
    settings = Settings(database_url=database_url, admin_secret=SECRET, grace_s=30)
    migrate(settings)

    def restart():
        subprocess.run(["pg_ctlcluster", versions[-1], "main", "stop", "--force"], check=True)

    def start():
        subprocess.run(["pg_ctlcluster", versions[-1], "main", "start"], check=True)

    with TestClient(create_app(settings)) as client:
        try:
            play_through_an_outage(client, restart, start)
        finally:
            start_again = subprocess.run(["pg_ctlcluster", versions[-1], "main", "status"], capture_output=True)
            if start_again.returncode != 0:
                start()
