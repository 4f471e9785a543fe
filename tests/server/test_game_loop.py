"""The lockstep loop in plain asyncio: no server, no sockets."""

import asyncio

import pytest

from agents.scripted import GreedyAgent
from overcooked.layouts import LAYOUTS
from overcooked.rules import RulesConfig
from overcooked.trace import first_difference
from server import messages
from server.game_loop import STORE_DOWN, GameRoom, RoomConfig


class Client:
    def __init__(self):
        self.inbox: list = []

    async def send(self, message):
        self.inbox.append(message)

    def last(self, kind):
        return [m for m in self.inbox if m.type == kind][-1]


class FakeClock:
    """A room's `sleep` whose timers (grace periods, deadlines) fire only when the test moves the clock on."""

    def __init__(self):
        self.now = 0.0
        self.timers: list[tuple[float, asyncio.Future]] = []

    async def sleep(self, seconds):
        future = asyncio.get_running_loop().create_future()
        self.timers.append((self.now + seconds, future))
        await future

    async def advance(self, seconds):
        """Move the clock on by `seconds` and let every timer due by then run to its end."""
        await settle()  # a timer task created just now first reaches its sleep
        self.now += seconds
        for due, future in self.timers:
            if due <= self.now and not future.done():
                future.set_result(None)
        self.timers = [(due, future) for due, future in self.timers if not future.done()]
        await settle()


async def settle():
    """Let the ready tasks run until they wait again: nothing in these rooms waits on real time or I/O."""
    for _ in range(10):
        await asyncio.sleep(0)


def make_room(layout="cramped_room_3", horizon=6, config=None, commits=None, clock=None):
    layout = LAYOUTS[layout]
    agent = GreedyAgent()
    agent.reset(layout=layout, seat=2, n_agents=3, seed=0, rules=RulesConfig(horizon=horizon))
    commits = commits if commits is not None else []

    async def commit(record):
        commits.append(record)

    room = GameRoom(game_id=1, layout=layout, rules=RulesConfig(horizon=horizon), seat_kinds=["human", "human",
                    "agent"], agents={2: agent}, commit=commit, config=config,
                    sleep=(clock or FakeClock()).sleep)
    return room, commits


def test_a_step_closes_only_when_every_seat_has_acted():
    async def scenario():
        room, commits = make_room()
        a, b = Client(), Client()
        await room.attach(0, a.send)
        await room.attach(1, b.send)
        await room.start()
        assert a.last("state").t == 0 and a.last("state").waiting_for == [0, 1]
        assert (await room.submit(0, 0, 4)).type == "ack"
        assert not commits and room.waiting_for() == [1]
        assert (await room.submit(0, 0, 4)).code == "duplicate_action"
        assert (await room.submit(1, 3, 4)).code == "step_not_open"
        await room.submit(1, 0, 2)
        assert [c.t for c in commits] == [0] and commits[0].sources == ["human", "human", "agent"]
        assert a.last("state").t == 1 and b.last("state").t == 1
        for t in range(1, 6):
            await room.submit(0, t, 4)
            await room.submit(1, t, 4)
        assert a.last("game_over").score == commits[-1].score and room.finished.is_set()
        assert (await room.submit(0, 6, 4)).code == "game_over"

    asyncio.run(scenario())


def test_commit_happens_before_the_next_state_is_sent():
    order = []

    async def scenario():
        room, _ = make_room(horizon=3)

        async def commit(record):
            order.append(("commit", record.t))

        room.commit = commit
        client = Client()

        async def send(message):
            if message.type == "state":
                order.append(("state", message.t))

        await room.attach(0, send)
        await room.attach(1, client.send)
        await room.start()
        for t in range(3):
            await room.submit(0, t, 4)
            await room.submit(1, t, 4)

    asyncio.run(scenario())
    assert order == [("state", 0), ("state", 0), ("commit", 0), ("state", 1), ("commit", 1), ("state", 2),
                     ("commit", 2), ("state", 3)]  # the final kitchen, stored before it is shown


def test_deadline_fills_missing_humans_with_stay():
    async def scenario():
        clock = FakeClock()
        room, commits = make_room(horizon=2, config=RoomConfig(deadline_s=0.05), clock=clock)
        await room.attach(0, Client().send)
        await room.start()
        await room.submit(0, 0, 1)
        await clock.advance(0.04)
        assert not commits  # the deadline has not passed
        await clock.advance(0.01)
        assert [c.t for c in commits] == [0]
        await clock.advance(0.05)  # nobody acts at step 1: the next deadline fills both humans
        assert room.finished.is_set()
        assert commits[0].sources == ["human", "timeout_fill", "agent"] and commits[0].actions[1] == 4
        assert commits[1].sources == ["timeout_fill", "timeout_fill", "agent"]

    asyncio.run(scenario())


