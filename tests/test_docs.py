"""The docs cannot rot: their examples run, their links resolve, and the repository stands alone.

- Every fenced `python` example in README.md, CHANGELOG.md and docs/**/*.md runs, in a fresh namespace from the
  repository root. An example is skipped only when it reads a file that a run writes and the checkout does not have
  (a quoted relative path such as "release/games.parquet" that does not exist); the skip names the path.
- Every relative Markdown link in README.md, CHANGELOG.md and docs/**/*.md points to an existing file, and every
  `docs/<file>` named anywhere in the code or docs exists.
- No file refers to documents outside the repository (the `shared/` folder beside the checkout, or the
  documents it held): what the code relies on is in docs/ in our own words.
- Every `python -m <module>` of ours that README.md, docs/*.md, the Makefile, experiments/*.toml or a
  shipped card names exists, and a few cheap ones answer `--help`.
- docs/deployment.md lists every setting the server reads, by its environment variable, and nothing else.
- Every shipped MLP policy's card names the trainer that made it as `training.algorithms.export` writes it now.
"""

from __future__ import annotations

import importlib.util
import json
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").rglob("*.md"))]
RESULTS = ROOT / "docs" / "results"
"""The site's results pages, whose tables are the committed result files' renders (the tests below)."""
OUR_PACKAGES = {"overcooked", "agents", "training", "server", "study", "benchmarks"}
SKIPPED_DIRS = {".git", ".venv", ".venv-ref", ".venv-jaxmarl", "node_modules", "data", "runs", "artifacts", "build",
                "__pycache__", ".pytest_cache", ".mypy_cache", ".ruff_cache", ".hypothesis"}
TEXT_SUFFIXES = {".py", ".md", ".toml", ".ini", ".cfg", ".txt", ".sh", ".js", ".html", ".css", ".json", ".yml",
                 ".yaml"}
# Names of what the folder beside the checkout held; a reference to any of them means the repository does
# not stand alone. This file is the one place allowed to spell them.
OUTSIDE = ("shared/", "engine-dynamics.md", "paper-ibts.md", "training-notes.md", "study-instruments.md",
           "study-platforms.md", "ibts-paper.tex", "style-anchors.md", "STYLE.md")


@dataclass(frozen=True)
class Example:
    """One fenced code block of a Markdown file."""

    path: Path
    line: int
    language: str
    code: str

    def __str__(self) -> str:
        return f"{self.path.relative_to(ROOT)}:{self.line}"


def fenced_blocks(path: Path) -> list[Example]:
    """The fenced code blocks of a Markdown file, with the line their code starts on."""
    blocks, language, start, lines = [], None, 0, []
    for number, text in enumerate(path.read_text().splitlines(), start=1):
        if language is None and text.startswith("```"):
            language, start, lines = text[3:].strip(), number + 1, []
        elif language is not None and text.startswith("```"):
            blocks.append(Example(path, start, language, "\n".join(lines) + "\n"))
            language = None
        elif language is not None:
            lines.append(text)
    return blocks


def repository_files() -> list[Path]:
    """Every text file of the checkout, without virtual environments, caches and run outputs."""
    found = []
    for path in ROOT.rglob("*"):
        parts = path.relative_to(ROOT).parts
        if any(part in SKIPPED_DIRS or part.endswith(".egg-info") for part in parts) or not path.is_file():
            continue
        if path.suffix in TEXT_SUFFIXES or path.name in ("Makefile", "run"):
            found.append(path)
    return found


PYTHON_EXAMPLES = [b for doc in DOCS for b in fenced_blocks(doc) if b.language == "python"]
QUOTED_PATH = re.compile(r"""["']([A-Za-z0-9_.-]+/[A-Za-z0-9_./-]*)["']""")


def missing_inputs(example: Example) -> list[str]:
    """Quoted relative paths an example reads that the checkout does not have (written by a run)."""
    return [p for p in QUOTED_PATH.findall(example.code) if not (ROOT / p).exists()]


def test_the_docs_have_python_examples():
    assert len(PYTHON_EXAMPLES) >= 5, [str(e) for e in PYTHON_EXAMPLES]


