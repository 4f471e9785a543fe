"""Play games with one agent per seat through the agent interface (used by tests and evaluation).

`play_games` plays many games of one layout in lockstep, as one batch of the engine: every step, each
game's agents see their own game's history, and agents that share a network act for all games in one
forward pass (`agents.policy.act_many`), so B games cost far less than B times one game. Each game is
the game `play_game` would play with the same agents and seed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from agents.policy import Agent, History, act_many
from overcooked.dynamics import step
from overcooked.layouts import Layout
from overcooked.rewards import compute_rewards
from overcooked.rules import RulesConfig
from overcooked.snapshot import to_snapshot
from overcooked.state import State, reset


@dataclass(frozen=True)
class GameResult:
    """Outcome of one game. `score` = all sparse + shaped rewards of all agents (the team task score)."""

    score: int
    deliveries: int
    sparse_by_seat: list[int]
    shaped_by_seat: list[int]
    history: History


def agent_seed(seed: int, seat: int) -> int:
    """The seed an agent at `seat` of the game seeded `seed` is reset with."""
    return seed * 1000 + seat


def start_histories(layout: Layout, state: State, rules: RulesConfig, games: Sequence[int]) -> list[History]:
    """A History for each listed game of the batch `state`, holding that game's current snapshot."""
    return [History(snapshots=[to_snapshot(layout, state, rules, g)]) for g in games]


def extend_histories(histories: Sequence[History], layout: Layout, state: State, rules: RulesConfig,
                     joint: np.ndarray, games: Sequence[int]) -> None:
    """Record one lockstep step of the listed games: game g's joint action `joint[g]` and its snapshot in `state`.

    `joint` is (B, A), the actions every game of the batch took; `state` is the batch they led to;
    `histories[i]` is the History of game `games[i]`.
    """
    for g, history in zip(games, histories, strict=True):
        history.append(joint[g].tolist(), to_snapshot(layout, state, rules, g))


def play_game(
    layout: Layout, agents: Sequence[Agent], *, rules: RulesConfig | None = None, seed: int = 0
) -> GameResult:
    """Reset every agent for its seat under the game's `rules` (default `RulesConfig()`), then play its horizon."""
    return play_games(layout, [agents], rules=rules, seeds=[seed])[0]


def play_games(
    layout: Layout, lineups: Sequence[Sequence[Agent]], *, rules: RulesConfig | None = None,
    seeds: Sequence[int],
) -> list[GameResult]:
    """Play one game per lineup (its agents, in seat order) and seed, all at once; results in lineup order.

    Every agent object plays one seat of one game, since it keeps that game's state: an object listed
    twice is refused.
    """
    rules = rules or RulesConfig()
    n = layout.n_agents
    if len(lineups) != len(seeds):
        raise ValueError(f"{len(lineups)} lineups but {len(seeds)} seeds")
    if not lineups:
        return []
    for lineup in lineups:
        if len(lineup) != n:
            raise ValueError(f"layout {layout.name!r} has {n} seats, got {len(lineup)} agents")
    agents = [agent for lineup in lineups for agent in lineup]
    if len({id(agent) for agent in agents}) != len(agents):
        raise ValueError("an agent object is listed at two seats; give every seat of every game its own agent")
    for lineup, seed in zip(lineups, seeds, strict=True):
        for seat, agent in enumerate(lineup):
            agent.reset(layout=layout, seat=seat, n_agents=n, seed=agent_seed(seed, seat), rules=rules)
    games = len(lineups)
    state = reset(layout, games)
    histories = start_histories(layout, state, rules, range(games))
    seat_histories = [history for history in histories for _ in range(n)]  # aligned with `agents`
    sparse = np.zeros((games, n), dtype=np.int64)
    shaped = np.zeros((games, n), dtype=np.int64)
    deliveries = np.zeros(games, dtype=np.int64)
    for _ in range(rules.horizon):
        joint = np.array(act_many(agents, seat_histories), dtype=np.int64).reshape(games, n)
        state, events = step(layout, state, joint, rules)
        rewards = compute_rewards(events, rules)
        sparse += rewards.sparse
        shaped += rewards.shaped
        deliveries += events.soup_delivered.reshape(games, -1).sum(axis=1)
        extend_histories(histories, layout, state, rules, joint, range(games))
    return [GameResult(score=int(sparse[g].sum() + shaped[g].sum()), deliveries=int(deliveries[g]),
                       sparse_by_seat=sparse[g].tolist(), shaped_by_seat=shaped[g].tolist(), history=histories[g])
            for g in range(games)]
