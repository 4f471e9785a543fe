"""The paper's evaluations (`training.evaluation.paper_eval`): real games of shipped policies, tables and figures from
the JSON."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.agents.test_llm import FakeEndpoint
from training.evaluate import evaluate
from training.evaluation import paper_eval

ZOO = Path(__file__).parents[2] / "agents" / "zoo"


def run(tmp_path: Path, *args: str) -> dict:
    assert paper_eval.main([*args, "--zoo", str(ZOO), "--out", str(tmp_path)]) == 0
    name = "simulated" if args[0] == "simulated" else f"synthetic_{args[args.index('--partners') + 1]}"
    return json.loads((tmp_path / f"{name}.json").read_text())


def test_simulated_plays_every_seat_with_every_held_out_partner_as_evaluate_does(tmp_path):
    result = run(tmp_path, "simulated", "--settings", "forced_coordination", "pipeline",
                 "--methods", "sp", "ibts", "--episodes", "1", "--workers", "2")
    fc = result["scores"]["forced_coordination"]
    assert sorted(fc["ibts"]) == ["greedy", "hproxy", "random", "sp-heldout-3", "sp-heldout-4"]
    assert "hproxy" not in result["scores"]["pipeline"]["sp"]  # no human data for pipeline
    policy, partner = str(ZOO / "forced_coordination" / "ibts"), str(ZOO / "forced_coordination" / "hproxy")
    alone = evaluate("forced_coordination", [policy, partner], 1).scores + \
        evaluate("forced_coordination", [partner, policy], 1).scores
    assert fc["ibts"]["hproxy"] == [float(s) for s in alone]  # seat 0, then seat 1
    work = result["work"]["forced_coordination"]["ibts"]["hproxy"]  # how the policy worked in those same games
    by_seat = [evaluate("forced_coordination", seats, 1) for seats in ([policy, partner], [partner, policy])]
    assert work["share"] == [by_seat[0].share[0], by_seat[1].share[1]]
    assert work["idle"] == [by_seat[0].idle[0], by_seat[1].idle[1]]
    assert result["missing"] == [] and result["git_commit"] and result["episodes"] == 1
    assert isinstance(result["git_dirty"], bool)
    table = (tmp_path / "simulated.md").read_text()
    mean, se = paper_eval.partner_mean_se(fc["ibts"])
    assert f"| ibts | {mean:.0f} ± {se:.0f} |" in table
    assert "| chain share · idle | FC-2 | PL-2 |" in table
    assert (tmp_path / "simulated.png").read_bytes().startswith(b"\x89PNG")


def test_synthetic_personas_table_and_figure_come_from_the_json(tmp_path):
    result = run(tmp_path, "synthetic", "--partners", "personas", "--settings", "pipeline",
                 "--methods", "fcp", "ibts", "--personas", "agreeable", "neurotic", "--episodes", "2",
                 "--workers", "1")
    cells = result["scores"]
    assert sorted(cells) == ["agreeable", "neurotic"]
    assert all(len(cells[p]["pipeline"][m]) == 2 * 2 for p in cells for m in ("fcp", "ibts"))  # 2 seats x 2 episodes
    assert cells["agreeable"]["pipeline"]["ibts"] != cells["neurotic"]["pipeline"]["ibts"]
    ibts = sum(cells["agreeable"]["pipeline"]["ibts"]) / 4
    fcp = sum(cells["agreeable"]["pipeline"]["fcp"]) / 4
    table = (tmp_path / "synthetic_personas.md").read_text()
    assert f"| IBTS vs FCP | {100 * (ibts - fcp) / fcp:+.0f}% |" in table
    assert "| IBTS vs MEP | – |" in table  # not asked for: no ratio, not a zero
    shares = [v for p in cells for v in result["work"][p]["pipeline"]["ibts"]["share"] if v is not None]
    assert f"| ibts | {sum(shares) / len(shares):.2f} · " in table  # pooled over both personas' games
    first = table
    assert paper_eval.main(["render", "--out", str(tmp_path), "--names", "synthetic_personas"]) == 0
    assert (tmp_path / "synthetic_personas.md").read_text() == first


def test_synthetic_llm_partners_ask_the_endpoint_for_every_step(tmp_path, monkeypatch):
    endpoint = FakeEndpoint(lambda body, n: (200, "interact" if n % 3 else "I would go north", 0.0))
    try:
        monkeypatch.setenv("IBTS_LLM_BASE_URL", endpoint.url)
        monkeypatch.setenv("IBTS_LLM_MODEL", "scripted-paper-eval")
        monkeypatch.delenv("IBTS_LLM_CACHE", raising=False)
        result = run(tmp_path, "synthetic", "--partners", "llm", "--settings", "forced_coordination",
                     "--methods", "mep", "--personas", "extraverted", "--episodes", "1")
    finally:
        endpoint.close()
    assert len(result["scores"]["extraverted"]["forced_coordination"]["mep"]) == 2
    llm = result["llm"]
    assert llm["model"] == "scripted-paper-eval"
    assert llm["requests"] == llm["calls"] == len(endpoint.bodies) == 2 * 400  # one seat of 2 games, every step
    assert llm["failures"] == 0 and llm["invalid"] == len(range(0, 800, 3))  # every third reply is not one word
    assert "extraverted" in endpoint.bodies[0]["messages"][0]["content"].lower()


def test_bad_options_are_named(tmp_path, capsys, monkeypatch):
    assert paper_eval.main(["simulated", "--settings", "kitchen", "--out", str(tmp_path)]) == 2
    assert "unknown setting(s) kitchen" in capsys.readouterr().err
    assert paper_eval.main(["synthetic", "--personas", "grumpy", "--out", str(tmp_path)]) == 2
    assert "unknown persona(s) grumpy" in capsys.readouterr().err
    monkeypatch.delenv("IBTS_LLM_MODEL", raising=False)
    assert paper_eval.main(["synthetic", "--partners", "llm", "--out", str(tmp_path)]) == 2
    assert "IBTS_LLM_MODEL" in capsys.readouterr().err
    assert paper_eval.main(["render", "--out", str(tmp_path), "--names", "nothing"]) == 2
    assert not list(tmp_path.iterdir())  # nothing written


def test_relative_improvement_and_the_partner_mean():
    assert paper_eval.relative_improvement(90.0, 120.0) == pytest.approx(-0.25)
    mean, se = paper_eval.partner_mean_se({"a": [0.0, 2.0], "b": [10.0, 14.0]})
    assert mean == pytest.approx(6.5)
    assert se == pytest.approx((1.0 ** 2 + 2.0 ** 2) ** 0.5 / 2)  # s.e. 1 and 2, combined
