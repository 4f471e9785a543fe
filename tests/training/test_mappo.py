import dataclasses
import json

import numpy as np
import pytest
import torch

import training.algorithms.mappo as mappo
from training.algorithms.mappo import PRESETS, train
from training.tracking import read_metrics

SMOKE = PRESETS["smoke"][1]


def smoke(tmp_path, name, **changes):
    return dataclasses.replace(SMOKE, run_dir=str(tmp_path / name), **changes)


def test_smoke_run_writes_config_metrics_and_checkpoints(tmp_path):
    result = train(smoke(tmp_path, "a"))
    run = result.run_dir
    assert (run / "config.json").exists() and (run / "checkpoint.pt").exists() and (run / "done.json").exists()
    rows = read_metrics(run / "metrics.csv")
    assert [int(r["update"]) for r in rows] == list(range(1, SMOKE.updates + 1))
    assert sorted(p.name for p in (run / "snapshots").iterdir())[0] == "update_00000.pt"
    # the on-disk run format that export, the pools and shipped runs read
    payload = torch.load(run / "checkpoint.pt", weights_only=False)
    assert set(payload) == {"actors", "critics", "optimizer", "value_norm", "generator", "env_state", "episodes",
                            "counters", "influence", "hand_offs"}
    assert list(rows[0]) == ["update", "env_steps", "score", "deliveries", "entropy_coef", "policy_loss", "value_loss",
                             "entropy", "approx_kl", "epochs", "shaped_teams", "score_team0", "env_steps_per_s",
                             "share_env", "share_inference", "share_update", "wall_time"]
    assert {"updates", "env_steps", "wall_time"} <= set(json.loads((run / "done.json").read_text()))


def test_same_seed_gives_the_same_first_update(tmp_path):
    a = train(smoke(tmp_path, "a", total_env_steps=200)).metrics[0]
    b = train(smoke(tmp_path, "b", total_env_steps=200)).metrics[0]
    c = train(smoke(tmp_path, "c", total_env_steps=200, seed=1)).metrics[0]
    assert a["policy_loss"] == b["policy_loss"] and a["value_loss"] == b["value_loss"]
    assert a["policy_loss"] != c["policy_loss"]


def test_a_killed_run_resumes_to_the_same_result(tmp_path, monkeypatch):
    config = smoke(tmp_path, "whole", teams=2, mep_lambda=0.01)
    whole = train(config)
    killed = dataclasses.replace(config, run_dir=str(tmp_path / "killed"))
    real_update = mappo.update
    calls = {"n": 0}

    def dying_update(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 3:  # checkpoints are written after every update in smoke: this kills update 3
            raise KeyboardInterrupt
        return real_update(*args, **kwargs)

    monkeypatch.setattr(mappo, "update", dying_update)
    with pytest.raises(KeyboardInterrupt):
        train(killed)
    monkeypatch.setattr(mappo, "update", real_update)
    resumed = train(killed)
    for a, b in zip(whole.population.actors.parameters(), resumed.population.actors.parameters(), strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
    rows_whole = read_metrics(whole.run_dir / "metrics.csv")
    rows_resumed = read_metrics(resumed.run_dir / "metrics.csv")
    keys = ["update", "env_steps", "policy_loss", "value_loss", "entropy"]
    assert [[r[k] for k in keys] for r in rows_whole] == [[r[k] for k in keys] for r in rows_resumed]


def test_self_play_improves_over_the_initial_policy(tmp_path):
    config = dataclasses.replace(PRESETS["study"][1], threads=1, layout="cramped_room", num_games=16,
                                 total_env_steps=192_000, run_dir=str(tmp_path / "learn"), progress=False,
                                 checkpoint_every=100)
    rows = train(config).metrics
    first = np.mean([r["score"] for r in rows[:3]])
    last = np.mean([r["score"] for r in rows[-3:]])
    assert last > first + 10


def test_the_multi_tensor_adam_takes_the_same_steps_as_torchs_default():
    """`ppo.adam` (foreach kernels, for speed) changes no number of a seeded run."""
    from agents.networks import StackedMLP
    from training.algorithms.ppo import adam

    trained = []
    for make in (lambda p: torch.optim.Adam(p, lr=1e-3, eps=1e-5), lambda p: adam(p, lr=1e-3, eps=1e-5)):
        torch.manual_seed(0)
        params = list(StackedMLP(2, [9, 16, 3]).parameters())
        optimizer = make(params)
        grads = torch.Generator().manual_seed(1)
        for _ in range(5):
            for p in params:
                p.grad = torch.randn(p.shape, generator=grads)
            optimizer.step()
        trained.append(torch.cat([p.detach().flatten() for p in params]))
    assert torch.equal(*trained)


def test_value_norm_statistics_follow_every_change_though_they_are_computed_once_between_changes():
    from training.algorithms.ppo import ValueNorm

    def fresh_stats(norm):  # what the statistics are, computed from scratch
        twin = ValueNorm(2)
        twin.load_state_dict({key: value.clone() for key, value in norm.state_dict().items()})
        return twin.denormalize(torch.zeros(2, 1))

    norm = ValueNorm(2)
    x = torch.zeros(2, 1)
    before = norm.denormalize(x)
    norm.update(torch.tensor([[10.0, 12.0], [-4.0, -6.0]]))
    assert not torch.equal(norm.denormalize(x), before)
    assert torch.equal(norm.denormalize(x), fresh_stats(norm))
    norm.reset([1])
    assert norm.denormalize(x)[1].item() == 0.0 and torch.equal(norm.denormalize(x), fresh_stats(norm))
    norm.load_state_dict(ValueNorm(2).state_dict())
    assert torch.equal(norm.denormalize(x), before)
