"""Items moved between hand-off counters mid-game (`overcooked.state.CounterShuffle`), `--counter-shuffle`."""

import dataclasses

import numpy as np
import pytest

from overcooked.enums import Action, Item
from overcooked.env import VectorEnv
from overcooked.layouts import LAYOUTS
from overcooked.state import CounterShuffle, hand_off_counters, reset


def with_items(layout, games, items):
    """`games` standard starts with `items` ({(x, y): Item}) on the counters."""
    start = reset(layout, games)
    counter = start.counter.copy()
    for (x, y), item in items.items():
        counter[:, y * layout.width + x] = item
    return dataclasses.replace(start, counter=counter)


def cells(layout, counter):
    return {(int(c) % layout.width, int(c) // layout.width): int(counter[c]) for c in np.flatnonzero(counter)}


def test_an_item_moves_only_among_the_counters_the_same_seats_reach():
    layout = LAYOUTS["pipeline_3"]  # seats 1 and 2 share the counter row y = 2; seats 0 and 1 the row y = 4
    upper = {(x, 2) for x in range(1, 8)}
    lower = {(x, 4) for x in range(1, 8)}
    assert upper | lower == {(int(c) % layout.width, int(c) // layout.width) for c in hand_off_counters(layout)}
    shuffle = CounterShuffle(layout, 1.0, seed=0)
    state = with_items(layout, 50, {(5, 2): Item.ONION, (2, 2): Item.DISH, (5, 4): Item.ONION})
    seen = set()
    for _ in range(30):
        state = shuffle(state)
        for game in range(state.batch_size):
            now = cells(layout, state.counter[game])
            assert sorted(now.values()) == sorted([Item.ONION, Item.DISH, Item.ONION])  # nothing made or lost
            assert [item for cell, item in now.items() if cell in lower] == [Item.ONION]  # the lower one stays low
            assert sorted(item for cell, item in now.items() if cell in upper) == sorted([Item.ONION, Item.DISH])
            seen.update(cell for cell, item in now.items() if cell in upper and item == Item.DISH)
    assert seen == upper  # the dish has been on every cell of its row


def test_each_game_moves_with_the_probability_and_the_draws_follow_the_seed():
    layout = LAYOUTS["forced_coordination"]
    state = with_items(layout, 4000, {(2, 1): Item.ONION})
    moved = (CounterShuffle(layout, 0.25, seed=1)(state).counter != state.counter).any(axis=1)
    assert moved.mean() == pytest.approx(0.25, abs=0.03)
    again = CounterShuffle(layout, 0.25, seed=1)(state)
    np.testing.assert_array_equal(again.counter, CounterShuffle(layout, 0.25, seed=1)(state).counter)
    shuffle = CounterShuffle(layout, 0.25, seed=1)
    saved = shuffle.state_dict()
    first = shuffle(state).counter
    shuffle.load_state_dict(saved)
    np.testing.assert_array_equal(shuffle(state).counter, first)  # a resumed run draws the same moves


def test_nothing_moves_without_a_free_cell_or_an_item_and_states_are_never_written():
    layout = LAYOUTS["forced_coordination"]
    full = with_items(layout, 3, {(2, 1): Item.ONION, (2, 2): Item.DISH, (2, 3): Item.ONION})
    before = full.counter.copy()
    assert CounterShuffle(layout, 1.0, seed=0)(full) is full
    empty = reset(layout, 3)
    assert CounterShuffle(layout, 1.0, seed=0)(empty) is empty
    one = with_items(layout, 3, {(2, 1): Item.ONION})
    kept = one.counter.copy()
    assert cells(layout, CounterShuffle(layout, 1.0, seed=0)(one).counter[0]) != {(2, 1): Item.ONION}
    np.testing.assert_array_equal(one.counter, kept)  # the input State is left as it was
    np.testing.assert_array_equal(full.counter, before)
    with pytest.raises(ValueError, match="probability must be in"):
        CounterShuffle(layout, 1.5, seed=0)


def test_the_env_observes_the_moved_item_and_rewards_stay_the_dynamics():
    layout = LAYOUTS["forced_coordination"]
    plain = VectorEnv(layout, 8, encoding="vector")
    moving = VectorEnv(layout, 8, encoding="vector", shuffle=CounterShuffle(layout, 1.0, seed=0))
    start = with_items(layout, 8, {(2, 2): Item.ONION})
    plain.state = moving.state = start
    stay = np.full((8, layout.n_agents), Action.STAY)
    a, b = plain.step(stay), moving.step(stay)
    for name, value in vars(a.rewards).items():
        np.testing.assert_array_equal(value, getattr(b.rewards, name), err_msg=name)
    assert all(cells(layout, c) == {(2, 2): Item.ONION} for c in plain.state.counter)
    assert all(cells(layout, c) in ({(2, 1): Item.ONION}, {(2, 3): Item.ONION}) for c in moving.state.counter)
    assert not np.array_equal(a.observation, b.observation)  # the learner sees where the item now is
    np.testing.assert_array_equal(b.observation, moving.observe())
