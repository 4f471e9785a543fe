"""The server resets every agent with its game's rules (issue 17, point 1), and says once per game when a partner
plays a horizon it was not trained for."""

import asyncio
import logging

import pytest
from fastapi.testclient import TestClient

from agents.policy import rules_warning
from overcooked.rules import RulesConfig
from server.__main__ import migrate
from server.app import create_app
from server.config import Settings
from study.protocol import DEMO_CONFIG, load_config
from tests.agents.test_rules_reach_agents import RecordingAgent
from tests.server.test_app import hello, new_game
from tests.study.test_returning import enroll, play, to_first_game

SECRET = "test-secret"


def test_a_study_game_resets_its_partner_with_the_studys_rules(tmp_path, caplog):
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'db.sqlite3'}", admin_secret=SECRET,
                        study_config=DEMO_CONFIG)
    migrate(settings)
    app = create_app(settings)
    horizon = load_config(DEMO_CONFIG).horizon
    assert horizon != RulesConfig().horizon  # the demo plays short games with partners trained at 400 steps

    async def scenario(client, run):
        code = (await enroll(client, run, "PID-RULES")).json()["code"]
        game_id = (await to_first_game(client, code))["game"]["game_id"]
        room = await app.state.rooms.get(game_id)
        (human,) = room.humans()
        for t in range(3):  # a few steps: the warning was logged when the room started, and never again
            assert (await room.submit(human, t, 4)).type == "ack"
            async with asyncio.timeout(10):
                while room.t == t:
                    await asyncio.sleep(0.01)
        return room

    with caplog.at_level(logging.WARNING, logger="server.game_loop"):
        room = play(app, scenario)
    ((seat, partner),) = room.agents.items()
    assert room.rules == RulesConfig(horizon=horizon) and partner.rules == room.rules
    assert float(partner.observe(room.history)[-2]) == pytest.approx(3 / horizon)  # step 3 of the study's 60-step game
    logged = [r.getMessage() for r in caplog.records if "trained at horizon" in r.getMessage()]
    assert logged == [f"game {room.game_id}, seat {seat}: {rules_warning(partner)}"]


def test_a_rest_game_resets_its_agents_with_its_horizon(tmp_path):
    RecordingAgent.resets.clear()
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'db.sqlite3'}", admin_secret=SECRET,
                        agent_modules="tests.agents")  # the recording plug-in, allowed by name
    migrate(settings)
    with TestClient(create_app(settings)) as client:
        game = new_game(client, seats=("human", "agent:tests.agents.test_rules_reach_agents:RecordingAgent"),
                        layout="forced_coordination", horizon=7)
        with client.websocket_connect("/ws") as ws:
            welcome, _ = hello(ws, game["seat_tokens"][0])
    assert welcome["horizon"] == 7
    # Once when the game is created (the spec is checked for its seat), once when its room is built.
    assert [r["rules"] for r in RecordingAgent.resets] == [RulesConfig(horizon=7)] * 2
