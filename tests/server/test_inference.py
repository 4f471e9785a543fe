"""Agents acting off the event loop (`server.inference`): batched per network, a slow agent delays only its game."""

import asyncio
import threading
import time
from pathlib import Path

from agents.scripted import GreedyAgent
from agents.specs import load_agent
from overcooked.layouts import LAYOUTS
from overcooked.rules import RulesConfig
from server.game_loop import GameRoom
from server.inference import Inference

ZOO = Path(__file__).parents[2] / "agents" / "zoo"


class SlowAgent(GreedyAgent):
    """Greedy, but every action waits (GIL-free, in its worker thread) until the test lets it go."""

    def __init__(self, go: threading.Event):
        super().__init__()
        self.go = go

    def act(self, history):
        assert self.go.wait(timeout=60), "the test never let the slow agent act"
        return super().act(history)


class BrokenAgent(GreedyAgent):
    def act(self, history):
        raise RuntimeError("weights on fire")


def room(game_id, agent, inference, horizon=3, events=None):
    layout = LAYOUTS["forced_coordination"]
    rules = RulesConfig(horizon=horizon)
    agent.reset(layout=layout, seat=1, n_agents=2, seed=game_id, rules=rules)
    commits = []

    async def commit(record):
        commits.append(record)

    async def log(kind, seat, detail):
        if events is not None:
            events.append((kind, seat, detail))

    game = GameRoom(game_id=game_id, layout=layout, rules=rules, seat_kinds=["human", "agent"],
                    agents={1: agent}, commit=commit, act=inference.act, log=log)
    return game, commits


async def play_human(game, steps):
    """Act as soon as each step is open; returns the wall time of each step."""
    times = []
    for t in range(steps):
        began = time.perf_counter()
        assert (await game.submit(0, t, 4)).type == "ack"
        while game.t == t:  # the step closes once the agent's action arrives
            await asyncio.sleep(0.001)
        times.append(time.perf_counter() - began)
    return times


def test_a_slow_agent_never_delays_another_games_steps():
    """The other games play all their steps while the slow agents are stuck in their first action."""
    go = threading.Event()

    async def scenario():
        inference = Inference(workers=1, solo_workers=4)
        slow = [room(i, SlowAgent(go), inference, horizon=2) for i in range(3)]  # more slow games than workers
        fast, _ = room(9, load_agent(str(ZOO / "forced_coordination" / "mep")), inference, horizon=20)
        scripted, _ = room(10, GreedyAgent(), inference, horizon=20)
        for game, _ in slow:
            await game.start()
        await fast.start()
        await scripted.start()
        slow_tasks = [asyncio.create_task(play_human(game, 2)) for game, _ in slow]
        # a slow agent holding up the others would hang here: the wait turns that into a failure
        await asyncio.wait_for(asyncio.gather(play_human(fast, 20), play_human(scripted, 20)), timeout=30)
        assert fast.is_over and scripted.is_over
        assert all(not commits for _, commits in slow)  # the slow games are still in their first step
        go.set()
        await asyncio.gather(*slow_tasks)
        inference.close()
        return [game for game, _ in slow]

    assert all(game.is_over for game in asyncio.run(scenario()))


def test_games_waiting_at_the_same_moment_share_one_forward_pass():
    spec = str(ZOO / "forced_coordination" / "mep")

    async def scenario():
        inference = Inference(workers=1, window_s=0.02)
        rooms = [room(i, load_agent(spec), inference, horizon=3)[0] for i in range(8)]
        for game in rooms:
            await game.start()
        await asyncio.gather(*(play_human(game, 3) for game in rooms))
        inference.close()
        return inference.stats, rooms

    stats, rooms = asyncio.run(scenario())
    assert all(game.is_over for game in rooms)
    assert stats.requests == 8 * 3 and stats.calls < stats.requests and stats.largest_batch >= 4


def test_inference_runs_outside_the_event_loop_thread():
    seen = []

    class Probe(GreedyAgent):
        def act(self, history):
            seen.append(threading.current_thread().name)
            return super().act(history)

    async def scenario():
        inference = Inference()
        game, _ = room(1, Probe(), inference, horizon=2)
        await game.start()
        await play_human(game, 2)
        inference.close()

    asyncio.run(scenario())
    assert seen and all(name.startswith("agents") for name in seen)


def test_a_failing_agent_plays_stay_and_the_game_goes_on():
    events = []

    async def scenario():
        inference = Inference()
        game, commits = room(1, BrokenAgent(), inference, horizon=3, events=events)
        await game.start()
        await play_human(game, 3)
        inference.close()
        return commits

    commits = asyncio.run(scenario())
    assert [c.sources for c in commits] == [["human", "agent_error"]] * 3
    assert all(c.actions[1] == 4 for c in commits)
    assert events and events[0][:2] == ("agent_error", 1) and "weights on fire" in events[0][2]
