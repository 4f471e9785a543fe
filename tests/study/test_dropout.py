"""Dropout and the experimenter's controls on live study games: bot participants over real sockets.

A 2h1a team: the experimenter pauses a running game (it does not advance) and resumes it; then one participant
drops, the study config's grace period pauses the game, the experimenter gives the seat to an agent and the
other participant plays the study to its end. A second team: one participant withdraws mid-game, the game pauses
at once with a clear reason, the experimenter ends the team and the other participant gets the partial code.
"""

import asyncio
import contextlib
import inspect
import json
import shutil
import signal
import time
from collections import defaultdict

import httpx
import pytest
import websockets

from study.bots import Bot
from tests.server.live import LiveServer
from tests.study.test_bot_study import small_config, tables

GRACE_S = 0.6
"""The study config's grace period; the server's IBTS_GRACE_S is a minute, so a pause within seconds is the config's."""


@pytest.fixture
def server(tmp_path):
    config = small_config(tmp_path, **{"stale_s = 10": f"stale_s = 10\ngrace_s = {GRACE_S}"})
    live = LiveServer(tmp_path / "db.sqlite3", env={"IBTS_STUDY_CONFIG": str(config), "IBTS_GRACE_S": "60"}).start()
    yield live
    live.kill(signal.SIGTERM)


async def admin(server, method, path, **kwargs):
    async with httpx.AsyncClient(base_url=server.url, timeout=10,
                                 headers={"Authorization": "Bearer live-secret"}) as client:
        response = await client.request(method, path, **kwargs)
        assert response.status_code == 200, response.text
        return response.json()


async def team_game(server, run_id, until, timeout_s=60.0):
    """Poll the monitor until the (only) running team game satisfies `until`; return its line."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        monitor = await admin(server, "GET", f"/api/admin/runs/{run_id}/monitor")
        for team in monitor["teams"]:
            if team["game"] and team["game"]["t"] is not None and until(team["game"]):
                return team["id"], team["game"]
        await asyncio.sleep(0.05)
    raise AssertionError("the team game never got there")


class Tap:
    """What the bots' sockets receive, by (game id, seat): `connect` stands in for `websockets.connect` in a test."""

    def __init__(self):
        self.received: dict[tuple[int, int] | None, list[dict]] = defaultdict(list)
        self.closed: set[tuple[int, int]] = set()
        """The (game id, seat) of every socket that has closed."""
        self._connect = websockets.connect

    @contextlib.asynccontextmanager
    async def connect(self, url, **kwargs):
        async with self._connect(url, **kwargs) as ws:
            socket = _TappedSocket(ws, self)
            try:
                yield socket
            finally:
                if socket.seat is not None:
                    self.closed.add(socket.seat)

    def refused(self, seat: tuple[int, int], code: str) -> bool:
        """Whether the server refused something that (game id, seat) sent with error `code`."""
        return any(m["type"] == "error" and m["code"] == code for m in self.received[seat])


class _TappedSocket:
    def __init__(self, ws, tap):
        self.ws, self.tap, self.seat = ws, tap, None

    async def send(self, frame):
        await self.ws.send(frame)

    async def recv(self):
        frame = await self.ws.recv()
        message = json.loads(frame)
        if message["type"] == "welcome":
            self.seat = (message["game_id"], message["seat"])
        self.tap.received[self.seat].append(message)
        return frame


