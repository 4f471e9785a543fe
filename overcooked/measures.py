"""How a team worked, not only what it scored: objective teamwork measures of games, from the engine's events.

`Tracker` follows B games step by step (`step(before, after, events)`, the state each step was taken in, the state
it led to and its `Events`); `replay` plays one recorded game through the engine and returns its measures. Every
count is per seat (A) or per ordered pair of seats (A x A), per game. The definitions, units and sources:

* **Contribution** (count). The soup chain's sub-tasks each seat did: `onions` taken (from the box or a counter),
  `potted`, `dishes` taken, `soups` plated (taken from a pot, or a plated soup from a counter) and `served`;
  `chain` is their sum, and `share` a seat's part of its team's chain (NaN while the team did none).
* **Hand-offs** (count). `hand_offs[g, i, j]`: items seat i put on a counter that seat j (j != i) later took.
  Taking back one's own item is no hand-off. `hand_off_wait` (steps): how long, on average, those items lay on
  the counter between the put and the take (NaN without hand-offs): a middle seat that waits for a hand-off that
  never comes, or a seat that leaves its partner's items lying, shows here.
* **Interdependence** (share). `enabled[g, i, j]`: the part of seat j's useful actions (its chain sub-tasks and
  its items put down) that took an item seat i had put down. After "Who is Helping Whom? Analyzing
  Inter-dependencies to Evaluate Cooperation in Human-AI Teaming"; ours counts only the enabling that passes
  through a counter, which is what the engine can see.
* **Fluency** (share of steps). After Hoffman, "Evaluating Fluency in Human-Robot Collaboration" (IEEE THMS 2019):
  `idle` is a seat's share of steps in which it neither moved, turned nor changed anything by INTERACT; `concurrent`
  the share of steps in which every seat was active (not idle). Hoffman's functional delay (waiting for a partner
  to finish) is `hand_off_wait` here: in lockstep play, waiting shows as time between a put and the take.
* **Counters** (count). `put_down`: items a seat put on a counter; `picked_up`: items it took from one (its own
  or a teammate's).
* **Moves and interacts that did little** (count). `blocked` moves (a direction chosen, the cell kept: terrain or a
  collision; this includes turning towards a counter, which is how a chef comes to face one, so it is not all
  waste), `noop_interacts` (INTERACT that changed nothing) and `still` (steps with neither a new cell nor a new
  facing).

Examples:
    >>> from overcooked.layouts import LAYOUTS
    >>> m = replay(LAYOUTS["cramped_room"], [[4, 4], [0, 4]])  # both stay, then seat 0 walks north
    >>> m["idle"].tolist(), m["concurrent"].tolist()
    ([[0.5, 1.0]], [0.0])
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from overcooked.dynamics import Events, step
from overcooked.enums import Interaction
from overcooked.layouts import Layout
from overcooked.rules import RulesConfig
from overcooked.state import State, reset

CHAIN = {
    "onions": (Interaction.ONION_FROM_DISPENSER, Interaction.ONION_FROM_COUNTER),
    "potted": (Interaction.ONION_POTTED,),
    "dishes": (Interaction.DISH_FROM_DISPENSER, Interaction.DISH_FROM_COUNTER),
    "soups": (Interaction.SOUP_FROM_POT, Interaction.SOUP_FROM_COUNTER),
    "served": (Interaction.SOUP_DELIVERED,),
}
"""The soup chain's sub-tasks and the interactions each counts."""
TAKEN_FROM_COUNTER = (Interaction.ONION_FROM_COUNTER, Interaction.DISH_FROM_COUNTER, Interaction.SOUP_FROM_COUNTER)
PUT_ON_COUNTER = (Interaction.ONION_TO_COUNTER, Interaction.DISH_TO_COUNTER, Interaction.SOUP_TO_COUNTER)
NOBODY = -1
COUNTED = (*CHAIN, "put_down", "picked_up", "blocked", "noop_interacts", "still", "idle")
"""The per-seat step counts `Tracker` keeps (idle becomes a share in `result`)."""

PER_SEAT = (*CHAIN, "chain", "share", "put_down", "picked_up", "idle", "blocked", "noop_interacts", "still")
"""The measures with one value per seat (arrays (B, A)); `hand_offs` and `enabled` are (B, A, A), `concurrent`,
`hand_off_wait` and `steps` (B,)."""


