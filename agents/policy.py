"""The agent interface: one object plays one seat of one game, from the game's history.

Used by the server, evaluation and plugins alike. `history.snapshots[-1]` is the current state (the
JSON snapshot schema of `overcooked.snapshot`); `history.actions[t]` is the joint action taken at step t,
so `len(history.snapshots) == len(history.actions) + 1`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

from overcooked.layouts import Layout


@dataclass
class History:
    """What an agent may see of its game: every snapshot so far and the joint actions between them."""

    snapshots: list[dict[str, Any]] = field(default_factory=list)
    actions: list[list[int]] = field(default_factory=list)

    def append(self, joint_action: list[int], snapshot: dict[str, Any]) -> None:
        """Record one step: the joint action taken in the current state, then the state it led to."""
        self.actions.append(list(joint_action))
        self.snapshots.append(snapshot)


@runtime_checkable
class Agent(Protocol):
    """A policy for one seat. `reset` starts a game; `act` is called once per step."""

    def reset(self, *, layout: Layout, seat: int, n_agents: int, seed: int) -> None:
        """Prepare to play `seat` of a new game on `layout`."""

    def act(self, history: History) -> int:
        """The action index (0..5: NORTH, SOUTH, EAST, WEST, STAY, INTERACT) for the current state."""
