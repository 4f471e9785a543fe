import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from overcooked.dynamics import step
from overcooked.env import VectorEnv
from overcooked.layouts import LAYOUTS
from overcooked.observe import encode_grid
from overcooked.pettingzoo_env import OvercookedParallelEnv
from overcooked.rules import RulesConfig
from overcooked.snapshot import SnapshotError, from_snapshot, to_snapshot
from overcooked.state import reset


def test_vector_env_autoresets_at_the_horizon():
    layout = LAYOUTS["cramped_room"]
    rules = RulesConfig(horizon=10)
    env = VectorEnv(layout, num_games=3, rules=rules, encoding="grid")
    obs = env.reset()
    start = obs.copy()
    rng = np.random.default_rng(0)
    for t in range(1, 11):
        out = env.step(rng.integers(0, 6, size=(3, 2)))
        assert out.truncated.tolist() == [t == 10] * 3 and not out.terminated.any()
    assert (out.final_state.t == 10).all() and (env.state.t == 0).all()
    np.testing.assert_array_equal(out.observation, start)


def test_vector_env_matches_the_pure_step():
    layout = LAYOUTS["forced_coordination_3"]
    env = VectorEnv(layout, num_games=4, encoding="grid")
    env.reset()
    state = reset(layout, 4)
    rng = np.random.default_rng(1)
    for _ in range(50):
        actions = rng.integers(0, 6, size=(4, 3))
        out = env.step(actions)
        state, events = step(layout, state, actions, env.rules)
        np.testing.assert_array_equal(out.observation, encode_grid(layout, state, env.rules))
        np.testing.assert_array_equal(out.events.interaction, events.interaction)


def test_vector_env_rejects_bad_arguments():
    with pytest.raises(ValueError, match="encoding"):
        VectorEnv(LAYOUTS["cramped_room"], 2, encoding="pixels")
    with pytest.raises(ValueError, match="num_games"):
        VectorEnv(LAYOUTS["cramped_room"], 0)


@pytest.mark.parametrize("name", ["cramped_room", "forced_coordination_3", "pipeline_4"])
def test_pettingzoo_parallel_api(name):
    parallel_api_test(OvercookedParallelEnv(LAYOUTS[name]), num_cycles=450)


def test_pettingzoo_plays_to_the_horizon_and_starts_from_a_snapshot():
    layout = LAYOUTS["cramped_room"]
    env = OvercookedParallelEnv(layout, rules=RulesConfig(horizon=5), render_mode="ansi")
    snap = to_snapshot(layout, reset(layout, 1), env.rules)
    snap["players"][0]["pos"] = [2, 2]
    obs, _ = env.reset(options={"snapshot": snap})
    assert obs["seat_0"][0, 2, 2] == 1
    for _ in range(5):
        *_, truncations, _ = env.step({agent: 4 for agent in env.agents})
    assert all(truncations.values()) and env.agents == []
    assert "t=5" in env.render()


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda s: s["players"][0].update(pos=[0, 0]), "not on a floor cell"),
        (lambda s: s["players"][1].update(pos=s["players"][0]["pos"]), "shares a cell"),
        (lambda s: s["players"].pop(), "has 1 players"),
        (lambda s: s["players"][0].update(held={"name": "tomato"}), "unsupported object"),
        (lambda s: s["counter_objects"].append({"pos": [2, 2], "name": "onion"}), "not on a counter"),
        (lambda s: s["pots"][0].update(num_onions=4), "not a legal pot"),
        (lambda s: s.pop("pots"), "malformed snapshot"),
    ],
)
def test_bad_snapshots_are_refused(edit, message):
    layout = LAYOUTS["cramped_room"]
    snap = to_snapshot(layout, reset(layout, 1), RulesConfig())
    edit(snap)
    with pytest.raises(SnapshotError, match=message):
        from_snapshot(layout, snap, RulesConfig())
