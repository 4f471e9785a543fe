"""Behaviour-cloned human models (`bc`, `hproxy`; made by `training.algorithms.bc`) played through the agent interface.

A BC policy directory is an MLP policy directory (`agents.checkpoints`) whose meta.json says `method`
"bc" or "hproxy" and lists the features it was trained without (`encoder.masked`: the two time features,
since the human game lasted 180 s and these are 400-step games). The agent masks the same features, so
its play does not depend on the horizon, and it has no trained horizons to warn about.

The unstuck rule (`agents.checkpoints.MLPPolicyAgent`) is on for a BC model unless its meta.json says otherwise
(`BCAgent(directory, unstuck=False)` turns it off). It is Carroll et al.'s: their BC agent otherwise walks into a
wall or waits forever when its partner does not do what a person would.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch

from agents.checkpoints import MLPPolicyAgent
from agents.policy import History
from overcooked.rules import RulesConfig

TIME_FEATURES = (-2, -1)
"""Positions of the vector encoder's time features (t / horizon, the ending-soon flag): the last two."""


def mask_time(features: np.ndarray) -> np.ndarray:
    """Features (..., F) with the time features zeroed (a copy)."""
    out = np.array(features, dtype=np.float32, copy=True)
    out[..., list(TIME_FEATURES)] = 0.0
    return out


class BCAgent(MLPPolicyAgent):
    """A cloned human model: masked time features, sampled actions, the unstuck rule."""

    unstuck_default = True

    def __init__(self, directory: Path, deterministic: bool = False, unstuck: bool | None = None) -> None:
        super().__init__(directory, deterministic, unstuck)
        masked = self.meta["encoder"].get("masked")
        if masked is None or sorted(masked) != sorted(TIME_FEATURES):
            raise ValueError(f"{directory}: a BC policy's encoder must list masked features {list(TIME_FEATURES)}, "
                             f"got {masked!r}")

    def horizon_note(self, rules: RulesConfig) -> str | None:
        return None  # the time features are masked: any horizon plays like the human game

    @classmethod
    def observe_batch(cls, agents: Sequence[MLPPolicyAgent], histories: Sequence[History]) -> torch.Tensor:
        return torch.from_numpy(mask_time(super().observe_batch(agents, histories).numpy()))


def load_bc(directory: Path) -> BCAgent:
    """The `agents.specs` loader for `bc` and `hproxy` policy directories."""
    return BCAgent(directory)
