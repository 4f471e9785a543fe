import collections
import itertools
import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from study.assign import new_code, next_slot, order_for_slot, partner_orders, shown_names

LABELS = ("MEP", "GAMMA", "IBTS")


def test_orders_are_all_six_permutations_seeded_per_condition():
    orders = partner_orders(LABELS, seed=3, condition="1h1a")
    assert sorted(orders) == sorted(itertools.permutations(LABELS))
    assert orders == partner_orders(LABELS, seed=3, condition="1h1a")
    assert orders != partner_orders(LABELS, seed=3, condition="2h1a") or orders != partner_orders(
        LABELS, seed=4, condition="1h1a")


@pytest.mark.parametrize("n", range(1, 40))
def test_latin_balance_over_any_n(n):
    orders = partner_orders(LABELS, seed=0, condition="1h1a")
    held = []
    for _ in range(n):
        held.append(next_slot(held))
    counts = collections.Counter(order_for_slot(orders, slot) for slot in held)
    full = [counts.get(order, 0) for order in orders]
    assert max(full) - min(full) <= 1
    if n % 6 == 0:  # every partner holds every position equally often over complete cycles
        for position in range(3):
            per_label = collections.Counter(order_for_slot(orders, s)[position] for s in held)
            assert set(per_label.values()) == {n // 3}


@settings(max_examples=60, deadline=None)
@given(st.lists(st.booleans(), min_size=1, max_size=60), st.integers(0, 10_000))
def test_backfill_keeps_the_live_units_balanced(drops, seed):
    """Units arrive; some drop out (freeing their slot); the live units always hold slots 0..n-1 once refilled."""
    orders = partner_orders(LABELS, seed=seed, condition="2h1a")
    rng = random.Random(seed)
    live: list[int] = []
    for is_drop in drops:
        if is_drop and live:
            live.remove(rng.choice(live))
        live.append(next_slot(live))
        assert sorted(live) == list(range(len(live)))
        counts = collections.Counter(order_for_slot(orders, s) for s in live)
        full = [counts.get(order, 0) for order in orders]
        assert max(full) - min(full) <= 1


def test_a_dropped_unit_frees_its_order_for_the_next():
    orders = partner_orders(LABELS, seed=0, condition="1h1a")
    held = [0, 1, 2]
    held.remove(1)
    assert next_slot(held) == 1 and order_for_slot(orders, 1) == orders[1]


def test_participants_see_partner_letters_not_methods():
    names = shown_names(("IBTS", "MEP", "GAMMA"))
    assert names == {"IBTS": "Partner A", "MEP": "Partner B", "GAMMA": "Partner C"}
    code = new_code()
    assert len(code) == 8 and not set(code) & set("01IO")
