"""Score against budget: one row per budget multiple, the greedy seats against the all-greedy team."""

from __future__ import annotations

import json

import pytest

from training.evaluation import budget_report


def evaluation(tmp_path, name, greedy_by_seat, *, seed=900, partners=("greedy", "random")):
    games = {p: {"scores_by_seat": {str(s): [v] for s, v in enumerate(greedy_by_seat)},
                 "mean": sum(greedy_by_seat) / len(greedy_by_seat) / (1 if p == "greedy" else 10)} for p in partners}
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps({"layout": "cramped_room", "config": {"episodes": 1, "seed": seed},
                                "partners": games}))
    return path


def test_points_come_in_budget_order_and_a_seat_at_the_all_greedy_score_is_bold(tmp_path, capsys):
    big, small = evaluation(tmp_path, "x4", [999, 10]), evaluation(tmp_path, "x1", [20, 10])
    config = budget_report.BudgetReportConfig(point=[f"4={big}", f"1={small}"], out=str(tmp_path / "out"))
    assert budget_report.main(config) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| ") and "budget" not in line]
    assert [row.split(" | ")[0] for row in rows] == ["| 1", "| 4"]
    assert rows[1].endswith("| **999** | 10 |") and rows[0].endswith("| 20 | 10 |")  # greedy pairs score < 999
    assert (tmp_path / "out.png").stat().st_size > 0 and (tmp_path / "out.md").read_text().startswith("<!--")


@pytest.mark.parametrize("bad", ["x=file", "0={path}", "2=nowhere.json", "2={other}"])
def test_bad_points_are_named(tmp_path, capsys, bad):
    path, other = evaluation(tmp_path, "a", [1, 2]), evaluation(tmp_path, "b", [1, 2], seed=5)
    config = budget_report.BudgetReportConfig(point=[f"1={path}", bad.format(path=path, other=other)],
                                              out=str(tmp_path / "out"))
    assert budget_report.main(config) == 2
    assert "--point" in capsys.readouterr().err and not (tmp_path / "out.md").exists()
