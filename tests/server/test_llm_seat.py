"""An LLM partner in a live server: its 2-second answers hold only its own game, and the monitor shows the wait.

The endpoint is the loopback one of the LLM client's tests, slowed to `DELAY_S` a reply. The server runs one
network worker (`IBTS_AGENT_WORKERS=1`), so if the LLM's calls took a network's worker, the other game's trained
partner would wait with it.
"""

import asyncio
import json
import signal
import time

import pytest
import websockets

from tests.agents.test_llm import FakeEndpoint
from tests.server.live import LiveServer

DELAY_S = 2.0


def hello(token: str) -> str:
    return json.dumps({"type": "hello", "seat_token": token, "protocol_version": 1})


async def recv(ws, timeout: float = 10.0) -> dict:
    return json.loads(await asyncio.wait_for(ws.recv(), timeout))


async def state_after(ws, t: int) -> dict:
    """The next `state` frame for a step after `t`."""
    while True:
        message = await recv(ws)
        if message["type"] == "state" and message["t"] > t:
            return message


@pytest.fixture
def server(tmp_path):
    endpoint = FakeEndpoint(lambda body, number: (200, "stay", DELAY_S))
    live = LiveServer(tmp_path / "db.sqlite3", env={"IBTS_LLM_BASE_URL": endpoint.url, "IBTS_LLM_MODEL": "slow",
                                                    "IBTS_AGENT_WORKERS": "1", "IBTS_RATE_PER_S": "1000"}).start()
    yield live, endpoint
    live.kill(signal.SIGTERM)
    endpoint.close()


def test_a_slow_llm_seat_holds_only_its_own_game_and_the_monitor_shows_it_thinking(server):
    live, endpoint = server
    slow = live.api("POST", "/api/games", json={"layout": "forced_coordination", "horizon": 3,
                                                 "seats": ["human", "agent:llm:agreeable"]}).json()
    fast = live.api("POST", "/api/games", json={"layout": "forced_coordination", "horizon": 400,
                                                 "seats": ["human", "agent:agents/zoo/forced_coordination/mep"]}).json()
    ws_url = live.url.replace("http", "ws") + "/ws"

    async def scenario():
        async with websockets.connect(ws_url) as a, websockets.connect(ws_url) as b:
            for ws, game in ((a, slow), (b, fast)):
                await ws.send(hello(game["seat_tokens"][0]))
                assert (await recv(ws))["type"] == "welcome"
                assert (await recv(ws))["type"] == "state"
            await a.send(json.dumps({"type": "action", "t": 0, "action": 4}))
            began = time.monotonic()
            state, steps_meanwhile = {"t": 0}, 0
            while time.monotonic() - began < DELAY_S * 0.5 and steps_meanwhile < 100:  # the LLM thinks about t = 0
                await b.send(json.dumps({"type": "action", "t": state["t"], "action": 4}))
                state = await state_after(b, state["t"])
                steps_meanwhile += 1
            # the view once the LLM has thought for over half a second (the other game may finish its steps sooner)
            await asyncio.sleep(max(0.0, began + 0.6 * DELAY_S - time.monotonic()))
            live_view = live.api("GET", f"/api/admin/games/{slow['game_id']}/live").json()
            moved = await state_after(a, 0)
            return steps_meanwhile, live_view, moved, time.monotonic() - began

    steps_meanwhile, live_view, moved, waited = asyncio.run(scenario())
    assert steps_meanwhile >= 20, "the other game went on while the LLM thought"
    assert live_view["t"] == 0 and live_view["agents_waiting"] == [1] and live_view["step_open_s"] >= 0.5
    assert moved["t"] == 1 and waited >= DELAY_S * 0.9  # the LLM game moved once its partner answered
    assert len(endpoint.bodies) >= 1 and endpoint.bodies[0]["model"] == "slow"
