import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from overcooked.dynamics import step
from overcooked.enums import Item
from overcooked.layouts import LAYOUTS
from overcooked.rules import RulesConfig
from overcooked.snapshot import from_snapshot, to_snapshot
from overcooked.state import reset

RULES = RulesConfig()
NAMES = sorted(LAYOUTS)


def onion_units(state):
    """Onions anywhere: held, on counters, in pots, and 3 per soup outside a pot."""
    soups = (state.held == Item.SOUP).sum(1) + (state.counter == Item.SOUP).sum(1)
    loose = (state.held == Item.ONION).sum(1) + (state.counter == Item.ONION).sum(1)
    return loose + state.pot_onions.sum(1) + 3 * soups


def dish_units(state):
    """Dishes anywhere; a soup outside a pot sits on a dish."""
    return sum(((state.held == i).sum(1) + (state.counter == i).sum(1)) for i in (Item.DISH, Item.SOUP))


@settings(max_examples=40, deadline=None)
@given(name=st.sampled_from(NAMES), seed=st.integers(0, 2**31 - 1), interact=st.floats(0.1, 0.7))
def test_cells_are_never_shared_and_items_are_conserved(name, seed, interact):
    layout = LAYOUTS[name]
    rng = np.random.default_rng(seed)
    probs = np.full(6, (1 - interact) / 5)
    probs[5] = interact
    state = reset(layout, 8)
    for _ in range(120):
        actions = rng.choice(6, size=(8, layout.n_agents), p=probs)
        nxt, events = step(layout, state, actions, RULES)
        cells = np.sort(nxt.cell, axis=1)
        assert (np.diff(cells, axis=1) > 0).all()
        assert layout.is_floor[nxt.cell].all()
        delivered = events.soup_delivered.sum(1)
        assert (onion_units(nxt) - onion_units(state) == events.onion_from_dispenser.sum(1) - 3 * delivered).all()
        assert (dish_units(nxt) - dish_units(state) == events.dish_from_dispenser.sum(1) - delivered).all()
        state = nxt


@settings(max_examples=20, deadline=None)
@given(name=st.sampled_from(NAMES), seed=st.integers(0, 2**31 - 1))
def test_snapshot_round_trip_is_lossless(name, seed):
    layout = LAYOUTS[name]
    rng = np.random.default_rng(seed)
    state = reset(layout, 4)
    for _ in range(80):
        state, _ = step(layout, state, rng.integers(0, 6, size=(4, layout.n_agents)), RULES)
        for g in range(4):
            snap = to_snapshot(layout, state, RULES, g)
            back = from_snapshot(layout, snap, RULES)
            for field in ("cell", "facing", "held", "counter", "pot_onions", "pot_tick", "t"):
                np.testing.assert_array_equal(getattr(back, field)[0], getattr(state, field)[g])
