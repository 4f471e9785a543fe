import zlib

import numpy as np
import pytest

from overcooked.dynamics import step
from overcooked.layouts import LAYOUTS
from overcooked.rewards import compute_rewards
from overcooked.rules import RulesConfig
from overcooked.snapshot import to_snapshot
from overcooked.state import reset
from tests.overcooked.reference import reference_step

RULES = RulesConfig()
# Interact-heavy random play, so that items, counters and pots are exercised, not only movement.
PROBS = np.array([1, 1, 1, 1, 0.6, 2.4]) / 7.0


@pytest.mark.parametrize("name", sorted(LAYOUTS))
def test_batched_step_matches_reference(name):
    layout = LAYOUTS[name]
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    games = 12
    state = reset(layout, games)
    snaps = [to_snapshot(layout, state, RULES, g) for g in range(games)]
    for _ in range(150):
        actions = rng.choice(6, size=(games, layout.n_agents), p=PROBS)
        state, events = step(layout, state, actions, RULES)
        rewards = compute_rewards(events, RULES)
        for g in range(games):
            snaps[g], sparse, shaped = reference_step(layout, snaps[g], actions[g].tolist())
            assert to_snapshot(layout, state, RULES, g) == snaps[g]
            assert rewards.sparse[g].tolist() == sparse
            assert rewards.shaped[g].tolist() == shaped


def test_batch_of_one_equals_rows_of_a_batch():
    layout = LAYOUTS["counter_circuit"]
    rng = np.random.default_rng(3)
    batch = reset(layout, 5)
    singles = [reset(layout, 1) for _ in range(5)]
    for _ in range(200):
        actions = rng.choice(6, size=(5, 2), p=PROBS)
        batch, _ = step(layout, batch, actions, RULES)
        singles = [step(layout, s, actions[g : g + 1], RULES)[0] for g, s in enumerate(singles)]
    for g, single in enumerate(singles):
        assert to_snapshot(layout, batch, RULES, g) == to_snapshot(layout, single, RULES)
