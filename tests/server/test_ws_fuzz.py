"""Websocket lifecycle under random abuse, on a real uvicorn server over loopback.

Short randomized sequences (connect, hello, abrupt drop at any moment, clean close, duplicate hello, a
superseding tab, hostile frames, actions), run concurrently on every human seat of several games: hundreds in
`make test`, thousands in the soak run (`make test-soak`). After every sequence each seat must be joinable at
once; at the end, the database must hold every step exactly once, with every action the server acknowledged,
and the server log must hold no traceback. A silent socket (network cut without a close) is closed by the
heartbeat rule.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import random
import time

import pytest
import websockets

from tests.server.live import LiveServer

SOAK = (2000, 60.0, 600)
"""The soak run (`make test-soak`, its own CI step): sequences, time budget [s], sequences it must reach."""
QUICK = (400, 15.0, 120)
"""`make test`'s run: the same sequences and checks, fewer of them."""
"""The fuzz run stops early (and still checks everything) on a slow machine."""


def hello(token: str) -> str:
    return json.dumps({"type": "hello", "seat_token": token, "protocol_version": 1})


async def recv(ws, timeout: float = 5.0) -> dict:
    return json.loads(await asyncio.wait_for(ws.recv(), timeout))


def drop(ws) -> None:
    """Cut the connection without a close frame, as a lost network does."""
    ws.transport.abort()


class Seat:
    """One human seat of a game and what the server acknowledged for it."""

    def __init__(self, url: str, game_id: int, seat: int, token: str) -> None:
        self.url, self.game_id, self.seat, self.token = url, game_id, seat, token
        self.acked: dict[int, int] = {}

    async def join(self) -> tuple[websockets.ClientConnection, dict]:
        """Connect and say hello; the seat must answer with welcome then state."""
        ws = await websockets.connect(self.url)
        await ws.send(hello(self.token))
        welcome = await recv(ws)
        assert welcome["type"] == "welcome" and welcome["seat"] == self.seat, welcome
        state = await recv(ws)
        assert state["type"] == "state", state
        return ws, state

    async def play(self, ws, state: dict, rng: random.Random, steps: int) -> None:
        """Send actions for open steps where this seat is awaited; the next state may wait for the other seat."""
        for _ in range(steps):
            if self.seat not in state["waiting_for"]:
                return
            action = rng.randrange(6)
            await ws.send(json.dumps({"type": "action", "t": state["t"], "action": action}))
            try:
                while True:
                    reply = await recv(ws, 0.3)
                    if reply["type"] == "ack":
                        self.acked[reply["t"]] = action
                    elif reply["type"] == "state" and reply["t"] > state["t"]:
                        state = reply
                        break
                    elif reply["type"] in ("error", "paused", "superseded"):
                        return
            except TimeoutError:
                return  # the other seat has not acted yet

    async def sequence(self, rng: random.Random) -> None:
        """One random episode in the life of this seat's sockets."""
        kind = rng.choice(["drop_before_hello", "drop_after_hello", "close_after_welcome", "duplicate_hello",
                           "supersede", "hostile", "act", "act_then_drop", "double_drop"])
        if kind == "drop_before_hello":
            ws = await websockets.connect(self.url)
            await asyncio.sleep(rng.random() * 0.005)
            drop(ws)
        elif kind == "drop_after_hello":
            ws = await websockets.connect(self.url)
            await ws.send(hello(self.token))
            await asyncio.sleep(rng.random() * 0.005)
            drop(ws)
        elif kind == "double_drop":  # the reported race: drop within 5 ms, a second hello within 3 ms
            first = await websockets.connect(self.url)
            await first.send(hello(self.token))
            await asyncio.sleep(rng.random() * 0.005)
            drop(first)
            second = await websockets.connect(self.url)
            await asyncio.sleep(rng.random() * 0.003)
            await second.send(hello(self.token))
            await asyncio.sleep(rng.random() * 0.003)
            drop(second) if rng.random() < 0.5 else await second.close()
        elif kind == "close_after_welcome":
            ws, _ = await self.join()
            await ws.close()
        elif kind == "duplicate_hello":
            ws, _ = await self.join()
            await ws.send(hello(self.token))
            reply = await recv(ws)
            while reply["type"] in ("state", "ack", "paused", "resumed"):
                reply = await recv(ws)
            assert reply["type"] == "error" and reply["code"] == "malformed", reply
            await ws.close()
        elif kind == "supersede":
            old, _ = await self.join()
            new, state = await self.join()
            while (reply := await recv(old))["type"] != "superseded":
                pass
            with pytest.raises(websockets.ConnectionClosed):  # the server ends the superseded socket
                await recv(old)
            await self.play(new, state, rng, rng.randrange(3))
            drop(new) if rng.random() < 0.5 else await new.close()
        elif kind == "hostile":
            ws, _ = await self.join()
            for _ in range(rng.randrange(1, 6)):
                frame = rng.choice(["not json", '{"type": "dance"}', '{"type": "action", "t": -1, "action": 1}',
                                    '{"type": "action", "t": 999999, "action": 2}', "x" * 5000, b"\x00\x01binary",
                                    '{"type": "action", "t": 0, "action": 9}', '{"type": "ping"}', "[]", "null"])
                await ws.send(frame)
            drop(ws) if rng.random() < 0.5 else await ws.close()
        else:
            ws, state = await self.join()
            await self.play(ws, state, rng, rng.randrange(1, 4))
            if kind == "act_then_drop":
                drop(ws)
            else:
                await ws.close()


