"""Randomised start states (`overcooked.state.RandomStarts`), the training variant `--random-starts`."""

import numpy as np
import pytest

from overcooked.dynamics import step
from overcooked.enums import Item, Tile
from overcooked.env import VectorEnv
from overcooked.layouts import LAYOUTS
from overcooked.rules import RulesConfig
from overcooked.snapshot import from_snapshot, to_snapshot
from overcooked.state import RandomStarts, hand_off_counters, reset

FIELDS = ("cell", "facing", "held", "counter", "pot_onions", "pot_tick", "t")


def assert_same(a, b):
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_hand_off_counters_are_the_plain_counters_two_seats_reach():
    fc = LAYOUTS["forced_coordination"]
    assert [(c % fc.width, c // fc.width) for c in hand_off_counters(fc)] == [(2, 1), (2, 2), (2, 3)]
    assert len(hand_off_counters(LAYOUTS["asymmetric_advantages"])) == 0  # its halves share only stations
    fc3 = LAYOUTS["forced_coordination_3"]
    cells = {(int(c % fc3.width), int(c // fc3.width)) for c in hand_off_counters(fc3)}
    assert cells == {(3, 1), (3, 2), (3, 3), (6, 1), (6, 2), (6, 3)}  # the two walls between the three rooms


def test_probability_zero_is_the_standard_start():
    layout = LAYOUTS["pipeline_3"]
    assert_same(RandomStarts(layout, 0.0, cook_time=20, seed=3)(5), reset(layout, 5))


def test_probability_one_fills_every_hand_and_pot_and_one_hand_off_counter_per_seat():
    layout, cook_time = LAYOUTS["forced_coordination_3"], 7
    state = RandomStarts(layout, 1.0, cook_time=cook_time, seed=0)(200)
    standard = reset(layout, 200)
    for name in ("cell", "facing", "t"):
        np.testing.assert_array_equal(getattr(state, name), getattr(standard, name))
    assert np.isin(state.held, [Item.ONION, Item.DISH, Item.SOUP]).all()
    assert ((state.pot_onions >= 1) & (state.pot_onions <= 3)).all()
    full = state.pot_onions == 3
    assert (state.pot_tick[~full] == -1).all()
    assert ((state.pot_tick[full] >= 1) & (state.pot_tick[full] <= cook_time)).all()
    assert set(np.unique(state.pot_tick[full])) == set(range(1, cook_time + 1))  # every tick can be drawn
    allowed = np.zeros(layout.height * layout.width, dtype=bool)
    allowed[hand_off_counters(layout)] = True
    assert (state.counter[:, ~allowed] == Item.NOTHING).all()
    assert ((state.counter != Item.NOTHING).sum(axis=1) == layout.n_agents).all()  # distinct counters


def test_the_draw_follows_its_probabilities():
    layout = LAYOUTS["forced_coordination"]
    state = RandomStarts(layout, 0.3, cook_time=20, seed=1)(20_000)
    held = state.held[state.held != Item.NOTHING]
    assert abs(held.size / state.held.size - 0.3) < 0.01
    shares = [float((held == item).mean()) for item in (Item.ONION, Item.DISH, Item.SOUP)]
    np.testing.assert_allclose(shares, [0.6, 0.2, 0.2], atol=0.02)
    assert abs((state.pot_onions > 0).mean() - 0.3) < 0.01
    assert abs((state.counter != Item.NOTHING).sum(axis=1).mean() / layout.n_agents - 0.3) < 0.01


def test_the_draws_are_seeded_and_resume_from_their_state():
    layout = LAYOUTS["pipeline"]
    a, b = RandomStarts(layout, 0.4, cook_time=20, seed=5), RandomStarts(layout, 0.4, cook_time=20, seed=5)
    assert_same(a(16), b(16))
    saved = a.state_dict()
    first = a(16)
    c = RandomStarts(layout, 0.4, cook_time=20, seed=99)
    c.load_state_dict(saved)
    assert_same(c(16), first)
    assert not np.array_equal(a(16).held, first.held)  # a fresh draw each call


@pytest.mark.parametrize("name", ["forced_coordination", "pipeline_3", "asymmetric_advantages_3", "cramped_room",
                                  "forced_coordination_4"])
def test_a_random_start_is_a_state_the_engine_plays_and_snapshots(name):
    layout, rules = LAYOUTS[name], RulesConfig()
    state = RandomStarts(layout, 0.5, cook_time=rules.cook_time, seed=2)(8)
    for g in range(8):  # the snapshot format's own checks accept it
        game = state.take(slice(g, g + 1))
        assert_same(from_snapshot(layout, to_snapshot(layout, game, rules), rules), game)
    rng = np.random.default_rng(0)
    for _ in range(60):
        state, _ = step(layout, state, rng.integers(0, 6, size=(8, layout.n_agents)), rules)
        assert (state.counter[:, layout.terrain_flat != Tile.COUNTER] == Item.NOTHING).all()
    assert (state.t == 60).all()


def test_vector_env_draws_a_new_start_at_every_autoreset():
    layout = LAYOUTS["forced_coordination"]
    rules = RulesConfig(horizon=5)
    env = VectorEnv(layout, num_games=64, rules=rules, encoding="vector",
                    starts=RandomStarts(layout, 0.5, cook_time=rules.cook_time, seed=0))
    env.reset()
    first = env.state
    assert (first.held != Item.NOTHING).any()
    for _ in range(5):
        out = env.step(np.full((64, 2), 4))  # STAY: only the pots change
    assert out.truncated.all() and (env.state.t == 0).all()
    assert not np.array_equal(env.state.held, first.held)
    np.testing.assert_array_equal(out.final_state.held, first.held)  # STAY kept what the first start held


def test_a_bad_probability_is_refused():
    with pytest.raises(ValueError, match=r"random start probability must be in \[0, 1\], got 1.5"):
        RandomStarts(LAYOUTS["cramped_room"], 1.5, cook_time=20, seed=0)
