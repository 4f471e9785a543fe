"""Engine state: a batch of games of one layout, held as numpy arrays.

Dimension letters used in every shape comment of this package:
B games, A agents (seats), H rows, W columns, N = H*W flat cells, P pots, T time, C channels.
A cell is addressed by its flat index `y * W + x`; borders are never floor, so a neighbour of a
floor cell is always inside the grid and flat offsets (-W, +W, +1, -1) never wrap.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from overcooked.enums import Direction, Item, Tile
from overcooked.layouts import Layout, agent_regions


@dataclass(frozen=True)
class State:
    """A batch of B games. Arrays are never written after construction; `step` returns a new State."""

    cell: np.ndarray
    """(B, A) int64 flat cell of each agent."""
    facing: np.ndarray
    """(B, A) int64 Direction."""
    held: np.ndarray
    """(B, A) int8 Item."""
    counter: np.ndarray
    """(B, N) int8 Item lying on each cell (only counter cells ever hold one)."""
    pot_onions: np.ndarray
    """(B, P) int64 onions in each pot, 0..3."""
    pot_tick: np.ndarray
    """(B, P) int64 cooking tick; -1 = idle or empty, cook_time = ready (it stops there)."""
    t: np.ndarray
    """(B,) int64 timestep (steps taken in this game)."""

    @property
    def batch_size(self) -> int:
        return int(self.cell.shape[0])

    @property
    def n_agents(self) -> int:
        return int(self.cell.shape[1])

    def pos(self, width: int) -> np.ndarray:
        """(B, A, 2) int64 (x, y) of each agent."""
        return np.stack([self.cell % width, self.cell // width], axis=-1)

    def take(self, index: np.ndarray | slice) -> State:
        """Select games along the batch dimension (e.g. one game: `state.take(slice(0, 1))`)."""
        return State(**{name: getattr(self, name)[index] for name in _FIELDS})


_FIELDS = ("cell", "facing", "held", "counter", "pot_onions", "pot_tick", "t")


def reset(layout: Layout, num_games: int) -> State:
    """The standard start: agents on the layout's start cells, all facing NORTH, nothing anywhere."""
    b, a, p = num_games, layout.n_agents, layout.n_pots
    return State(
        cell=np.broadcast_to(layout.start_cell, (b, a)).copy(),
        facing=np.full((b, a), Direction.NORTH, dtype=np.int64),
        held=np.full((b, a), Item.NOTHING, dtype=np.int8),
        counter=np.zeros((b, layout.height * layout.width), dtype=np.int8),
        pot_onions=np.zeros((b, p), dtype=np.int64),
        pot_tick=np.full((b, p), -1, dtype=np.int64),
        t=np.zeros(b, dtype=np.int64),
    )


START_ITEMS = np.array([Item.ONION, Item.DISH, Item.SOUP], dtype=np.int8)
START_ITEM_WEIGHTS = (0.6, 0.2, 0.2)
"""What a randomised start puts in a hand or on a counter: overcooked-ai's draw for a held object."""


def hand_off_counters(layout: Layout) -> np.ndarray:
    """(K,) flat cells of the plain counters that two or more seats can reach (where items change hands), sorted."""
    reach = agent_regions(layout)
    shared = {cell for i, tiles in enumerate(reach) for cell in tiles if any(cell in other for other in reach[i + 1:])}
    cells = [y * layout.width + x for x, y in shared if layout.terrain[y, x] == Tile.COUNTER]
    return np.array(sorted(cells), dtype=np.int64)


class RandomStarts:
    """Start states with items placed at random, each episode a fresh draw (a training variant; docs/engine.md).

    Agents start on their start cells, facing north, at t = 0, as in `reset`. Then, each independently with
    probability `prob`: every hand holds an onion, a dish or a ready soup (0.6 / 0.2 / 0.2, as overcooked-ai's
    `get_random_start_state_fn` draws a held object); every pot holds 1-3 onions, a full one already cooking at a
    uniform tick in 1..cook_time (a full pot's tick is never below 1 after a step); and for every seat one item of the
    same draw lies on a hand-off counter (`hand_off_counters`), distinct counters. Every state drawn is one the
    dynamics could reach. `prob = 0` gives `reset`'s start. Draws come from the sampler's own numpy generator.

    Examples:
        >>> from overcooked.layouts import LAYOUTS
        >>> starts = RandomStarts(LAYOUTS["forced_coordination"], 0.5, cook_time=20, seed=0)
        >>> state = starts(4)
        >>> state.batch_size, int(state.t.max())
        (4, 0)
    """

    def __init__(self, layout: Layout, prob: float, *, cook_time: int, seed: int) -> None:
        if not 0.0 <= prob <= 1.0:
            raise ValueError(f"random start probability must be in [0, 1], got {prob}")
        if cook_time < 1:
            raise ValueError(f"cook_time must be at least 1, got {cook_time}")
        self.layout, self.prob, self.cook_time = layout, prob, cook_time
        self.counters = hand_off_counters(layout)
        self.rng = np.random.default_rng(seed)

    def __call__(self, num_games: int) -> State:
        start, rng, p = reset(self.layout, num_games), self.rng, self.prob
        b, a = start.cell.shape
        held = np.where(rng.random((b, a)) < p, self._items((b, a)), Item.NOTHING).astype(np.int8)
        onions = np.where(rng.random(start.pot_onions.shape) < p, rng.integers(1, 4, start.pot_onions.shape), 0)
        tick = np.where(onions == 3, rng.integers(1, self.cook_time + 1, onions.shape), -1)
        counter = start.counter.copy()
        if len(self.counters):
            k = min(a, len(self.counters))  # one item per seat at most, on distinct counters
            cells = self.counters[np.argsort(rng.random((b, len(self.counters))), axis=1)[:, :k]]  # (B, k)
            items = np.where(rng.random((b, k)) < p, self._items((b, k)), Item.NOTHING).astype(np.int8)
            np.put_along_axis(counter, cells, items, axis=1)
        return State(cell=start.cell, facing=start.facing, held=held, counter=counter,
                     pot_onions=onions.astype(np.int64), pot_tick=tick.astype(np.int64), t=start.t)

    def _items(self, shape: tuple[int, ...]) -> np.ndarray:
        return START_ITEMS[self.rng.choice(len(START_ITEMS), size=shape, p=START_ITEM_WEIGHTS)]

    def state_dict(self) -> dict[str, Any]:
        """The generator's state, so that a resumed run draws the starts it would have drawn."""
        return {"rng": self.rng.bit_generator.state}

    def load_state_dict(self, payload: dict[str, Any]) -> None:
        self.rng.bit_generator.state = payload["rng"]