class Tracker:
    """Accumulates the measures of B games, one step at a time."""

    def __init__(self, layout: Layout, games: int) -> None:
        a, n = layout.n_agents, layout.height * layout.width
        self.layout, self.games = layout, games
        self.counts = {name: np.zeros((games, a), dtype=np.int64) for name in COUNTED}
        self.hand_offs = np.zeros((games, a, a), dtype=np.int64)
        self.waited = np.zeros(games, dtype=np.int64)
        self.concurrent = np.zeros(games, dtype=np.int64)
        self.steps = np.zeros(games, dtype=np.int64)
        self.putter = np.full((games, n), NOBODY, dtype=np.int64)
        """(B, N) the seat whose item lies on each cell (NOBODY: none, or it lay there from the start)."""
        self.put_at = np.zeros((games, n), dtype=np.int64)
        """(B, N) the step at which that item was put down."""

    def step(self, before: State, after: State, events: Events) -> None:
        """Count one step of every game: `before` the state the agents acted in, `after` the one it led to."""
        codes = events.interaction
        games = np.arange(self.games)
        for name, kinds in CHAIN.items():
            self.counts[name] += np.isin(codes, [int(k) for k in kinds])
        self.counts["put_down"] += np.isin(codes, [int(k) for k in PUT_ON_COUNTER])
        self.counts["picked_up"] += np.isin(codes, [int(k) for k in TAKEN_FROM_COUNTER])
        self.counts["blocked"] += events.move_blocked
        self.counts["noop_interacts"] += codes == Interaction.NOOP
        still = (after.cell == before.cell) & (after.facing == before.facing)
        idle = still & ~events.effective_interact
        self.counts["still"] += still
        self.counts["idle"] += idle
        self.concurrent += ~idle.any(axis=1)
        # INTERACT never moves an agent: the cell it worked on is the one it faced in `before`. Agents act in
        # seat order, as the engine resolves them, so an item put down and taken in the same step is followed.
        faced = before.cell + self.layout.move_offset[before.facing]
        for seat in range(before.n_agents):
            cell = faced[:, seat]
            took = np.isin(codes[:, seat], [int(k) for k in TAKEN_FROM_COUNTER])
            giver = self.putter[games, cell]
            handed = took & (giver != NOBODY) & (giver != seat)
            np.add.at(self.hand_offs, (games[handed], giver[handed], seat), 1)
            self.waited[handed] += self.steps[handed] - self.put_at[games[handed], cell[handed]]
            self.putter[games[took], cell[took]] = NOBODY
            put = np.isin(codes[:, seat], [int(k) for k in PUT_ON_COUNTER])
            self.putter[games[put], cell[put]] = seat
            self.put_at[games[put], cell[put]] = self.steps[put]
        self.steps += 1

    def result(self) -> dict[str, np.ndarray]:
        """Every measure (see the module doc), as arrays over the games."""
        out: dict[str, np.ndarray] = {name: self.counts[name].copy() for name in COUNTED if name != "idle"}
        chain = np.sum([self.counts[name] for name in CHAIN], axis=0)
        out["chain"] = chain
        team = chain.sum(axis=1, keepdims=True)
        with np.errstate(invalid="ignore", divide="ignore"):
            out["share"] = np.where(team > 0, chain / np.maximum(team, 1), np.nan)
            steps = np.maximum(self.steps, 1)[:, None]
            out["idle"] = self.counts["idle"] / steps
            out["concurrent"] = self.concurrent / steps[:, 0]
            useful = (chain + self.counts["put_down"])[:, None, :]  # (B, 1, A): the taker's useful actions
            out["enabled"] = np.where(useful > 0, self.hand_offs / np.maximum(useful, 1), np.nan)
            total = self.hand_offs.sum(axis=(1, 2))
            out["hand_off_wait"] = np.where(total > 0, self.waited / np.maximum(total, 1), np.nan)
        out["hand_offs"] = self.hand_offs.copy()
        out["steps"] = self.steps.copy()
        return out


def replay(layout: Layout, actions: Sequence[Sequence[int]], rules: RulesConfig | None = None) -> dict[str, Any]:
    """The measures of one game played from the layout's start with these joint actions (one game: B = 1)."""
    rules = rules or RulesConfig()
    state = reset(layout, 1)
    tracker = Tracker(layout, 1)
    for joint in actions:
        after, events = step(layout, state, np.asarray([joint], dtype=np.int64), rules)
        tracker.step(state, after, events)
        state = after
    return tracker.result()


def replay_many(layout: Layout, games: Sequence[Sequence[Sequence[int]]],
                rules: RulesConfig | None = None) -> dict[str, Any]:
    """The measures of many recorded games of one layout, replayed together; every game as long as the first."""
    rules = rules or RulesConfig()
    actions = np.asarray(games, dtype=np.int64)  # (G, T, A)
    if actions.ndim != 3:
        raise ValueError("replay_many needs games of equal length (G games x T steps x A seats)")
    state = reset(layout, actions.shape[0])
    tracker = Tracker(layout, actions.shape[0])
    for t in range(actions.shape[1]):
        after, events = step(layout, state, actions[:, t], rules)
        tracker.step(state, after, events)
        state = after
    return tracker.result()


def seat_rows(measures: dict[str, np.ndarray], game: int = 0) -> list[dict[str, float]]:
    """One game's per-seat measures as one plain dict per seat (for tables and files)."""
    a = measures["chain"].shape[1]
    rows = []
    for seat in range(a):
        row = {name: float(measures[name][game, seat]) for name in PER_SEAT}
        row["hand_offs_given"] = float(measures["hand_offs"][game, seat].sum())
        row["hand_offs_received"] = float(measures["hand_offs"][game, :, seat].sum())
        rows.append(row)
    return rows
