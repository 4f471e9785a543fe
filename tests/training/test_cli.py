import json

import pytest

from training.evaluate import EvaluateConfig, main
from training.evaluation.plot import main as plot_main
from training.tracking import MetricsLog


def test_evaluate_json_and_errors(capsys):
    assert main(EvaluateConfig(layout="cramped_room", seat=["greedy", "greedy"], episodes=2, json=True)) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["episodes"] == 2 and out["seats"] == ["greedy", "greedy"] and out["score_mean"] > 0
    assert set(out) == {"layout", "seats", "episodes", "score_mean", "score_std", "deliveries_mean", "share", "idle"}
    assert sum(out["share"]) == pytest.approx(1.0, abs=1e-3) and all(0 < idle < 1 for idle in out["idle"])
    assert main(EvaluateConfig(layout="cramped_room", seat=["greedy"], episodes=1)) == 2
    assert "2 seats" in capsys.readouterr().err
    assert main(EvaluateConfig(layout="no_such_layout", seat=["greedy", "greedy"])) == 2


def test_plot_writes_a_png(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    log = MetricsLog(run / "metrics.csv")
    for update in range(1, 5):
        log.append({"update": update, "env_steps": update * 100, "score": update * 10.0, "deliveries": update})
    out = tmp_path / "curves.png"
    assert plot_main([str(run), "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert plot_main([str(tmp_path / "missing")]) == 2


def test_plot_writes_the_runs_metrics_as_one_table(tmp_path, capsys):
    runs = [tmp_path / "a", tmp_path / "b"]
    for k, run in enumerate(runs):
        run.mkdir()
        log = MetricsLog(run / "metrics.csv", keep_updates=None)
        for update in range(1, 6 - 2 * k):  # a: updates 1-5, b: 1-3
            log.append({"update": update, "env_steps": update * 100, "score": update * 10.0 + k, "deliveries": 0,
                        "steer_reward": 0.5})
    out, md = tmp_path / "curves.png", tmp_path / "curves.md"
    args = [str(runs[0]), str(runs[1]), "--out", str(out), "--table", str(md), "--every", "2"]
    assert plot_main([*args, "--column", "score", "--column", "steer_reward", "--label", "A", "--label", "B"]) == 0
    assert md.read_text().splitlines() == [
        "| update | env-steps | A: score / steer_reward | B: score / steer_reward |", "|---|---|---|---|",
        "| 2 | 200 | 20 / 0.5 | 21 / 0.5 |", "| 3 | 300 | 30 / 0.5 | 31 / 0.5 |", "| 4 | 400 | 40 / 0.5 | – |",
        "| 5 | 500 | 50 / 0.5 | – |"]
    assert plot_main([*args, "--label", "A"]) == 2 and "--label" in capsys.readouterr().err
    assert plot_main([*args, "--column", "nope"]) == 2 and "no column 'nope'" in capsys.readouterr().err


def test_heldout_table_lists_every_partner_and_the_pooled_mean():
    from training.evaluation.heldout import table

    results = {"pipeline": {"sp": {"self-play": [100.0], "greedy": [10.0, 30.0], "random": [0.0, 0.0]}}}
    text = table(results)
    assert "| sp | 100 | 20 ± 10 | 0 ± 0 | 10 |" in text and "paper SP: 112.8" in text


def test_evaluate_shows_who_did_the_work(capsys):
    assert main(EvaluateConfig(layout="cramped_room", seat=["greedy", "random"], episodes=2, json=True)) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["share"][0] > 0.8 > 0.2 > out["share"][1]  # the random partner does little of the chain
    assert main(EvaluateConfig(layout="cramped_room", seat=["greedy", "random"], episodes=1)) == 0
    assert "(chain share · idle: " in capsys.readouterr().out


def test_the_held_out_tables_show_how_the_policy_worked_beside_greedy():
    from pathlib import Path

    from training.evaluate import evaluate
    from training.evaluation.heldout import HeldoutConfig, heldout, table

    zoo = Path(__file__).parents[2] / "agents" / "zoo"
    results, work = heldout(HeldoutConfig(layout=["pipeline"], methods=("fcp",), partners=("greedy",), episodes=1,
                                          zoo=str(zoo)))
    policy = str(zoo / "pipeline" / "fcp")
    by_seat = [evaluate("pipeline", seats, 1) for seats in ([policy, "greedy"], ["greedy", policy])]
    assert work["pipeline"]["fcp"]["greedy"] == {"share": [by_seat[0].share[0], by_seat[1].share[1]],
                                                 "idle": [by_seat[0].idle[0], by_seat[1].idle[1]]}
    rendered = table(results, work)
    share = sum(work["pipeline"]["fcp"]["greedy"]["share"]) / 2
    assert "with greedy: share · idle |" in rendered and f"| {share:.2f} · " in rendered
    assert table(results).endswith(" | – |")  # results made before the work was kept: a dash, not a number
