"""A thin stateful vector environment over the pure engine (no game rules here).

`VectorEnv` holds B games of one layout, steps them together and resets finished games in the same
call: Gymnasium's `AutoresetMode.SAME_STEP`. A game ends only by truncation at the horizon (the
reference MDP has no terminal states), so `terminated` is always False. The returned observation of a
game that just ended is already the first observation of its next episode; the state it ended in is
`final_state`. The standard start is deterministic, so the environment holds no random generator; a
`starts` sampler (`overcooked.state.RandomStarts`) and a `shuffle` (`overcooked.state.CounterShuffle`) hold
their own.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from overcooked.dynamics import Events, step
from overcooked.layouts import Layout
from overcooked.observe import encode_grid, encode_vector
from overcooked.rewards import Rewards, compute_rewards
from overcooked.rules import RulesConfig
from overcooked.state import State, reset, where

Encoding = Literal["grid", "vector", "none"]
AUTORESET_MODE = "SAME_STEP"


@dataclass(frozen=True)
class Transition:
    """What one `VectorEnv.step` returns."""

    observation: np.ndarray | None
    """(B, A, ...) per-agent observations after autoreset, or None with encoding "none"."""
    rewards: Rewards
    events: Events
    terminated: np.ndarray
    """(B,) bool, always False (no terminal states)."""
    truncated: np.ndarray
    """(B,) bool: the game reached the horizon at this step and was reset."""
    final_state: State
    """The state every game reached at this step, before any reset."""


class VectorEnv:
    """B games of one layout with same-step autoreset.

    Examples:
        >>> from overcooked.layouts import LAYOUTS
        >>> env = VectorEnv(LAYOUTS["cramped_room"], num_games=8, encoding="vector")
        >>> obs = env.reset()
        >>> out = env.step(np.full((8, 2), 4))
        >>> obs.shape == out.observation.shape
        True
    """

    def __init__(
        self, layout: Layout, num_games: int, rules: RulesConfig | None = None, encoding: Encoding = "grid",
        starts: Callable[[int], State] | None = None, shuffle: Callable[[State], State] | None = None,
    ) -> None:
        """Hold `num_games` games of `layout` at their start.

        `starts(num_games)`, where given, draws every episode's start states instead of the standard start;
        `shuffle(state)`, where given, changes every state a step leads to before it is observed (a training
        variant: `overcooked.state.CounterShuffle`).
        """
        if num_games < 1:
            raise ValueError(f"num_games must be at least 1, got {num_games}")
        if encoding not in ("grid", "vector", "none"):
            raise ValueError(f"unknown encoding {encoding!r}; use 'grid', 'vector' or 'none'")
        self.layout, self.num_games, self.encoding = layout, num_games, encoding
        self.rules = rules or RulesConfig()
        self._start = reset(layout, num_games)
        self.starts, self.shuffle = starts, shuffle
        self.state = self._fresh_start()

    def observe(self) -> np.ndarray | None:
        """Observations of the current state in the configured encoding."""
        if self.encoding == "grid":
            return encode_grid(self.layout, self.state, self.rules)
        if self.encoding == "vector":
            return encode_vector(self.layout, self.state, self.rules)
        return None

    def reset(self) -> np.ndarray | None:
        """Put every game at its start (the standard one, or a fresh draw of `starts`) and return the observations."""
        self.state = self._fresh_start()
        return self.observe()

    def _fresh_start(self) -> State:
        """Every game's next start: the standard one, or a fresh draw of `starts`."""
        return self._start if self.starts is None else self.starts(self.num_games)

    def step(self, actions: np.ndarray) -> Transition:
        """Step every game with (B, A) actions; games reaching the horizon restart at once."""
        final, events = step(self.layout, self.state, actions, self.rules)
        if self.shuffle is not None:
            final = self.shuffle(final)
        truncated = final.t >= self.rules.horizon
        self.state = where(truncated, self._fresh_start(), final) if truncated.any() else final
        return Transition(
            observation=self.observe(),
            rewards=compute_rewards(events, self.rules),
            events=events,
            terminated=np.zeros(self.num_games, dtype=bool),
            truncated=truncated,
            final_state=final,
        )