async def fuzz(server: LiveServer, seats: list[Seat], seed: int, sequences: int, budget_s: float) -> int:
    rng = random.Random(seed)
    began, done = time.monotonic(), 0
    games: dict[int, list[Seat]] = {}
    for seat in seats:
        games.setdefault(seat.game_id, []).append(seat)
    while done < sequences and time.monotonic() - began < budget_s:
        # Every seat of every game at once: the races across seats and games are part of the test.
        await asyncio.gather(*(seat.sequence(random.Random(rng.random())) for seat in seats))
        done += len(seats)
        for seat in seats:  # joinable at once after every sequence
            ws, state = await seat.join()
            await ws.close()
    return done


@pytest.mark.parametrize(("sequences", "budget_s", "at_least"),
                         [pytest.param(*QUICK, id="quick"), pytest.param(*SOAK, id="soak", marks=pytest.mark.soak)])
def test_no_sequence_of_connects_drops_and_hostile_frames_strands_a_seat(tmp_path, sequences, budget_s, at_least):
    server = LiveServer(tmp_path / "db.sqlite3", env={"IBTS_GRACE_S": "30", "IBTS_RATE_PER_S": "1000",
                                                       "IBTS_HEARTBEAT_S": "2"}).start()
    try:
        url = server.url.replace("http", "ws") + "/ws"
        seats = []
        for _ in range(3):
            game = server.api("POST", "/api/games", json={"layout": "cramped_room_3", "horizon": 5000,
                                                          "seats": ["human", "human", "agent:greedy"]}).json()
            seats += [Seat(url, game["game_id"], s, game["seat_tokens"][s]) for s in (0, 1)]
        done = asyncio.run(fuzz(server, seats, seed=12, sequences=sequences, budget_s=budget_s))
        assert done >= at_least, f"only {done} sequences in {budget_s} s"

        async def final_states() -> dict[int, dict]:
            out = {}
            for seat in seats:
                ws, state = await seat.join()
                out[seat.game_id] = state
                await ws.close()
            return out

        shown = asyncio.run(final_states())
        played = 0
        for game_id, state in shown.items():
            t = state["t"]
            steps = server.api("GET", f"/api/games/{game_id}/trajectory").json()["steps"]
            assert [s["t"] for s in steps] == list(range(t)), "a step was lost or stored twice"
            for seat in (s for s in seats if s.game_id == game_id):
                assert max(seat.acked, default=-1) <= t
                for step_t, action in seat.acked.items():
                    if step_t == t:  # acknowledged in the open step: the server still holds it
                        assert seat.seat not in state["waiting_for"]
                        continue
                    assert steps[step_t]["actions"][seat.seat] == action
                    assert steps[step_t]["sources"][seat.seat] == "human"
            played += t
        assert played >= at_least // 30, f"the fuzz run completed only {played} steps in {done} sequences"
    finally:
        server.kill()
    server.log.seek(0)
    output = server.log.read().decode(errors="replace")
    assert "Traceback" not in output, output[-3000:]


def test_a_silent_socket_is_closed_and_the_seat_paused_after_its_grace(tmp_path):
    server = LiveServer(tmp_path / "db.sqlite3", env={"IBTS_GRACE_S": "0.3", "IBTS_HEARTBEAT_S": "0.2"}).start()
    try:
        url = server.url.replace("http", "ws") + "/ws"
        game = server.api("POST", "/api/games", json={"layout": "cramped_room_3", "horizon": 50,
                                                      "seats": ["human", "human", "agent:greedy"]}).json()
        silent, other = (Seat(url, game["game_id"], s, game["seat_tokens"][s]) for s in (0, 1))

        async def scenario() -> list[str]:
            quiet, welcome_state = await silent.join()
            live, _ = await other.join()
            kinds = []
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline and "paused" not in kinds:  # the other seat pings and sees the pause
                await live.send('{"type": "ping"}')
                await asyncio.sleep(0.1)
                with contextlib.suppress(TimeoutError):
                    while True:
                        kinds.append((await recv(live, 0.01))["type"])
            with pytest.raises(websockets.ConnectionClosed):
                while True:  # the silent socket was closed by the server
                    await recv(quiet, 5)
            await live.close()
            return kinds

        kinds = asyncio.run(scenario())
        assert "paused" in kinds
        events = [(e["kind"], e["seat"]) for e in server.api("GET", f"/api/games/{game['game_id']}/trajectory")
                  .json()["events"]]
        assert ("silent", 0) in events and ("disconnected", 0) in events and ("paused", 0) in events
        assert ("silent", 1) not in events
    finally:
        server.kill()


def test_a_socket_that_never_says_hello_is_told_so_and_may_try_again(tmp_path):
    server = LiveServer(tmp_path / "db.sqlite3", env={"IBTS_HELLO_TIMEOUT_S": "0.3"}).start()
    try:
        game = server.api("POST", "/api/games", json={"layout": "cramped_room", "horizon": 10,
                                                      "seats": ["human", "agent:greedy"]}).json()
        seat = Seat(server.url.replace("http", "ws") + "/ws", game["game_id"], 0, game["seat_tokens"][0])

        async def scenario():
            quiet = await websockets.connect(seat.url)
            reply = await recv(quiet)
            with pytest.raises(websockets.ConnectionClosed):
                await recv(quiet)
            ws, state = await seat.join()  # a lost hello is no reason to give the seat up
            await ws.close()
            return reply, state

        reply, state = asyncio.run(scenario())
        assert reply["type"] == "error" and reply["code"] == "hello_timeout" and state["t"] == 0
    finally:
        server.kill()
