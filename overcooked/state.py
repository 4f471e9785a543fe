"""Engine state: a batch of games of one layout, held as numpy arrays.

Dimension letters used in every shape comment of this package:
B games, A agents (seats), H rows, W columns, N = H*W flat cells, P pots, T time, C channels.
A cell is addressed by its flat index `y * W + x`; borders are never floor, so a neighbour of a
floor cell is always inside the grid and flat offsets (-W, +W, +1, -1) never wrap.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from overcooked.enums import Direction, Item
from overcooked.layouts import Layout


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