def test_disconnect_pauses_after_grace_and_reconnect_resumes_with_the_same_step():
    async def scenario():
        clock = FakeClock()
        room, commits = make_room(horizon=4, config=RoomConfig(grace_s=0.05), clock=clock)
        a, b = Client(), Client()
        await room.attach(0, a.send)
        await room.attach(1, b.send)
        await room.start()
        await room.submit(0, 0, 4)
        await room.detach(1, b.send)
        await clock.advance(0.04)
        assert not room.paused  # within the grace period
        await clock.advance(0.01)
        assert a.last("paused").waiting_for == [1] and room.paused
        assert (await room.submit(0, 0, 4)).code == "paused"
        again = Client()
        await room.attach(1, again.send)
        assert again.inbox[0].type == "welcome" and again.last("state").t == 0 and a.last("resumed")
        await room.submit(1, 0, 4)
        assert [c.t for c in commits] == [0]

    asyncio.run(scenario())


def test_a_page_reloaded_while_the_game_waits_for_another_seat_is_told_so_at_once():
    async def scenario():
        clock = FakeClock()
        room, _ = make_room(horizon=4, config=RoomConfig(grace_s=0.01), clock=clock)
        a, b = Client(), Client()
        await room.attach(0, a.send)
        await room.attach(1, b.send)
        await room.start()
        await room.detach(1, b.send)
        await clock.advance(0.01)
        assert room.paused
        await room.detach(0, a.send)
        reloaded = Client()
        await room.attach(0, reloaded.send)
        assert [m.type for m in reloaded.inbox] == ["welcome", "state", "paused"]
        assert reloaded.last("paused").waiting_for == [1] and reloaded.last("paused").reason == "P2 disconnected"
        assert reloaded.last("state").waiting_for == [0, 1]  # the humans only: the agent acted at once

    asyncio.run(scenario())


def test_absent_seats_are_filled_when_configured_and_newer_tabs_supersede():
    async def scenario():
        clock = FakeClock()
        room, commits = make_room(horizon=3, config=RoomConfig(grace_s=0.01, on_absent="fill"), clock=clock)
        first, second, other = Client(), Client(), Client()
        await room.attach(0, first.send)
        await room.attach(0, second.send)
        assert first.inbox[-1].type == "superseded"
        await room.attach(1, other.send)
        await room.start()
        await room.detach(1, other.send)
        await clock.advance(0.01)
        for t in range(3):
            await room.submit(0, t, 4)
        assert [c.sources[1] for c in commits] == ["absent_fill"] * 3

    asyncio.run(scenario())


def test_messages_round_trip_and_errors_name_the_problem():
    for message in (messages.Hello(seat_token="abc", protocol_version=1), messages.Action(t=3, action=5),
                    messages.Ping()):
        assert messages.parse_client(message.model_dump_json()) == message
    room, _ = make_room()
    assert messages.parse_server(room.welcome(0).model_dump_json()) == room.welcome(0)
    assert messages.parse_client('{"type": "action", "t": 1, "action": 7}').code == "malformed"
    assert messages.parse_client('{"type": "jump"}').code == "unknown_type"
    assert messages.parse_client("{" * 5000).code == "frame_too_large"
    assert first_difference({"a": 1}, {"a": 1}) is None


@pytest.mark.parametrize("layout", ["cramped_room_3", "forced_coordination_3"])
def test_agents_play_on_the_same_pre_step_state(layout):
    async def scenario():
        room, commits = make_room(layout=layout, horizon=20)
        await room.attach(0, Client().send)
        await room.attach(1, Client().send)
        await room.start()
        for t in range(20):
            await room.submit(0, t, 4)
            await room.submit(1, t, 4)
        return room, commits

    room, commits = asyncio.run(scenario())
    replay = GreedyAgent()
    replay.reset(layout=room.layout, seat=2, n_agents=3, seed=0, rules=room.rules)
    from agents.policy import History

    history = History(snapshots=[room.history.snapshots[0]])
    for record in commits:
        assert replay.act(history) == record.actions[2]
        history.append(record.actions, record.snapshot)


