"""The method registry: every reader takes the methods from it, and a new method is one file and one line."""

import json
from pathlib import Path

import pytest

from agents.match import play_game
from agents.specs import load_agent
from overcooked.layouts import LAYOUTS
from overcooked.rules import RulesConfig
from tests.training import toy_method
from training.evaluation.fair_report import collect, draw, render
from training.experiments.experiment import ExperimentError, load, parse
from training.experiments.methods import (
    METHODS,
    REGISTRY,
    STAGES,
    Method,
    derived_seed,
    paper_methods,
    register,
    unregister,
)
from training.experiments.sweep import main as sweep_main
from training.experiments.sweep import run_node

ROOT = Path(__file__).resolve().parents[2]

TOY_TOML = """
name = "toy"
zoo = "{runs}/zoo"
equal_budgets = true

[defaults]
threads = 1

[stages.sp]
preset = "smoke"
teams = 4
total_env_steps = 400
exports = { sp = 0, "sp-heldout-3" = 3 }

[stages.toy]
pool_teams = 3
rollout_steps = 50
games_per_slot = 1
hidden = 16
minibatch = 50
epochs = 1

[stages.export]
episodes = 1

[stages.evaluate]
episodes = 1
partners = ["greedy"]

[settings.replicated]
layout = "forced_coordination"
env_steps = 300
seeds = [0]
methods = ["sp", "toy"]

[settings.forced_coordination]
env_steps = 300
methods = ["sp", "toy"]
"""


@pytest.fixture
def toy():
    register(toy_method.METHOD)  # the one registry line a new method adds
    yield toy_method.METHOD
    unregister("toy")


def test_the_shipped_registry_holds_the_paper_s_methods_and_their_stages():
    assert list(METHODS) == ["sp", "fcp", "mep", "gamma", "ibts", "ppo_bc", "hsp"] == [m.name for m in REGISTRY]
    assert paper_methods() == ("sp", "fcp", "mep", "gamma", "ibts")  # PPO_BC and HSP are not the paper's methods
    assert METHODS["hsp"].pipeline == ("hsp_pool", "hsp") and METHODS["hsp"].needs is None
    assert METHODS["ibts"].chain == ("ibts_pool", "predictor", "teacher_warmup", "teacher", "distill")
    assert METHODS["gamma"].pipeline == ("mep_pool", "gamma_vae", "gamma") and METHODS["gamma"].needs == "mep"
    assert METHODS["sp"].best_response == () and METHODS["ibts"].exports == "bundle"
    for method in METHODS.values():  # every stage is known, and no two stages share a seed offset
        assert all(STAGES[s] is stage for s, stage in method.stages.items())
    offsets = [s.seed_offset for s in STAGES.values() if s.seed_offset is not None]
    assert len(offsets) == len(set(offsets))
    assert derived_seed(2, "teacher", seat=1) == 2202


def test_a_record_that_does_not_hold_together_is_refused():
    with pytest.raises(ValueError, match="not among its stages"):
        Method("x", "X", "#000", stages={}, best_response=("x",), wire=toy_method.best_response)
    with pytest.raises(ValueError, match="exactly one of wire and policies"):
        Method("x", "X", "#000", stages={})
    with pytest.raises(ValueError, match="registered already"):
        register(METHODS["fcp"])
    with pytest.raises(ValueError, match="belong to another method"):
        register(Method("x", "X", "#000", stages={"fcp": STAGES["fcp"]}, wire=toy_method.best_response))


def test_an_unregistered_method_is_named_in_the_file_s_error(tmp_path):
    with pytest.raises(ExperimentError, match=r"\[stages.toy\]: unknown stage"):
        parse(TOY_TOML, tmp_path / "toy.toml", runs=tmp_path)
    without_table = TOY_TOML.replace("[stages.toy]", "[stages.fcp]")
    with pytest.raises(ExperimentError, match="unknown method 'toy'"):
        parse(without_table, tmp_path / "toy.toml", runs=tmp_path)


def test_a_toy_method_goes_through_the_dry_run_the_export_and_the_reports(toy, tmp_path, monkeypatch, capsys):
    file = tmp_path / "toy.toml"
    file.write_text(TOY_TOML)
    monkeypatch.setenv("IBTS_RUNS_DIR", str(tmp_path / "runs"))
    experiment = load(file)
    scope = "replicated/seed0"
    node = experiment.nodes[f"toy/{scope}"]
    assert node.deps == (f"sp/{scope}",) and node.budget_env_steps == 300
    assert node.argv[node.argv.index("--seed") + 1] == str(derived_seed(0, "toy")) == "40"
    assert f"evaluate/{scope}/toy" in experiment.nodes and "export/forced_coordination/toy" in experiment.nodes
    assert sweep_main([str(file), "--dry-run"]) == 0
    shown = capsys.readouterr().out
    assert f"toy/{scope}" in shown and "export/forced_coordination/toy" in shown

    for node_id in (f"sp/{scope}", f"toy/{scope}", f"evaluate/{scope}/sp", f"evaluate/{scope}/toy",
                    "sp/forced_coordination", "toy/forced_coordination", "export/forced_coordination/toy"):
        run_node(experiment.nodes[node_id], str(ROOT), use_gpu=False)

    summary = collect(experiment, experiment.settings["replicated"])  # the fair report
    assert summary["policies"]["toy"]["seeds_finished"] == [0] and summary["policies"]["toy"]["method"] == "toy"
    assert "| toy |" in render(summary)
    figure = draw(summary)
    toy_bars = [p for p in figure.axes[0].patches if p.get_label() in ("toy", "_nolegend_")]
    assert toy_bars and any(p.get_facecolor()[:3] == pytest.approx((0xbc / 255, 0xbd / 255, 0x22 / 255))
                            for p in figure.axes[0].patches)

    exported = experiment.zoo / "forced_coordination" / "toy"
    meta = json.loads((exported / "meta.json").read_text())
    assert (meta["method"], meta["loader"]) == ("toy", "mlp")
    layout = LAYOUTS["forced_coordination"]
    game = play_game(layout, [load_agent(str(exported)), load_agent("greedy")], seed=0, rules=RulesConfig(horizon=20))
    assert len(game.history.actions) == 20