@pytest.mark.parametrize("example", PYTHON_EXAMPLES, ids=str)
def test_python_example_runs(example: Example, monkeypatch: pytest.MonkeyPatch):
    missing = missing_inputs(example)
    if missing:
        pytest.skip(f"reads {', '.join(sorted(set(missing)))}, which a run writes and the checkout does not have")
    monkeypatch.chdir(ROOT)
    code = compile("\n" * (example.line - 1) + example.code, str(example.path), "exec")
    exec(code, {"__name__": f"docs_example_{example.line}"})  # noqa: S102 - the docs' own examples


MARKDOWN_LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(doc: Path):
    broken = []
    for target in MARKDOWN_LINK.findall(doc.read_text()):
        if re.match(r"^[a-z]+:", target) or target.startswith("#"):
            continue  # a URL or an anchor on the same page
        if not (doc.parent / target.split("#")[0]).exists():
            broken.append(target)
    assert not broken, f"{doc.relative_to(ROOT)} links to missing files: {broken}"


DOCS_PATH = re.compile(r"\bdocs/[\w./-]*?\.(?:md|png|json|tex)\b")


def test_every_docs_file_named_anywhere_exists():
    missing = {}
    for path in repository_files():
        if path.suffix == ".json" and "zoo" in path.parts:
            continue  # policy metadata: run paths, not docs
        for name in set(DOCS_PATH.findall(path.read_text(errors="replace"))):
            if not (ROOT / name).exists():
                missing.setdefault(name, []).append(str(path.relative_to(ROOT)))
    assert not missing, f"named but missing: {missing}"


def test_nothing_refers_to_documents_outside_the_repository():
    this_file = Path(__file__).resolve()
    found = [f"{path.relative_to(ROOT)}: {name}" for path in repository_files() if path.resolve() != this_file
             for name in OUTSIDE if name in path.read_text(errors="replace")]
    assert not found, found


RUNNERS = [ROOT / "Makefile", *sorted((ROOT / "experiments").glob("*.toml")),
           *sorted((ROOT / "agents" / "zoo").glob("*/*/README.md"))]
"""Beside the docs, what tells people a command to run: make's targets, the experiments files, the cards."""


def modules_named(files: list[Path]) -> set[str]:
    """Our modules that `files` run as `python -m <module>` (or make's `$(PY) -m <module>`)."""
    names = {m for path in files for m in re.findall(r"(?:python|\$\(PY\)) -m ([A-Za-z_][\w.]*)", path.read_text())}
    return {m.rstrip(".") for m in names if m.split(".")[0] in OUR_PACKAGES}


@pytest.mark.parametrize(("files", "expected"), [
    (DOCS, {"overcooked", "server", "training.algorithms.mappo", "study.release"}),
    (RUNNERS, {"training.experiments.sweep", "training.algorithms.mappo", "benchmarks.server"}),
], ids=["docs", "makefile-experiments-cards"])
def test_every_module_the_docs_run_exists(files: list[Path], expected: set[str]):
    named = modules_named(files)
    assert expected <= named
    missing = []
    for module in sorted(named):
        spec = importlib.util.find_spec(module)
        if spec is not None and spec.submodule_search_locations is not None:  # a package runs its __main__
            spec = importlib.util.find_spec(f"{module}.__main__")
        if spec is None:
            missing.append(module)
    assert not missing, f"the docs run modules that do not exist: {missing}"