def test_an_experimenter_pause_holds_the_game_and_resume_resends_the_open_step():
    async def scenario():
        clock = FakeClock()
        room, commits = make_room(horizon=3, config=RoomConfig(grace_s=0.01, on_absent="fill"), clock=clock)
        a, b = Client(), Client()
        await room.attach(0, a.send)
        await room.attach(1, b.send)
        await room.start()
        await room.submit(0, 0, 4)
        await room.hold("a break")
        assert (await room.submit(1, 0, 4)).code == "paused"
        await room.detach(1, b.send)  # an absent seat filled with STAY must not close a held step
        await clock.advance(0.01)
        assert room.waiting_for() == [] and room.absent == {1}  # every seat has an action: only the hold stops it
        assert not commits and room.paused
        await room.release()
        after = [m.type for m in a.inbox][-3:]
        assert after == ["resumed", "state", "state"] and [m.t for m in a.inbox[-2:]] == [0, 1]
        assert [c.t for c in commits] == [0] and commits[0].sources == ["human", "absent_fill", "agent"]

    asyncio.run(scenario())


def test_a_seat_that_never_connects_pauses_and_an_agent_can_take_it():
    async def scenario():
        clock = FakeClock()
        room, commits = make_room(horizon=3, config=RoomConfig(grace_s=0.02), clock=clock)
        a = Client()
        await room.attach(0, a.send)
        await room.start()
        await room.submit(0, 0, 4)
        await clock.advance(0.02)
        assert room.paused and a.last("paused").waiting_for == [1]
        agent = GreedyAgent()
        agent.reset(layout=room.layout, seat=1, n_agents=3, seed=0, rules=room.rules)
        await room.replace(1, agent, "greedy")
        assert not room.paused and [c.t for c in commits] == [0] and commits[0].sources == ["human", "agent", "agent"]
        for t in (1, 2):
            await room.submit(0, t, 4)
        assert room.finished.is_set() and room.seat_kinds == ["human", "agent", "agent"]

    asyncio.run(scenario())


def test_a_seat_whose_participant_left_pauses_at_once():
    async def scenario():
        room, commits = make_room(horizon=3, config=RoomConfig(grace_s=60))
        a, b = Client(), Client()
        await room.attach(0, a.send)
        await room.attach(1, b.send)
        await room.start()
        await room.seat_left(1, "your teammate left the study")
        assert room.paused and a.last("paused").reason == "your teammate left the study"
        assert b.last("superseded") and 1 not in room.clients

    asyncio.run(scenario())


class FlakyStore:
    """A store whose next `refuse` writes fail (as a full disk or a restarted database would), then take them."""

    def __init__(self, refuse=0):
        self.refuse, self.stored, self.attempts = refuse, [], 0

    async def commit(self, record):
        self.attempts += 1
        if self.refuse:
            self.refuse -= 1
            raise OSError("database or disk is full")
        self.stored.append(record)


async def flaky_game(store, clock, horizon=4):
    """A started room on `store` with both humans connected: (room, client of seat 0, client of seat 1)."""
    room, _ = make_room(horizon=horizon, clock=clock, config=RoomConfig(store_retry_s=1.0))
    room.commit = store.commit
    a, b = Client(), Client()
    await room.attach(0, a.send)
    await room.attach(1, b.send)
    await room.start()
    return room, a, b


def test_a_refused_write_pauses_the_game_keeps_every_acked_action_and_goes_on_once_the_store_takes_it():
    async def scenario():
        clock, store = FakeClock(), FlakyStore()
        room, a, b = await flaky_game(store, clock)
        store.refuse = 3  # the step's first write and two retries fail
        assert (await room.submit(0, 0, 3)).type == "ack"
        assert (await room.submit(1, 0, 5)).type == "ack"  # the step closes: its write is refused
        assert room.paused and a.last("paused").reason == STORE_DOWN == b.last("paused").reason
        assert not store.stored and a.last("state").t == 0  # nobody sees a state that is not stored
        assert (await room.submit(0, 0, 4)).code == "paused" and room.waiting_for() == []  # the acked ones stay
        await clock.advance(1.0)  # retry 1: refused; the waits double
        await clock.advance(1.0)
        assert store.attempts == 2 and not store.stored
        await clock.advance(1.0)  # retry 2, 2 s after the first: refused
        await clock.advance(3.9)
        assert store.attempts == 3 and not store.stored and room.paused
        await clock.advance(0.1)  # retry 3, 4 s after the second: stored
        assert [r.t for r in store.stored] == [0] and store.stored[0].actions[:2] == [3, 5]
        assert store.stored[0].sources[:2] == ["human", "human"]
        assert not room.paused and not room.store_error and a.last("resumed") and a.last("state").t == 1
        await room.submit(0, 1, 4)
        await room.submit(1, 1, 4)
        assert [r.t for r in store.stored] == [0, 1]  # the game goes on, every step stored once

    asyncio.run(scenario())


