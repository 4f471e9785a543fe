"""Pool health: a team that has not cooked by a share of its budget starts again from fresh weights."""

from __future__ import annotations

import dataclasses
import json

import pytest
import torch

from overcooked.layouts import get_layout
from overcooked.observe import global_vector_size, vector_size
from training.algorithms.mappo import PRESETS, RESEED_SEED_OFFSET, build_population, reseed_teams, train
from training.tracking import read_metrics

SMOKE = dataclasses.replace(PRESETS["smoke"][1], layout="forced_coordination", teams=3, num_games=2, rollout_steps=400,
                            minibatch=400, total_env_steps=3200)
"""Four updates of one whole episode per game, so every rollout gives every team its scores."""


def test_reseeding_replaces_exactly_the_dead_team_s_weights_moments_and_value_statistics():
    layout = get_layout(SMOKE.layout)
    a, sizes = layout.n_agents, (vector_size(layout), global_vector_size(layout))
    pop = build_population(SMOKE, a, *sizes)
    loss = pop.actors(torch.randn(3 * a, 5, sizes[0])).pow(2).sum() + pop.critics(torch.randn(3, 5, sizes[1])).sum()
    loss.backward()
    pop.optimizer.step()  # every row has moved and has Adam moments
    pop.value_norm.update(torch.randn(3 * a, 7))
    before = [p.detach().clone() for p in pop.actors.parameters()]
    rng = torch.random.get_rng_state()
    reseed_teams(SMOKE, pop, [1], a)
    assert torch.equal(torch.random.get_rng_state(), rng)  # the global generator is untouched
    fresh = build_population(dataclasses.replace(SMOKE, seed=SMOKE.seed + RESEED_SEED_OFFSET), a, *sizes)
    team1, others = [2, 3], [0, 1, 4, 5]
    for param, old, new in zip(pop.actors.parameters(), before, fresh.actors.parameters(), strict=True):
        assert torch.equal(param[team1], new[team1]) and torch.equal(param[others], old[others])
        moments = pop.optimizer.state[param]
        assert not moments["exp_avg"][team1].any() and moments["exp_avg"][others].abs().sum() > 0
    for param, new in zip(pop.critics.parameters(), fresh.critics.parameters(), strict=True):
        assert torch.equal(param[1], new[1]) and not torch.equal(param[0], new[0])
    assert not pop.value_norm.debias[team1].any() and pop.value_norm.debias[others].all()


def test_a_run_reseeds_its_dead_teams_once_when_the_share_of_its_budget_is_spent(tmp_path):
    # below an unreachable score every team is dead at the check
    config = dataclasses.replace(SMOKE, reseed_dead_at=0.5, reseed_below=1e9, run_dir=str(tmp_path / "run"))
    train(config)
    record = json.loads((tmp_path / "run" / "reseed.json").read_text())
    assert record["teams"] == [0, 1, 2] and record["env_steps"] == config.total_env_steps // 2
    rows = read_metrics(tmp_path / "run" / "metrics.csv")  # a row's env_steps count its own update's
    assert [r["reseeded_teams"] for r in rows] == [3.0 if r["env_steps"] == 2400 else 0.0 for r in rows]
    assert sum(r["reseeded_teams"] > 0 for r in rows) == 1
    # a team that cooks keeps its weights: below 0 no team is dead
    keep = dataclasses.replace(config, reseed_below=-1.0, run_dir=str(tmp_path / "keep"))
    plain = dataclasses.replace(config, reseed_dead_at=0.0, run_dir=str(tmp_path / "plain"))
    kept, untouched = train(keep).population, train(plain).population
    assert json.loads((tmp_path / "keep" / "reseed.json").read_text())["teams"] == []
    assert all(torch.equal(p, q) for p, q in zip(kept.actors.parameters(), untouched.actors.parameters(), strict=True))


@pytest.mark.parametrize("share", [-0.1, 1.0])
def test_a_share_outside_the_budget_is_refused(tmp_path, share):
    with pytest.raises(ValueError, match="--reseed-dead-at"):
        train(dataclasses.replace(SMOKE, reseed_dead_at=share, run_dir=str(tmp_path / "bad")))
