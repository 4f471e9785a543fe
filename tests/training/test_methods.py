"""Each method improves over its initial policy, and every trainer runs for 2, 3 and 4 agents."""

import dataclasses

import numpy as np
import pytest

from training.algorithms.best_response import BestResponseConfig
from training.algorithms.best_response import train as train_br
from training.algorithms.mappo import PRESETS, train

STUDY = dataclasses.replace(PRESETS["study"][1], threads=1)


def improved(rows, margin):
    first = np.mean([r["score"] for r in rows[:2]])
    last = np.mean([r["score"] for r in rows[-2:]])
    return last > first + margin, (first, last)


@pytest.fixture(scope="module")
def sp_pool(tmp_path_factory):
    run = tmp_path_factory.mktemp("pool") / "sp"
    config = dataclasses.replace(STUDY, layout="cramped_room", teams=2, num_games=16, total_env_steps=160_000,
                                 run_dir=str(run), progress=False, snapshot_every=5, checkpoint_every=100)
    return run, train(config).metrics


def test_mep_population_improves(tmp_path):
    config = dataclasses.replace(STUDY, layout="cramped_room", teams=2, num_games=16, total_env_steps=160_000,
                                 mep_lambda=0.01, run_dir=str(tmp_path / "mep"), progress=False,
                                 checkpoint_every=100)
    ok, scores = improved(train(config).metrics, 5)
    assert ok, scores


@pytest.mark.parametrize("method", ["fcp", "mep"])
def test_best_responses_improve_against_their_pool(sp_pool, tmp_path, method):
    run, _ = sp_pool
    config = BestResponseConfig(threads=1, pool_run=str(run), method=method, pool_teams=2,
                                games_per_slot=4 if method == "fcp" else 8, total_env_steps=150_000,
                                run_dir=str(tmp_path / method), progress=False, checkpoint_every=100)
    _, _, rows = train_br(config)
    ok, scores = improved(rows, 3)
    assert ok, scores


@pytest.mark.parametrize("layout", ["cramped_room_3", "forced_coordination_4"])
def test_trainers_run_for_more_agents(tmp_path, layout):
    smoke = dataclasses.replace(PRESETS["smoke"][1], layout=layout, teams=2, mep_lambda=0.01,
                                run_dir=str(tmp_path / "pop"))
    result = train(smoke)
    assert result.population.actors.members == 2 * int(layout[-1])
    br = BestResponseConfig(threads=1, pool_run=str(tmp_path / "pop"), method="mep", pool_teams=2, games_per_slot=2,
                            rollout_steps=50, total_env_steps=400, hidden=16, minibatch=100, epochs=1,
                            run_dir=str(tmp_path / "br"), progress=False)
    _, actors, rows = train_br(br)
    assert actors.members == 1 and len(rows) == 2


def test_ablation_table_scores_every_team(tmp_path, capsys):
    import json

    from training.evaluation.ablation import AblationConfig, main

    run = tmp_path / "run"
    train(dataclasses.replace(PRESETS["smoke"][1], run_dir=str(run), teams=2, total_env_steps=200))
    out = tmp_path / "ablation.json"
    assert main(AblationConfig(run=[f"A={run}"], episodes=2, out=str(out))) == 0
    result = json.loads(out.read_text())["A"]
    assert len(result["team_scores"]) == 2 and result["layout"] == "cramped_room"
    assert "| A | 2 |" in capsys.readouterr().out
    assert main(AblationConfig(run=[str(run)])) == 2  # no NAME=
