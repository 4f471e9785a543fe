"""Hidden-utility partners (HSP): the events are counted where they happen, and a team earns its own weights."""

from __future__ import annotations

import dataclasses
import json
from collections import Counter

import numpy as np
import pytest
import torch

from agents.match import play_game
from agents.networks import StackedMLP
from agents.specs import load_agent
from overcooked.dynamics import step
from overcooked.enums import Action, Interaction
from overcooked.env import VectorEnv
from overcooked.layouts import get_layout
from overcooked.observe import vector_size
from overcooked.rules import RulesConfig
from overcooked.state import reset
from tests.training.test_diagnose import Idle, Script
from training.algorithms import hidden_utility
from training.algorithms.mappo import PRESETS, train
from training.algorithms.rollout import EpisodeTracker, TeamPlay, play
from training.evaluation import diagnose
from training.tracking import MetricsLog, read_metrics

SMOKE = PRESETS["smoke"][1]


def replayed_counts(layout, result, rules) -> np.ndarray:
    """(A, E) event counts of one played game, replayed step by step through the engine."""
    state, total = reset(layout, 1), np.zeros((layout.n_agents, len(hidden_utility.event_names(layout))))
    hand_offs = hidden_utility.HandOffs(layout, 1)
    for joint in result.history.actions:
        after, events = step(layout, state, np.array([joint]), rules)
        total += hand_offs.step(state, events)[0]
        state = after
    return total


def counted(layout, result, rules) -> dict[tuple[int, str], float]:
    counts = replayed_counts(layout, result, rules)
    names = hidden_utility.event_names(layout)
    return {(seat, name): counts[seat, e] for seat in range(layout.n_agents) for e, name in enumerate(names)
            if counts[seat, e]}


def test_putting_an_item_down_and_taking_it_back_is_no_hand_off():
    layout, rules = get_layout("cramped_room"), RulesConfig()
    e, n, i = Action.EAST, Action.NORTH, Action.INTERACT
    # seat 1 takes an onion, puts it on the counter north of it, then takes it back and puts it down, and so on
    result = play_game(layout, [Idle(), Script([e, i, n])], rules=rules, seed=0)
    assert diagnose.put_spots(layout, result, rules)[1, "onion on (3, 0)"] > 100
    assert counted(layout, result, rules) == {(1, "onion from dispenser"): 1.0}


def oracle_hand_offs(layout, result, rules) -> Counter:
    """{(giver, 'onion handed off' / 'hand-off at (x, y)'): n} by a plain replay, one dict of owners per cell."""
    state, owner, found = reset(layout, 1), {}, Counter()
    item_of = {Interaction.ONION_FROM_COUNTER: "onion", Interaction.DISH_FROM_COUNTER: "dish",
               Interaction.SOUP_FROM_COUNTER: "soup"}
    for joint in result.history.actions:
        after, events = step(layout, state, np.array([joint]), rules)
        for seat, code in enumerate(events.interaction[0].tolist()):
            cell = int(state.cell[0, seat]) + int(layout.move_offset[int(state.facing[0, seat])])
            if code in item_of:
                giver = owner.pop(cell, None)
                if giver is not None and giver != seat:
                    found[giver, f"{item_of[code]} handed off"] += 1
                    found[giver, f"hand-off at ({cell % layout.width}, {cell // layout.width})"] += 1
            elif code in diagnose.PUT_DOWN:
                owner[cell] = seat
        state = after
    return found


@pytest.mark.parametrize("layout_name", ["forced_coordination", "forced_coordination_3"])
def test_hand_offs_are_credited_to_the_giver_by_item_and_cell_on_a_busy_game(layout_name):
    """Greedy cooks hand things over the counters; every (giver, item) and (giver, cell) count matches a replay."""
    layout, rules = get_layout(layout_name), RulesConfig()
    result = play_game(layout, [load_agent("greedy") for _ in range(layout.n_agents)], rules=rules, seed=5)
    ours = {key: value for key, value in counted(layout, result, rules).items() if "hand" in key[1]}
    expected = oracle_hand_offs(layout, result, rules)
    assert ours == dict(expected) and sum(v for (_, name), v in expected.items() if "at" in name) > 10
    substeps = counted(layout, result, rules)
    served = sum(v for (_, name), v in substeps.items() if name == "soup delivered")
    assert served == result.deliveries


def test_weights_value_the_chain_or_ignore_it_and_differ_by_team():
    for layout_name in ("forced_coordination_3", "pipeline", "cramped_room"):
        layout = get_layout(layout_name)
        names = hidden_utility.event_names(layout)
        weights = hidden_utility.sample_weights(layout, 40, seed=3, scale=2.0)
        steps = [names.index(name) for name in hidden_utility.SUB_STEPS]
        assert set(np.unique(weights[:, steps])) == {0.0, 2.0}  # the chain is valued or ignored, never shunned
        assert set(np.unique(np.delete(weights, steps, axis=1))) == {-2.0, 0.0, 2.0}
        assert len({tuple(w) for w in weights}) == 40  # every team has a convention of its own
        assert weights.shape[1] == len(names) == 5 + 3 + len(hidden_utility.reachable_counters(layout))
    assert (hidden_utility.sample_weights(layout, 5, 7, 3.0) == hidden_utility.sample_weights(layout, 5, 7, 3.0)).all()


def test_each_member_earns_its_own_team_s_weights_over_its_own_events():
    layout, teams, per_team, steps = get_layout("forced_coordination"), 2, 3, 60
    weights = hidden_utility.sample_weights(layout, teams, seed=11, scale=2.0)
    weights[1] = 0.0  # team 1 values nothing: its members earn no hidden reward
    env = VectorEnv(layout, teams * per_team, RulesConfig(), encoding="none")
    actors = StackedMLP(teams * layout.n_agents, [vector_size(layout), 8, len(Action)])
    learner = TeamPlay(actors, teams, layout.n_agents, per_team, obs_size=vector_size(layout))
    hidden = hidden_utility.HiddenUtility(layout, weights, env.num_games)
    hidden.begin(steps)
    replay = hidden_utility.HandOffs(layout, env.num_games)

    class Events:
        seen: list = []

        def observe(self, before, joint, out):
            self.seen.append(replay.step(before, out.events, out.truncated))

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