@pytest.mark.parametrize("module", ["overcooked", "server", "study.release"])
def test_cheap_commands_answer_help(module: str):
    result = subprocess.run([sys.executable, "-m", module, "--help"], cwd=ROOT, capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "usage" in result.stdout.lower()


def test_deployment_lists_every_server_setting():
    pytest.importorskip("pydantic_settings")
    from server.config import Settings

    text = (ROOT / "docs" / "deployment.md").read_text()
    expected = {f"IBTS_{name.upper()}" for name in Settings.model_fields}
    table = set(re.findall(r"^\| `(IBTS_[A-Z_]+)` \|", text, flags=re.MULTILINE))
    assert table == expected, f"missing: {sorted(expected - table)}, not settings: {sorted(table - expected)}"


def test_shipped_cards_name_their_trainer():
    pytest.importorskip("torch")
    from training.algorithms.export import _vae_paragraph, made_by

    cards = 0
    for meta_file in sorted((ROOT / "agents" / "zoo").glob("*/*/meta.json")):
        meta = json.loads(meta_file.read_text())
        if meta["method"] in ("ibts", "bc", "hproxy"):
            continue  # their cards come from training.algorithms.distill and training.algorithms.bc
        card = (meta_file.parent / "README.md").read_text()
        assert made_by(meta) in card, f"{meta_file.parent.relative_to(ROOT)}: the card's 'Made by' is stale"
        assert _vae_paragraph(meta).strip() in card, f"{meta_file.parent.relative_to(ROOT)}: its VAE paragraph is stale"
        trainer = ("`training.algorithms.mappo`" if meta["method"] == "sp"
                   else "`training.algorithms.best_response --method")
        assert f"Made by {trainer}" in card, meta_file.parent
        cards += 1
    assert cards >= 30


def test_a_best_response_is_not_credited_to_mappo():
    pytest.importorskip("torch")
    from training.algorithms.export import made_by

    meta = {"method": "mep", "env_steps": 10, "wall_time_s": 0, "seeds": {"train": 1, "team": 0},
            "git_commit": "c", "train_config": {"hidden": 32, "method": "mep", "pool_run": "runs/mep_pool/x"}}
    assert "training.algorithms.mappo" not in made_by(meta) and "--method mep" in made_by(meta)
    assert "`runs/mep_pool/x`" in made_by(meta)
    sp = {**meta, "method": "sp", "train_config": {"hidden": 32, "teams": 5}}
    assert made_by(sp).startswith("Made by `training.algorithms.mappo`") and "5 team(s) trained together" in made_by(sp)


def _readme_block(text: str) -> str:
    return re.sub(r"\s+\n", "\n", text).strip()


@pytest.mark.parametrize("name", ["simulated", "synthetic_personas"])
def test_the_results_page_shows_the_committed_paper_evaluation(name: str):
    """The results page's paper-evaluation tables are `training.evaluation.paper_eval render`'s output for the committed
    JSON."""
    import json

    from training.evaluation import paper_eval

    result = json.loads((ROOT / "results" / "paper_eval" / f"{name}.json").read_text())
    draw = paper_eval.simulated_table if result["kind"] == "simulated" else paper_eval.synthetic_table
    rendered = draw(result)
    assert _readme_block(rendered) in _readme_block((RESULTS / "paper-evaluations.md").read_text())
    assert rendered == (ROOT / "results" / "paper_eval" / f"{name}.md").read_text()


def test_the_zoo_page_s_held_out_tables_are_rendered_from_heldout_json():
    """Every layout's held-out table on the zoo's results page is `training.evaluation.heldout --render`'s output, from
    the committed JSON."""
    import json

    from training.evaluation.heldout import table

    stored = json.loads((ROOT / "agents" / "zoo" / "heldout.json").read_text())
    work = json.loads((ROOT / "agents" / "zoo" / "heldout_work.json").read_text())
    assert set(work) == set(stored)  # every layout's tables show how its policies worked
    readme = _readme_block((RESULTS / "zoo.md").read_text())
    for name in stored:
        assert _readme_block(table({name: stored[name]}, work)) in readme, name


def test_the_fair_page_s_tables_are_the_committed_reports():
    """Each committed fair-comparison table is `training.evaluation.fair_report`'s render of its JSON, and its page
    shows it."""
    import json

    from training.evaluation.fair_report import render

    reports = sorted((ROOT / "results" / "fair").glob("*.json"))
    assert reports, "results/fair holds no report"
    readme = (RESULTS / "fair.md").read_text()
    for path in reports:
        rendered = render(json.loads(path.read_text()))
        assert rendered == path.with_suffix(".md").read_text(), path.name
        block = re.search(rf"<!-- fair:{path.stem} -->\n(.*?)<!-- /fair:{path.stem} -->", readme, re.S)
        if block:  # the page shows the settings it names
            assert _readme_block(block.group(1)) == _readme_block(rendered), path.name
        figure = path.with_suffix(".png")
        if any(row["seeds_finished"] for row in json.loads(path.read_text())["policies"].values()):
            # `draw` made it from this JSON (test_fair checks what it plots); the page shows it under its table
            assert figure.exists(), f"{figure.name}: run the report again"
            if block:
                assert f"](../../results/fair/{figure.name})" in readme[block.end():block.end() + 600], figure.name
        else:
            assert not figure.exists(), f"{figure.name}: a figure of a setting with nothing finished"
    assert "<!-- fair:pipeline -->" in readme
