"""The partner check plays a study config's partners at every seat against the greedy cook in that seat."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from study.protocol import load_config
from training.evaluation import partner_check

SHIPPED = Path("results/partners/study_partners")


def toy_config(tmp_path: Path) -> Path:
    """The paper's config with one 1h1a layout and a toy zoo: the greedy cook, a random agent and a copied policy."""
    zoo = tmp_path / "zoo" / "forced_coordination"
    shutil.copytree("agents/zoo/forced_coordination/mep", zoo / "copied")
    head = Path("study/configs/paper.toml").read_text().split("[conditions.1h1a]")[0]
    text = head + f"""
[conditions.1h1a]
n_humans = 1
layouts = ["forced_coordination"]
practice_layouts = ["forced_coordination"]
target_n = 2

[conditions.1h1a.partners]
GREEDY = "greedy"
RANDOM = "random"
COPIED = "{tmp_path}/zoo/{{layout}}/copied"
"""
    path = tmp_path / "toy.toml"
    path.write_text(text)
    return path


def test_a_toy_zoo_is_checked_at_every_seat_and_greedy_meets_its_own_reference(tmp_path, capsys):
    config = partner_check.PartnerCheckConfig(config=str(toy_config(tmp_path)), episodes=1, out=str(tmp_path / "out"))
    assert partner_check.main(config) == 0
    document = json.loads((tmp_path / "out.json").read_text())
    rows = {(row["label"], row["seat"]): row for row in document["rows"]}
    assert set(rows) == {(label, seat) for label in ("GREEDY", "RANDOM", "COPIED") for seat in (0, 1)}
    for seat in (0, 1):
        greedy = partner_check.verdicts(rows["GREEDY", seat])
        assert set(greedy) == {"greedy", "personas", "hproxy"}  # FC ships a human proxy
        assert all(score == reference and ok for score, reference, ok in greedy.values())
        assert set(rows["GREEDY", seat]["scores"]["personas"]) == {f"persona:{p}" for p in partner_check.PERSONAS}
        random = partner_check.verdicts(rows["RANDOM", seat])
        assert not any(ok for _, _, ok in random.values())  # a random seat on FC sinks the team
    # the all-greedy team is the greedy teammates' reference at every seat
    assert rows["COPIED", 0]["reference"]["greedy"] == rows["COPIED", 1]["reference"]["greedy"]
    assert rows["COPIED", 1]["study_seat"] == 1 and rows["COPIED", 0]["digest"] == partner_check.digest(
        str(tmp_path / "zoo/forced_coordination/copied"))
    assert rows["RANDOM", 0]["digest"] is None
    printed = capsys.readouterr().out
    assert printed == partner_check.table(document)
    assert "2 of 6 (partner, seat) rows meet all three goals" in printed
    assert (tmp_path / "out.md").read_text().endswith(printed)
    assert partner_check.main(partner_check.PartnerCheckConfig(out=str(tmp_path / "out"), render=True)) == 0
    assert capsys.readouterr().out == printed


def test_a_digest_changes_with_any_file_of_the_policy(tmp_path):
    shutil.copytree("agents/zoo/forced_coordination/mep", tmp_path / "p")
    before = partner_check.digest(str(tmp_path / "p"))
    meta = tmp_path / "p" / "meta.json"
    meta.write_text(meta.read_text() + " ")
    assert partner_check.digest(str(tmp_path / "p")) != before


def test_a_candidate_is_checked_in_a_partner_s_place(tmp_path):
    config = partner_check.PartnerCheckConfig(config=str(toy_config(tmp_path)), episodes=1, out=str(tmp_path / "out"),
                                              replace=("RANDOM=greedy",))
    assert partner_check.main(config) == 0
    rows = json.loads((tmp_path / "out.json").read_text())["rows"]
    assert {row["spec"] for row in rows if row["label"] == "RANDOM"} == {"greedy"}
    assert all(ok for row in rows if row["label"] == "RANDOM" for _, _, ok in partner_check.verdicts(row).values())


@pytest.mark.parametrize(("flags", "message"), [
    ({"replace": ("NOBODY=greedy",)}, "--replace 'NOBODY=greedy'"),
    ({"layouts": ("cramped_room",)}, "not a layout of"),
    ({"episodes": 0}, "--episodes 0"),
    ({"config": "nowhere.toml"}, "nowhere.toml"),
])
def test_bad_arguments_are_named(tmp_path, capsys, flags, message):
    config = partner_check.PartnerCheckConfig(out=str(tmp_path / "out"), **flags)
    assert partner_check.main(config) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "out.json").exists()


def test_render_without_results_says_what_to_run(tmp_path, capsys):
    assert partner_check.main(partner_check.PartnerCheckConfig(out=str(tmp_path / "none"), render=True)) == 2
    assert "run without --render" in capsys.readouterr().err


def test_the_committed_check_measured_the_agents_the_study_deploys_and_its_page_shows_it():
    document = json.loads(SHIPPED.with_suffix(".json").read_text())
    measured = {(row["layout"], row["label"]): row for row in document["rows"]}
    study = load_config(Path(document["config"]))
    for agent in partner_check.deployed(study):
        row = measured[agent["layout"], agent["label"]]
        assert row["spec"] == agent["spec"]
        assert row["digest"] == partner_check.digest(agent["spec"]), f"{agent['spec']} changed since it was checked"
    assert {(row["layout"], row["label"]) for row in document["rows"]} == {
        (agent["layout"], agent["label"]) for agent in partner_check.deployed(study)}
    assert partner_check.table(document) in Path("docs/results/partner-check.md").read_text()


def _document(layouts: dict[str, list[str]], command: str = "python -m training.evaluation.partner_check",
              episodes: int = 5):
    rows = [{"layout": layout, "label": label, "seat": 0} for layout, labels in layouts.items() for label in labels]
    return {"command": command, "config": "c.toml", "episodes": episodes, "seeds": list(range(900, 900 + episodes)),
            "goals": partner_check.GOALS, "reference": "greedy", "rows": rows}


def test_one_layout_checked_again_replaces_its_rows_and_keeps_the_others():
    old = _document({"forced_coordination": ["MEP", "IBTS"], "pipeline": ["MEP", "IBTS"], "pipeline_3": ["MEP"]})
    new = _document({"pipeline": ["MEP", "IBTS"]},
                    command="python -m training.evaluation.partner_check --layouts pipeline")
    for row in new["rows"]:
        row["new"] = True
    merged = partner_check.merge(old, new, ("pipeline",))
    assert [(r["layout"], r["label"], r.get("new", False)) for r in merged["rows"]] == [
        ("forced_coordination", "MEP", False), ("forced_coordination", "IBTS", False), ("pipeline", "MEP", True),
        ("pipeline", "IBTS", True), ("pipeline_3", "MEP", False)]  # in the config's order
    assert merged["command"] == old["command"] and merged["updated_by"] == [new["command"]]
    with pytest.raises(ValueError, match="differs in episodes, seeds"):
        partner_check.merge(old, _document({"pipeline": ["MEP"]}, episodes=2), ("pipeline",))
