"""Behaviour cloning on the shipped slice of human play: data, a tiny run, the policy it writes."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from agents.bc import BCAgent
from agents.specs import load_agent
from overcooked import human_data as hd
from overcooked.enums import Action
from overcooked.trace import read_trace
from training.algorithms import bc
from training.evaluation.heldout import merge, table

SLICE = Path(__file__).parents[1] / "data" / "human_trials_slice.jsonl.gz"


@pytest.fixture(scope="module")
def fc_trace(tmp_path_factory) -> Path:
    rows = [row for row in hd.read_rows(SLICE) if row["split"] == "test"]  # one forced-coordination trial
    (path,) = hd.convert(rows, "test", tmp_path_factory.mktemp("traces"))
    return path


def test_samples_are_both_players_of_every_frame_but_the_idle_ones(fc_trace):
    episode = read_trace(fc_trace).episodes[0]
    actions = np.array([r["actions"] for r in episode.steps])
    busy = (actions != Action.STAY).any(axis=1)
    assert 0.4 < busy.mean() < 0.9  # the data really has frames where both players stay
    layout, (kept,) = bc.load_samples(read_trace(fc_trace))
    _, (every,) = bc.load_samples(read_trace(fc_trace), idle_frames="keep")
    assert layout.name == "forced_coordination"
    assert len(every.actions) == 2 * len(actions) and len(kept.actions) == 2 * int(busy.sum())
    assert kept.actions.tolist() == actions[busy].reshape(-1).tolist()  # frame-major, seat 0 then seat 1
    assert torch.all(kept.features[:, -2:] == 0)  # time features masked
    assert kept.features[:, :-2].abs().sum() > 0


def test_a_tiny_run_beats_the_majority_action_on_later_frames_of_the_trial(fc_trace):
    _, (samples,) = bc.load_samples(read_trace(fc_trace))
    cut = int(0.7 * len(samples.actions)) // 2 * 2
    train = bc.Samples(samples.features[:cut], samples.actions[:cut])
    held = bc.Samples(samples.features[cut:], samples.actions[cut:])
    config = bc.BCConfig(layout="forced_coordination", epochs=30, patience=30)
    actor, fitting = bc.fit(train, config)
    majority = int(torch.bincount(train.actions, minlength=bc.N_ACTIONS).argmax())
    untrained = bc.StackedMLP(1, [samples.features.shape[1], 64, 64, bc.N_ACTIONS], out_gain=0.01)
    scores, before = bc.score(actor, held, majority), bc.score(untrained, held, majority)
    assert scores.accuracy > scores.majority_accuracy + 0.05, scores
    assert scores.cross_entropy < before.cross_entropy - 0.1
    assert fitting["epochs_run"] == 30 and fitting["train_frames"] + fitting["validation_frames"] == cut


def test_early_stopping_keeps_the_best_epoch(fc_trace):
    _, (samples,) = bc.load_samples(read_trace(fc_trace))
    actor, fitting = bc.fit(samples, bc.BCConfig(layout="forced_coordination", epochs=12, patience=2, lr=0.05))
    losses = fitting["validation_loss"]
    assert fitting["best_epoch"] == int(np.argmin(losses))
    assert len(losses) == min(12, fitting["best_epoch"] + 3)


def test_human_rate_counts_the_data_soups(fc_trace):
    rate = bc.human_rate(read_trace(fc_trace))
    episode = read_trace(fc_trace).episodes[0]
    soups = sum(r["sparse_reward"] for r in episode.steps) / 5
    assert rate["deliveries_per_trial"] == soups > 0
    assert rate["deliveries_per_400_steps"] == pytest.approx(soups * 400 / len(episode.steps))


def test_train_writes_a_playable_policy_with_a_card(fc_trace, tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    for split in ("train", "test"):  # the one slice trial plays both splits here
        (cache / "traces" / split).mkdir(parents=True)
        (cache / "traces" / split / "forced_coordination.jsonl.gz").write_bytes(fc_trace.read_bytes())
    monkeypatch.setattr(bc, "evaluate_bc", lambda policy, layout, episodes: {
        "itself": {"score_mean": 1.0, "score_std": 0.0, "deliveries_mean": 0.0}})
    config = bc.BCConfig(layout="forced_coordination", split="test", cache=str(cache), out=str(tmp_path / "hproxy"),
                         epochs=2)
    out = bc.train(config)
    meta = json.loads((out / "meta.json").read_text())
    assert meta["method"] == "hproxy" and meta["data"]["held_out_split"] == "train"
    assert meta["encoder"]["masked"] == [-2, -1]
    assert 0.2 < meta["accuracy"]["held_out"]["accuracy"] < 1.0
    assert "human proxy for evaluation only" in (out / "README.md").read_text()
    agent = load_agent(str(out))
    assert isinstance(agent, BCAgent)
    with pytest.raises(FileNotFoundError, match="human_data import"):
        bc.train(dataclasses.replace(config, layout="cramped_room"))
    with pytest.raises(ValueError, match="no human data on layout 'pipeline'; the data has asymmetric_advantages"):
        bc.train(dataclasses.replace(config, layout="pipeline"))


def test_heldout_merges_one_partner_into_earlier_results_and_shows_the_proxy_apart():
    previous = {"fc": {"mep": {"greedy": [100.0, 200.0], "random": [0.0], "self-play": [500.0]}}}
    merged = merge(previous, {"fc": {"mep": {"hproxy": [50.0, 70.0]}, "sp": {"hproxy": [10.0]}}})
    assert merged["fc"]["mep"] == {"greedy": [100.0, 200.0], "random": [0.0], "self-play": [500.0],
                                   "hproxy": [50.0, 70.0]}
    assert previous["fc"]["mep"] == {"greedy": [100.0, 200.0], "random": [0.0], "self-play": [500.0]}
    rendered = table(merged)
    assert "| method | self-play | greedy | random | held-out mean | hproxy |" in rendered
    assert "| mep | 500 | 150 ± 50 | 0 ± 0 | 75 | 60 ± 10 |" in rendered  # the mean pools greedy and random only
    assert "| sp | – | – | – | – | 10 ± 0 |" in rendered


def test_the_human_models_table_in_the_docs_is_rendered_from_the_shipped_cards():
    root = Path(__file__).parents[2]
    rendered = bc.summary(root / "agents" / "zoo")
    assert rendered.count("\n") == 11  # header, rule, bc and hproxy for each of the five layouts
    assert rendered in (root / "docs" / "human-data.md").read_text()


def test_a_bc_pool_ignores_the_time_features_and_refuses_the_human_proxy():
    from training.algorithms.best_response import bc_pool

    root = Path(__file__).parents[2] / "agents" / "zoo" / "forced_coordination"
    pool = bc_pool(root / "bc", copies=3, n_agents=2)
    assert pool.entries == ["bc#0", "bc#1", "bc#2"] and pool.actors.members == 6
    agent = load_agent(str(root / "bc"))
    x = torch.rand(1, 5, pool.actors.sizes[0])
    later = x.clone()
    later[..., -2:] = torch.tensor([0.9, 1.0])
    stacked = x.expand(6, -1, -1)
    with torch.no_grad():
        assert torch.allclose(pool.actors(stacked), pool.actors(later.expand(6, -1, -1)))
        masked = torch.from_numpy(bc.mask_time(x.numpy()))
        assert torch.allclose(pool.actors(stacked)[0], agent.actors["any"](masked)[0], atol=1e-6)
    with pytest.raises(ValueError, match="hproxy is for evaluation only"):
        bc_pool(root / "hproxy", copies=1, n_agents=2)
