"""Hidden-utility partners (HSP): the events are counted where they happen, and a team earns its own weights."""

from __future__ import annotations

import dataclasses
import json
import re
from collections import Counter

import numpy as np
import pytest
import torch

from agents.match import play_game
from agents.networks import StackedMLP
from agents.specs import load_agent
from overcooked.dynamics import step
from overcooked.enums import Action
from overcooked.env import VectorEnv
from overcooked.layouts import get_layout
from overcooked.observe import vector_size
from overcooked.rules import RulesConfig
from overcooked.state import reset
from tests.training.test_diagnose import Idle, Script
from training import diagnose, hidden_utility
from training.mappo import PRESETS, train
from training.rollout import EpisodeTracker, TeamPlay, play
from training.tracking import MetricsLog, read_metrics

SMOKE = PRESETS["smoke"][1]


def replayed_counts(layout, result, rules) -> np.ndarray:
    """(A, E) event counts of one played game, replayed step by step through the engine."""
    state, total = reset(layout, 1), np.zeros((layout.n_agents, len(hidden_utility.event_names(layout))))
    for joint in result.history.actions:
        after, events = step(layout, state, np.array([joint]), rules)
        total += hidden_utility.event_counts(layout, state, events)[0]
        state = after
    return total


def test_a_scripted_put_down_is_counted_on_the_cell_it_was_put_on():
    layout, rules = get_layout("cramped_room"), RulesConfig()
    e, n, i = Action.EAST, Action.NORTH, Action.INTERACT
    result = play_game(layout, [Idle(), Script([e, i, n, i, e, i, n])], rules=rules, seed=0)
    counts = dict(zip(hidden_utility.event_names(layout), replayed_counts(layout, result, rules)[1], strict=True))
    # seat 1 takes an onion, puts it on the counter north of it and takes a second one, which it holds while
    # its INTERACTs at the full counter change nothing
    assert {name: value for name, value in counts.items() if value} == {
        "onion from dispenser": 2, "onion to counter": 1, "put down on (3, 0)": 1}
    assert not replayed_counts(layout, result, rules)[0].any()  # the idle seat did nothing


@pytest.mark.parametrize("layout_name", ["forced_coordination", "forced_coordination_3"])
def test_put_downs_by_cell_agree_with_the_diagnosis_on_a_busy_game(layout_name):
    """Random and greedy cooks put many things down; every (seat, cell) count matches `training.diagnose`."""
    layout, rules = get_layout(layout_name), RulesConfig()
    agents = [load_agent("greedy" if seat % 2 else "random") for seat in range(layout.n_agents)]
    result = play_game(layout, agents, rules=rules, seed=5)
    expected = Counter[tuple[int, str]]()
    for (seat, what), times in diagnose.put_spots(layout, result, rules).items():
        expected[seat, "put down on " + re.sub(r"^\w+ on ", "", what)] += times
    names = hidden_utility.event_names(layout)
    counts = replayed_counts(layout, result, rules)
    ours = {(seat, name): counts[seat, e] for seat in range(layout.n_agents) for e, name in enumerate(names)
            if name.startswith("put down on") and counts[seat, e]}
    assert ours == dict(expected) and sum(expected.values()) > 5


def test_no_team_earns_by_putting_an_item_down_and_taking_it_back():
    for layout_name in ("forced_coordination_3", "pipeline", "cramped_room"):
        layout = get_layout(layout_name)
        names = hidden_utility.event_names(layout)
        weights = hidden_utility.sample_weights(layout, 40, seed=3, scale=1.0)
        cells = [e for e, name in enumerate(names) if name.startswith("put down on")]
        for item in ("onion", "dish", "soup"):
            cycle = (weights[:, names.index(f"{item} to counter")] + weights[:, cells].max(axis=1)
                     + weights[:, names.index(f"{item} from counter")])
            assert (cycle <= 0).all()
        steps = [names.index(name) for name in hidden_utility.SUB_STEPS]
        assert set(np.unique(weights[:, steps])) == {0.0, 1.0}  # the chain is valued or ignored, never shunned
        assert len({tuple(w) for w in weights}) == 40  # every team has a convention of its own
    assert (hidden_utility.sample_weights(layout, 5, 7, 3.0) == hidden_utility.sample_weights(layout, 5, 7, 3.0)).all()


def test_each_member_earns_its_own_team_s_weights_over_its_own_events():
    layout, teams, per_team, steps = get_layout("forced_coordination"), 2, 3, 60
    weights = hidden_utility.sample_weights(layout, teams, seed=11, scale=2.0)
    weights[1] = 0.0  # team 1 values nothing: its members earn no hidden reward
    env = VectorEnv(layout, teams * per_team, RulesConfig(), encoding="none")
    actors = StackedMLP(teams * layout.n_agents, [vector_size(layout), 8, len(Action)])
    learner = TeamPlay(actors, teams, layout.n_agents, per_team, obs_size=vector_size(layout))
    hidden = hidden_utility.HiddenUtility(layout, weights, steps, env.num_games)

    class Events:
        seen: list = []

        def observe(self, before, joint, out):
            self.seen.append(hidden_utility.event_counts(layout, before, out.events))

    log = Events()
    rollout = play(env, learner, steps, torch.Generator().manual_seed(0), EpisodeTracker.zeros(env.num_games),
                   observers=(hidden, log))
    rewards = torch.zeros_like(rollout.rewards)
    hidden_utility.add_hidden_utility(rewards, hidden.rewards, teams)
    phi = np.stack(log.seen)  # (T, B, A, E)
    assert phi.sum() > 0  # random actors do take and put things
    for k in range(teams):
        for seat in range(layout.n_agents):
            for b in range(per_team):
                expected = phi[:, k * per_team + b, seat] @ weights[k]
                assert np.allclose(rewards[:, k * layout.n_agents + seat, b].numpy(), expected)
    assert not rewards[:, layout.n_agents:].any()


def test_a_hidden_utility_pool_writes_its_weights_and_logs_every_team(tmp_path):
    config = dataclasses.replace(SMOKE, layout="forced_coordination", teams=2, hidden_utility=3.0,
                                 run_dir=str(tmp_path / "hsp"))
    train(config)
    teams = json.loads((tmp_path / "hsp" / "hidden_utility.json").read_text())["teams"]
    layout = get_layout("forced_coordination")
    assert [list(team) for team in teams] == [hidden_utility.event_names(layout)] * 2
    assert [list(t.values()) for t in teams] == hidden_utility.sample_weights(layout, 2, SMOKE.seed, 3.0).tolist()
    row = read_metrics(tmp_path / "hsp" / "metrics.csv")[-1]
    assert {"hidden_reward", "score_team0", "score_team1"} <= set(row)
    plain = read_metrics(train(dataclasses.replace(config, hidden_utility=0.0, run_dir=str(tmp_path / "sp")))
                         .run_dir / "metrics.csv")[-1]
    assert "hidden_reward" not in plain and not (tmp_path / "sp" / "hidden_utility.json").exists()


def test_a_metrics_file_widens_when_a_resumed_run_logs_new_columns(tmp_path):
    path = tmp_path / "metrics.csv"
    log = MetricsLog(path)
    log.append({"update": 1, "score": 2.0})
    log.append({"update": 2, "score": 3.0, "score_team0": 4.0})
    log.append({"update": 3, "score": 5.0})
    rows = read_metrics(path)
    assert [r["score"] for r in rows] == [2.0, 3.0, 5.0] and rows[1]["score_team0"] == 4.0
    assert np.isnan(rows[0]["score_team0"]) and np.isnan(rows[2]["score_team0"])
