"""The human proxy's teams measured as the human-human trials are (`training.evaluation.proxy_measures`)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from training.evaluate import evaluate
from training.evaluation import proxy_measures
from training.evaluation.proxy_measures import HUMANS, ProxyMeasuresConfig

ROOT = Path(__file__).parents[2]
ZOO = ROOT / "agents" / "zoo"


def test_every_method_plays_the_proxy_at_every_seat_beside_the_human_teams(tmp_path):
    config = ProxyMeasuresConfig(layouts=("forced_coordination",), episodes=1, zoo=str(ZOO),
                                 humans=str(ROOT / "results" / "human_data" / "measures.json"), out=str(tmp_path / "p"))
    assert proxy_measures.main(config) == 0
    report = json.loads((tmp_path / "p.json").read_text())["forced_coordination"]
    assert list(report)[0] == "hproxy + hproxy" and "mep + hproxy" in report and "ibts + hproxy" in report
    assert len(report["mep + hproxy"]) == 2 and report["hproxy + hproxy"][0]["ai_share"] is None  # seats 0 and 1
    policy, proxy = str(ZOO / "forced_coordination" / "mep"), str(ZOO / "forced_coordination" / "hproxy")
    for seat, game in enumerate(report["mep + hproxy"]):  # as training.evaluate measures the same game
        seats = [proxy, proxy]
        seats[seat] = policy
        alone = evaluate("forced_coordination", seats, 1)
        assert game["score"] == alone.scores[0] and game["ai_share"] == pytest.approx(alone.share[seat], abs=1e-4)
    text = (tmp_path / "p.md").read_text()
    rows = [line for line in text.splitlines() if line.startswith("| ") and not line.startswith("| team")]
    assert rows[0].startswith(f"| {HUMANS} | 12 | 0.67 |")  # the committed human-data table's forced_coordination row
    assert rows[1].startswith("| hproxy + hproxy | 1 |")


def test_a_layout_without_a_proxy_is_refused(tmp_path, capsys):
    config = ProxyMeasuresConfig(layouts=("pipeline",), episodes=1, zoo=str(ZOO), out=str(tmp_path / "p"))
    assert proxy_measures.main(config) == 2
    assert "no human proxy for pipeline" in capsys.readouterr().err and not (tmp_path / "p.md").exists()