def test_a_hold_during_the_outage_keeps_the_game_paused_after_the_store_recovers_until_it_is_released():
    async def scenario():
        clock, store = FakeClock(), FlakyStore()
        room, a, b = await flaky_game(store, clock)
        store.refuse = 1
        await room.submit(0, 0, 4)
        await room.submit(1, 0, 4)
        await room.hold("checking the room")
        assert a.last("paused").reason == STORE_DOWN  # the store is why it cannot go on, whatever else holds it
        await room.release()  # the experimenter cannot step past a store that refuses the step
        assert room.paused and a.last("paused").reason == STORE_DOWN and not store.stored
        await room.hold("checking the room")
        await clock.advance(1.0)  # the retry stores the step; the hold still stands
        assert [r.t for r in store.stored] == [0] and room.paused and a.last("state").t == 1
        assert a.last("paused").reason == "checking the room"
        await room.release()
        assert not room.paused and a.last("resumed")

    asyncio.run(scenario())


def test_events_the_store_refuses_do_not_stop_a_seat_from_joining_or_leaving():
    async def scenario():
        async def refusing_log(kind, seat, detail):
            raise OSError("read-only file system")

        room, commits = make_room(horizon=2)
        room._write_event = refusing_log
        a = Client()
        await room.attach(0, a.send)
        await room.attach(1, Client().send)
        await room.start()
        await room.detach(0, a.send)
        await room.attach(0, a.send)
        assert a.last("state").t == 0 and not room.paused

    asyncio.run(scenario())


def test_a_release_during_the_outage_plays_the_absent_seat_with_stay_once_the_store_recovers():
    async def scenario():
        clock, store = FakeClock(), FlakyStore()
        room, a, b = await flaky_game(store, clock)
        room.config.grace_s = 0.5
        store.refuse = 1
        await room.submit(0, 0, 4)
        await room.submit(1, 0, 4)  # refused: paused for the store
        await room.detach(1, b.send)
        await clock.advance(0.5)  # seat 1 is absent now too
        await room.release()  # the experimenter plays on without seat 1
        assert room.paused and a.last("paused").reason == STORE_DOWN
        await clock.advance(0.5)  # the retry (1 s after the refusal) stores step 0
        assert [r.t for r in store.stored] == [0] and not room.paused and a.last("resumed")
        await room.submit(0, 1, 4)  # seat 1 plays STAY: the step closes on seat 0's action alone
        assert [r.t for r in store.stored] == [0, 1] and store.stored[1].sources[1] == "absent_fill"

    asyncio.run(scenario())


def test_the_phase_follows_the_facts_and_the_strongest_one_names_the_pause():
    """Waiting for a person, held, the store down: each ends on its own, and the pause always says the strongest."""
    from server.game_loop import RoomPhase

    async def scenario():
        clock, store = FakeClock(), FlakyStore()
        room, a, b = await flaky_game(store, clock, horizon=3)
        room.config.grace_s = 0.5
        assert room.phase is RoomPhase.RUNNING and not room.paused
        await room.detach(1, b.send)
        await clock.advance(0.5)
        assert room.phase is RoomPhase.WAITING and a.last("paused").reason == "P2 disconnected"
        await room.hold("a break")
        assert room.phase is RoomPhase.HELD and a.last("paused").reason == "a break"
        assert a.last("paused").waiting_for == []  # held: the experimenter decides, not the absent seat
        store.refuse = 1
        await room.attach(1, b.send)  # back during the hold: still held
        assert room.phase is RoomPhase.HELD and b.last("paused").reason == "a break"
        await room.release()
        assert room.phase is RoomPhase.RUNNING and a.last("resumed")
        await room.submit(0, 0, 4)
        await room.submit(1, 0, 4)  # the write is refused
        assert room.phase is RoomPhase.STORE_DOWN and a.last("paused").reason == STORE_DOWN
        await room.hold("checking")  # the store outranks the hold
        assert room.phase is RoomPhase.STORE_DOWN and a.last("paused").reason == STORE_DOWN
        await clock.advance(1.0)  # stored: the hold is what is left
        assert room.phase is RoomPhase.HELD and a.last("paused").reason == "checking"
        await room.release()
        for t in (1, 2):
            await room.submit(0, t, 4)
            await room.submit(1, t, 4)
        assert room.phase is RoomPhase.OVER and not room.paused and [r.t for r in store.stored] == [0, 1, 2]

    asyncio.run(scenario())
