"""Model cards played again (`training.evaluation.cards`): the named partners' rows, nothing else of a directory."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from training.evaluation.cards import CardsConfig, main

ZOO = Path(__file__).parents[2] / "agents" / "zoo"


@pytest.fixture
def zoo(tmp_path):
    """A copy of two forced_coordination cards: a self-play team's (export's format) and a bc model's (bc's format)."""
    for name in ("sp", "bc"):
        shutil.copytree(ZOO / "forced_coordination" / name, tmp_path / "forced_coordination" / name)
    return tmp_path


def _tamper(policy: Path, key: str) -> dict:
    """Make the card's greedy row at seat 0 false, in meta.json and the README; returns the true meta."""
    meta = json.loads((policy / "meta.json").read_text())
    wrong = json.loads(json.dumps(meta))
    row = wrong["evaluation"]["partners"]["greedy"][0] if key == "partners" else wrong["evaluation"]["greedy, seat 0"]
    row["score_mean"] += 1.0
    (policy / "meta.json").write_text(json.dumps(wrong, indent=2) + "\n")
    card = (policy / "README.md").read_text()
    shown = f"{row['score_mean'] - 1.0:.1f} ±"
    assert shown in card
    (policy / "README.md").write_text(card.replace(shown, f"{row['score_mean']:.1f} ±", 1))
    return meta


def test_a_card_whose_rows_no_longer_replay_is_found_and_played_again(zoo, capsys):
    sp, bc = zoo / "forced_coordination" / "sp", zoo / "forced_coordination" / "bc"
    assert main(CardsConfig(zoo=str(zoo), check=True)) == 0  # the shipped cards replay as they stand
    weights = {p: (p / "actor.safetensors").read_bytes() for p in (sp, bc)}
    true = {sp: _tamper(sp, "partners"), bc: _tamper(bc, "bc")}
    readmes = {p: (ZOO / "forced_coordination" / p.name / "README.md").read_text() for p in (sp, bc)}
    assert main(CardsConfig(zoo=str(zoo), check=True)) == 1
    assert "2 of 2 cards differ" in capsys.readouterr().out
    assert main(CardsConfig(zoo=str(zoo))) == 0
    for policy in (sp, bc):
        meta = json.loads((policy / "meta.json").read_text())
        replayed = meta["evaluation"].pop("replayed")
        before = true[policy]["evaluation"].pop("replayed", [])  # the shipped card's own earlier replays, if any
        assert replayed[:-1] == before and replayed[-1]["partners"] == ["greedy"] and replayed[-1]["git_commit"]
        assert meta == true[policy]  # the true scores again, every other field as it was
        assert (policy / "README.md").read_text() == readmes[policy]
        assert (policy / "actor.safetensors").read_bytes() == weights[policy]
    assert main(CardsConfig(zoo=str(zoo), check=True)) == 0


@pytest.mark.parametrize(("config", "message"), [
    (CardsConfig(partners=["persona:agreeable"]), "unknown partner"),
    (CardsConfig(layouts=["nowhere"]), "no policy directory of layout"),
    (CardsConfig(zoo="/nonexistent/zoo"), "is not a directory"),
])
def test_bad_arguments_are_named(config, message, capsys):
    assert main(config) == 2
    assert message in capsys.readouterr().err
