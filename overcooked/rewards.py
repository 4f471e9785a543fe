"""Rewards from events: sparse (delivery) and shaped (potting, soup pickup, useful dish pickup)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from overcooked.dynamics import Events
from overcooked.enums import Interaction
from overcooked.rules import RulesConfig


@dataclass(frozen=True)
class Rewards:
    """Per-agent rewards of one step, credited to the acting agent as overcooked-ai does."""

    sparse: np.ndarray
    """(B, A) int64: delivery reward to the delivering agent."""
    shaped: np.ndarray
    """(B, A) int64: potting, soup pickup from a pot, useful dish pickup."""

    @property
    def team_total(self) -> np.ndarray:
        """(B,) int64: all agents' sparse + shaped; the paper's per-step team score and r_env."""
        return (self.sparse + self.shaped).sum(axis=1)


def compute_rewards(events: Events, rules: RulesConfig) -> Rewards:
    """Derive rewards from one step's events."""
    sparse_table, shaped_table = _tables(rules)
    shaped = shaped_table[events.interaction]
    if rules.dish_pickup_reward:
        shaped = shaped + rules.dish_pickup_reward * events.useful_dish_pickup
    return Rewards(sparse=sparse_table[events.interaction], shaped=shaped)


@cache
def _tables(rules: RulesConfig) -> tuple[np.ndarray, np.ndarray]:
    """Reward of each Interaction code: (sparse, shaped)."""
    sparse_table = np.zeros(len(Interaction), dtype=np.int64)
    sparse_table[Interaction.SOUP_DELIVERED] = rules.delivery_reward
    shaped_table = np.zeros(len(Interaction), dtype=np.int64)
    shaped_table[Interaction.ONION_POTTED] = rules.onion_in_pot_reward
    shaped_table[Interaction.SOUP_FROM_POT] = rules.soup_pickup_reward
    return sparse_table, shaped_table