class CounterShuffle:
    """Items moved from one hand-off counter to another between steps (a training variant; docs/engine.md).

    After every step, in each game with probability `prob`: one item lying on a hand-off counter
    (`hand_off_counters`), drawn uniformly, moves to an empty hand-off counter drawn uniformly among those the same
    seats can reach, if there is one. So an item handed over never stays on the cell its giver chose, and a learner
    meets hand-offs on every cell of a shared counter, not only where its pool's teams put them. Items elsewhere,
    hands and pots are left alone; every state it makes is one the dynamics could reach. Draws come from the
    shuffle's own numpy generator.

    Examples:
        >>> import dataclasses
        >>> from overcooked.layouts import LAYOUTS
        >>> layout = LAYOUTS["forced_coordination"]
        >>> state = reset(layout, 1)
        >>> counter = state.counter.copy()
        >>> counter[0, 1 * layout.width + 2] = Item.ONION  # an onion on (2, 1)
        >>> moved = CounterShuffle(layout, 1.0, seed=0)(dataclasses.replace(state, counter=counter))
        >>> [(int(c) % layout.width, int(c) // layout.width) for c in np.flatnonzero(moved.counter[0])]
        [(2, 3)]
    """

    def __init__(self, layout: Layout, prob: float, *, seed: int) -> None:
        if not 0.0 <= prob <= 1.0:
            raise ValueError(f"counter shuffle probability must be in [0, 1], got {prob}")
        self.prob = prob
        self.counters = hand_off_counters(layout)
        reach = agent_regions(layout)
        seats = [frozenset(i for i, tiles in enumerate(reach) if (c % layout.width, c // layout.width) in tiles)
                 for c in self.counters]
        ids = {reached: i for i, reached in enumerate(dict.fromkeys(seats))}
        self.group = np.array([ids[reached] for reached in seats], dtype=np.int64)
        """(K,) which counters the same seats reach: an item moves only within its group."""
        self.rng = np.random.default_rng(seed)

    def __call__(self, state: State) -> State:
        if not len(self.counters):
            return state
        games = np.flatnonzero(self.rng.random(state.batch_size) < self.prob)
        counter = state.counter
        for b in games:
            items = counter[b, self.counters]
            full = np.flatnonzero(items != Item.NOTHING)
            if not len(full):
                continue
            source = full[self.rng.integers(len(full))]
            free = np.flatnonzero((items == Item.NOTHING) & (self.group == self.group[source]))
            if not len(free):
                continue
            target = free[self.rng.integers(len(free))]
            if counter is state.counter:
                counter = counter.copy()  # State arrays are never written
            counter[b, self.counters[target]] = counter[b, self.counters[source]]
            counter[b, self.counters[source]] = Item.NOTHING
        return state if counter is state.counter else dataclasses.replace(state, counter=counter)

    def state_dict(self) -> dict[str, Any]:
        """The generator's state, so that a resumed run draws the moves it would have drawn."""
        return {"rng": self.rng.bit_generator.state}

    def load_state_dict(self, payload: dict[str, Any]) -> None:
        self.rng.bit_generator.state = payload["rng"]


def stack(states: list[State]) -> State:
    """Concatenate single games or batches of the same layout along the batch dimension."""
    return State(**{name: np.concatenate([getattr(s, name) for s in states]) for name in _FIELDS})


def where(mask: np.ndarray, a: State, b: State) -> State:
    """Per game, `a` where `mask` (B,) is true, else `b` (used by autoreset)."""
    out = {}
    for name in _FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        m = mask.reshape((-1,) + (1,) * (x.ndim - 1))
        out[name] = np.where(m, x, y)
    return State(**out)