async def until(check, timeout_s=30.0):
    """Poll `check` (a function, or one returning an awaitable) until it gives something other than None."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        result = check()
        if (result := await result if inspect.isawaitable(result) else result) is not None:
            return result
        await asyncio.sleep(0.05)
    raise AssertionError(f"{check} never held in {timeout_s} s")


def test_pause_resume_then_replace_a_dropped_seat_and_play_to_the_end(server, monkeypatch):
    tap = Tap()
    monkeypatch.setattr(websockets, "connect", tap.connect)
    run_id = server.api("GET", "/api/admin/runs").json()[0]["id"]
    codes = server.api("POST", f"/api/admin/runs/{run_id}/codes", json={"condition": "2h1a", "n": 2}).json()["codes"]
    stays = Bot(server.url, codes[0], seed=1, pace_s=0.15)
    drops = Bot(server.url, codes[1], seed=2, pace_s=0.15, drop_after=4)

    async def scenario():
        walks = [asyncio.create_task(bot.run(timeout_s=120)) for bot in (stays, drops)]
        _, game = await team_game(server, run_id, lambda g: g["t"] >= 2)
        game_id = game["game_id"]
        await admin(server, "POST", f"/api/admin/games/{game_id}/pause")
        held = await admin(server, "GET", f"/api/admin/games/{game_id}/live")

        async def tried():  # every participant the held step waits for has had an action refused, or left
            live = await admin(server, "GET", f"/api/admin/games/{game_id}/live")
            seats = [(game_id, seat) for seat in held["waiting_for"]]
            done = all(tap.refused(seat, "paused") or seat in tap.closed for seat in seats)
            return live if done or live["t"] != held["t"] else None

        still = await until(tried)
        assert still["paused"] and still["t"] == held["t"], "a paused game does not advance"
        await admin(server, "POST", f"/api/admin/games/{game_id}/resume")
        # the dropped seat's grace period (the config's) runs out and the game pauses, waiting for that seat
        _, game = await team_game(server, run_id, lambda g: g["paused"] and not g["connected"] == [0, 1], 30)
        dropped_seat = next(s for s, kind in enumerate(game["seat_kinds"]) if kind == "human"
                            and s not in game["connected"])
        replaced = await admin(server, "POST", f"/api/admin/games/{game_id}/replace", json={"seat": dropped_seat})
        assert replaced == {"seat": dropped_seat, "agent": "greedy"}
        return game_id, dropped_seat, game["t"], await asyncio.gather(*walks)

    game_id, seat, t_paused, (final, _) = asyncio.run(scenario())
    assert final["status"] == "complete" and final["completion"]["code"] == "DEMO-DONE"
    assert [m["type"] for m in stays.messages_seen][:2] == ["paused", "resumed"]
    assert "the experimenter paused" in stays.messages_seen[0]["reason"]

    data = tables(server, run_id)
    people = {p["code"]: p for p in data["participant"]}
    assert people[codes[1]]["status"] == "dropped" and people[codes[0]]["status"] == "complete"
    assert people[codes[1]]["completion_code"] == "DEMO-PARTIAL"  # they played part of it, and are told so
    events = [(e["kind"], e["seat"], e["detail"]) for e in data["game_event"] if e["game_id"] == str(game_id)]
    kinds = [k for k, _, _ in events]
    assert kinds.count("paused") == 2 and "replaced" in kinds
    assert ("replaced", str(seat), "experimenter: seat taken by agent greedy") in events
    assert any(k == "paused" and d.startswith(f"grace period of {GRACE_S}") for k, _, d in events)
    actions = [a["action"] for a in data["admin_action"]]
    assert {"pause_game", "resume_game", "replace_seat"} <= set(actions)
    seats = {(s["game_id"], s["seat"]): s for s in data["seat"]}
    assert seats[(str(game_id), str(seat))]["kind"] == "agent" and seats[(str(game_id), str(seat))]["agent_spec"] == \
        "greedy"
    steps = sorted((int(s["t"]), json.loads(s["sources"])) for s in data["step"] if s["game_id"] == str(game_id))
    assert [t for t, _ in steps] == list(range(len(steps))) and len(steps) == 6  # no step lost or repeated
    # the step open when the seat dropped waited, paused, until the agent took the seat: nothing filled it meanwhile
    assert [sources[seat] for _, sources in steps] == ["human"] * t_paused + ["agent"] * (6 - t_paused)
    # the team's later games were created with the agent in the dropped seat, and played to the end
    later = [a for a in data["assignment"] if a["block"] != "" and a["game_id"] != str(game_id)]
    assert len(later) == 8
    for a in later:
        assert seats[(a["game_id"], str(seat))]["kind"] == "agent"
        assert next(g for g in data["game"] if g["id"] == a["game_id"])["status"] == "finished"
    team = data["team"][0]
    assert team["status"] == "complete" and f'"{seat}": "greedy"' in team["replaced_seats"]
    if shutil.which("chromium"):  # what the participant who left sees on coming back: the partial code, and why
        from playwright.sync_api import expect, sync_playwright

        from tests.study.browser_helpers import ARTIFACTS, launch

        with sync_playwright() as p:
            browser = launch(p)
            page = browser.new_page()
            page.goto(f"{server.url}/study?code={codes[1]}")
            expect(page.locator("#completion-code")).to_have_text("DEMO-PARTIAL")
            expect(page.locator("main")).to_contain_text("handed to a computer partner")
            expect(page.locator("main")).to_contain_text("you are paid for the part you took")
            ARTIFACTS.mkdir(exist_ok=True)
            page.screenshot(path=str(ARTIFACTS / "dropout_dropped_ending.png"))
            # the replay names the person's seat by its person until the agent took it, not "AI" from step 0
            admin_page = browser.new_page()
            admin_page.goto(f"{server.url}/admin")
            admin_page.fill("#secret", "live-secret")
            admin_page.click("text=Log in")
            admin_page.click(f"button:has-text('Replay game {game_id}')")
            events = admin_page.locator("#replay-events")
            expect(events).to_contain_text(f"P{seat + 1} disconnected")
            assert "AI disconnected" not in events.inner_text() and "AI connected" not in events.inner_text()
            admin_page.locator("#replay-scrub").fill(str(t_paused + 1))
            admin_page.locator("#replay-scrub").dispatch_event("input")
            expect(admin_page.locator("#replay-action")).to_contain_text(f"P{seat + 1} (an agent since step")
            admin_page.screenshot(path=str(ARTIFACTS / "dropout_replay.png"), full_page=True)
            browser.close()


def test_a_withdrawal_pauses_the_game_at_once_and_ending_the_team_gives_the_partial_code(server):
    run_id = server.api("GET", "/api/admin/runs").json()[0]["id"]
    codes = server.api("POST", f"/api/admin/runs/{run_id}/codes", json={"condition": "2h1a", "n": 2}).json()["codes"]
    stays = Bot(server.url, codes[0], seed=1, pace_s=0.05)
    leaves = Bot(server.url, codes[1], seed=2, pace_s=0.05, withdraw_after=2)

    async def scenario():
        walks = [asyncio.create_task(bot.run(timeout_s=120)) for bot in (stays, leaves)]
        team_id, game = await team_game(server, run_id, lambda g: g["paused"], 30)
        (connected,) = game["connected"]
        left = next(seat for seat, kind in enumerate(game["seat_kinds"]) if kind == "human" and seat != connected)
        await until(lambda: stays.messages_seen or None)  # the pause has reached the other participant
        assert not walks[0].done(), "the remaining participant waits on the paused game"
        await admin(server, "POST", f"/api/admin/teams/{team_id}/end", json={"reason": "teammate withdrew"})
        return left, await asyncio.gather(*walks)

    left, (final, gone) = asyncio.run(scenario())
    assert gone["status"] == "withdrawn" and gone["completion"]["code"] is None
    # still in the study when the experimenter ended the team (a bot that gave up would not get the partial code)
    assert final["status"] == "partial" and final["completion"]["code"] == "DEMO-PARTIAL"
    assert stays.messages_seen[0] == {"type": "paused", "reason": "your teammate left the study", "waiting_for": [left]}
    data = tables(server, run_id)
    assert data["team"][0]["status"] == "dropped"
    game = next(g for g in data["game"] if g["status"] != "finished")
    assert game["status"] == "ended"
    assert any(e["kind"] == "paused" and e["detail"] == "the participant left the study" for e in data["game_event"])
    assert "end_team" in [a["action"] for a in data["admin_action"]]
