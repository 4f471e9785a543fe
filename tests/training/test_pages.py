"""The result pages' generated blocks: each command refills its own and leaves the prose alone
(`training.evaluation.pages`)."""

import json
import shutil
from pathlib import Path

import pytest

from training.evaluation import heldout, paper_eval, partner_check
from training.evaluation.pages import refill_page

ROOT = Path(__file__).resolve().parents[2]


def test_a_page_keeps_its_prose_and_names_the_blocks_it_lacks(tmp_path, capsys):
    page = tmp_path / "page.md"
    page.write_text("Intro.\n<!-- a -->\nold a\n<!-- /a -->\nMiddle.\n<!-- b -->\n<!-- /b -->\nEnd.\n")
    assert refill_page(page, {"a": "new a\n\n", "b": "new b", "c": "x"}) == ["c"]
    assert page.read_text() == "Intro.\n<!-- a -->\nnew a\n<!-- /a -->\nMiddle.\n<!-- b -->\nnew b\n<!-- /b -->\nEnd.\n"
    err = capsys.readouterr().err
    assert "refilled a, b" in err and "no <!-- c --> ... <!-- /c --> block" in err
    with pytest.raises(FileNotFoundError, match="no such file"):
        refill_page(tmp_path / "absent.md", {"a": "x"})
    assert not (tmp_path / "absent.md").exists()


def _page(tmp_path: Path, *blocks: str) -> Path:
    page = tmp_path / "results.md"
    page.write_text("# Results\n\n" + "".join(f"Prose of {b}.\n<!-- {b} -->\nstale\n<!-- /{b} -->\n\n" for b in blocks))
    return page


def _block(page: Path, name: str) -> str:
    text = page.read_text()
    return text[text.index(f"<!-- {name} -->\n") + len(f"<!-- {name} -->\n"):text.index(f"<!-- /{name} -->")]


def test_heldout_render_refills_one_block_per_agent_count(tmp_path):
    zoo = tmp_path / "zoo"
    zoo.mkdir()
    for name in ("heldout.json", "heldout_work.json"):
        shutil.copy(ROOT / "agents" / "zoo" / name, zoo / name)
    stored = json.loads((zoo / "heldout.json").read_text())
    work = json.loads((zoo / "heldout_work.json").read_text())
    page = _page(tmp_path, "heldout:2", "heldout:3")
    assert heldout.main(heldout.HeldoutConfig(zoo=str(zoo), render=True, page=str(page))) == 0
    two = {name: methods for name, methods in stored.items() if not name.endswith("_3")}
    three = {name: methods for name, methods in stored.items() if name.endswith("_3")}
    assert _block(page, "heldout:2") == heldout.table(two, work).strip("\n") + "\n"
    assert _block(page, "heldout:3") == heldout.table(three, work).strip("\n") + "\n"
    assert page.read_text().startswith("# Results\n\nProse of heldout:2.\n")
    assert heldout.main(heldout.HeldoutConfig(zoo=str(zoo), render=True, page=str(tmp_path / "no.md"))) == 2


def test_partner_check_and_paper_eval_render_refill_their_blocks(tmp_path):
    out = tmp_path / "partners" / "study_partners"
    out.parent.mkdir()
    shutil.copy(ROOT / "results" / "partners" / "study_partners.json", out.with_suffix(".json"))
    page = _page(tmp_path, "partner_check", "paper_eval:simulated")
    assert partner_check.main(partner_check.PartnerCheckConfig(out=str(out), render=True, page=str(page))) == 0
    document = json.loads(out.with_suffix(".json").read_text())
    assert _block(page, "partner_check") == partner_check.table(document)
    assert "stale" in _block(page, "paper_eval:simulated")  # not its block

    results = tmp_path / "paper_eval"
    results.mkdir()
    shutil.copy(ROOT / "results" / "paper_eval" / "simulated.json", results / "simulated.json")
    assert paper_eval.main(["render", "--out", str(results), "--names", "simulated", "--page", str(page)]) == 0
    simulated = json.loads((results / "simulated.json").read_text())
    assert _block(page, "paper_eval:simulated") == paper_eval.simulated_table(simulated).strip("\n") + "\n"
    assert _block(page, "partner_check") == partner_check.table(document)  # the other block is left alone
    assert paper_eval.main(["render", "--out", str(results), "--page", str(tmp_path / "no.md")]) == 2
