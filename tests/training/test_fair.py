"""Fair comparisons: seeds expand into replicates, budgets are equal or refused, the report aggregates over seeds."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import tyro
from scipy.stats import sem

from overcooked.layouts import get_layout
from tests.training.tiny import tiny_toml
from training.algorithms.best_response import BestResponseConfig
from training.algorithms.distill import DistillConfig
from training.algorithms.mappo import PRESETS, MappoConfig
from training.evaluation.fair_eval import EvaluationConfig
from training.evaluation.fair_report import ReportConfig, collect, draw, render
from training.evaluation.fair_report import main as report_main
from training.experiments.budgets import budget_problems, method_budgets
from training.experiments.experiment import ExperimentError, load, parse
from training.experiments.methods import STAGES, derived_seed
from training.experiments.stages import REPLICATE_STRIDE, distill_env_steps
from training.experiments.sweep import main as sweep_main

ROOT = Path(__file__).resolve().parents[2]
FAIR = ROOT / "experiments" / "fair.toml"
SETTINGS = {"pipeline": 5_000_000, "forced_coordination_3": 3_000_000}
METHODS = ["sp", "fcp", "mep", "gamma", "ibts"]
OUTSIDE = {"pipeline": ["hsp"], "forced_coordination_3": ["hsp"]}
"""Methods outside the paper that a setting trains beside the paper's (training.experiments.methods.hsp)."""
MIXED = {"pipeline": ["mep-hsp", "gamma-hsp", "ibts-hsp"],
         "forced_coordination_3": ["mep-hsp", "gamma-hsp", "ibts-hsp", "ibts-hsp-own"]}
"""Variants that play HSP's pool in half their slots (tests/training/test_mixed_pool.py); ibts-hsp-own's teachers
earn no r_steer there (test_ibts.py)."""
VARIANTS = ["fcp-warmup", "mep-warmup", "gamma-warmup", "ibts-warmup"]
"""experiments/fair.toml's named variants, outside the paper: each method with random partners first."""
SELFPLAY = {"pipeline": ["mep-selfplay", "mep-selfwarmup", "ibts-warmup-gentle", "mep-warmup-hsp", "gamma-warmup-hsp",
                         "ibts-shared-warmup", "ibts-warmup-hsp", "mep-warmup-noisy", "gamma-warmup-noisy",
                         "ibts-warmup-noisy"], "forced_coordination_3": []}
"""Variants run on pipeline only: MEP with copies of its learner in part of the slots or as the warm-up's partners
(test_self_copy.py), IBTS with a gentler steering reward, the warm-up and HSP's teams together, and IBTS's shared
warm-up (test_shared_warmup.py)."""
RANDSTART = {"pipeline": [], "forced_coordination_3": ["mep-randstart", "gamma-randstart", "ibts-randstart",
                                                        "mep-noise", "gamma-noise", "ibts-noise", "mep-shuffle",
                                                        "gamma-shuffle", "ibts-shuffle"]}
"""Variants run on FC-3 only: each method with random start states, with noisy partners and with the counter shuffle
(test_variants.py)."""


@pytest.fixture
def fair(tmp_path):
    return load(FAIR, runs=tmp_path)


def parsed(node):
    """The config the node's command runs with, parsed as its module parses it."""
    if node.module == "training.algorithms.mappo":
        return tyro.cli(MappoConfig, default=PRESETS[node.argv[0]][1], args=list(node.argv[1:]))
    config = {"training.algorithms.best_response": BestResponseConfig, "training.algorithms.distill": DistillConfig,
              "training.evaluation.fair_eval": EvaluationConfig}.get(node.module)
    return tyro.cli(config, args=list(node.argv)) if config else None


def seed_of(node) -> int:
    return int(node.argv[list(node.argv).index("--seed") + 1])


def test_seeds_expand_into_one_whole_pipeline_per_seed(fair):
    nodes = fair.nodes
    for setting in SETTINGS:
        n_agents = get_layout(setting).n_agents
        for seed in (0, 1, 2):
            scope = f"{setting}/seed{seed}"
            expected = {f"{stage}/{scope}" for stage in ("sp", "fcp", "mep_pool", "mep", "gamma_vae", "gamma",
                                                         "ibts_pool", "predictor", "distill")}
            expected |= {f"teacher/{scope}/seat{s}" for s in range(n_agents)}
            expected |= {f"evaluate/{scope}/{policy}" for policy in METHODS + OUTSIDE[setting]}
            expected |= {f"{stage}/{scope}" for method in OUTSIDE[setting] for stage in (f"{method}_pool", method)}
            paper = {n for n, node in nodes.items() if node.scope == scope and node.variant is None}
            assert paper == expected  # the named variants (tests/training/test_variants.py) come beside these
            for node_id in expected:  # a replicate depends on nothing of another
                assert nodes[node_id].replicate == seed and nodes[node_id].setting == setting
                assert all(nodes[dep].scope == scope for dep in nodes[node_id].deps), node_id
            assert nodes[f"fcp/{scope}"].deps == (f"sp/{scope}",)
            assert nodes[f"distill/{scope}"].deps == tuple(f"teacher/{scope}/seat{s}" for s in range(n_agents))
            # every policy is evaluated with the held-out SP teams of its own replicate's pool, and no zoo
            sp_run = str(fair.runs / f"sp/{scope}")
            for policy in METHODS + OUTSIDE[setting]:
                evaluation = parsed(nodes[f"evaluate/{scope}/{policy}"])
                assert evaluation.pool_run == sp_run and evaluation.heldout_team == [3, 4]
                assert evaluation.partner == ["greedy", "random", "persona:agreeable", "persona:extraverted",
                                              "persona:neurotic"]  # neither layout has a human proxy
                assert set(nodes[f"evaluate/{scope}/{policy}"].deps) == {
                    f"{'distill' if policy == 'ibts' else policy}/{scope}", f"sp/{scope}"}
            assert parsed(nodes[f"evaluate/{scope}/ibts"]).policy == str(fair.runs / f"distill/{scope}/bundle")
            assert parsed(nodes[f"fcp/{scope}"]).pool_run == sp_run
    assert not any(node.stage in ("export", "heldout", "heldout_hproxy") for node in nodes.values())
    assert all(node.zoo is None and node.zoo_target is None for node in nodes.values())
    for node in nodes.values():  # everything is written below the node's own run directory
        for flag in ("--run-dir", "--out"):
            if flag in node.argv:
                assert Path(node.argv[list(node.argv).index(flag) + 1]).is_relative_to(node.run_dir), node.id


def test_every_stage_of_every_replicate_has_its_own_derived_seed(fair):
    # the paper's methods; a named variant has its method's seeds (tests/training/test_variants.py)
    trained = [node for node in fair.nodes.values() if node.stage != "evaluate" and node.variant is None]
    for setting in SETTINGS:  # distinct across stages, seats and replicates (replicate k of each layout alike)
        seeds = [seed_of(node) for node in trained if node.setting == setting]
        assert len(set(seeds)) == len(seeds) == 3 * (9 + get_layout(setting).n_agents + 2 * len(OUTSIDE[setting]))
    for node in trained:  # what the trainer runs with is the derivation
        seat = int(node.id.rsplit("seat", 1)[1]) if node.stage == "teacher" else 0
        assert seed_of(node) == REPLICATE_STRIDE * node.replicate + STAGES[node.stage].seed_offset + seat
        assert parsed(node) is None or parsed(node).seed == seed_of(node)
    # replicate 0's pools and teachers have the study's seeds
    study = load(ROOT / "experiments" / "study.toml", runs=fair.runs)
    for ours, theirs in (("sp/pipeline/seed0", "sp/pipeline"), ("mep_pool/pipeline/seed0", "mep_pool/pipeline"),
                         ("ibts_pool/pipeline/seed0", "ibts_pool/pipeline"),
                         ("teacher/pipeline/seed0/seat1", "teacher/pipeline/seat1")):
        assert seed_of(fair.nodes[ours]) == seed_of(study.nodes[theirs]) == {"s": 0, "m": 100, "i": 200,
                                                                             "t": 202}[ours[0]]
    evaluations = {seed_of(n) for n in fair.nodes.values() if n.stage == "evaluate"}
    assert evaluations == {derived_seed(k, "evaluate") for k in (0, 1, 2)}
    assert not evaluations & {seed_of(node) for node in trained}


def test_the_fair_file_gives_every_method_the_same_budget(fair):
    assert fair.equal_budgets and budget_problems(fair) == []
    budgets = method_budgets(fair)
    for setting, env_steps in SETTINGS.items():
        n_agents = get_layout(setting).n_agents
        for seed in (0, 1, 2):
            scope = f"{setting}/seed{seed}"
            by_method = budgets[scope]
            outside = VARIANTS + OUTSIDE[setting] + MIXED[setting] + SELFPLAY[setting] + RANDSTART[setting]
            assert {m: b.total for m, b in by_method.items()} == {"sp": None, "fcp": env_steps, "mep": env_steps,
                                                                 "gamma": env_steps, "ibts": env_steps,
                                                                 **{v: env_steps for v in outside}}
            assert {b.pool_env_steps for b in by_method.values()} == {env_steps}
            assert by_method["gamma"].pool == f"mep_pool/{scope}" and by_method["fcp"].pool == f"sp/{scope}"
            # IBTS: the teachers (as their commands say) and the distillation's rollouts make up the stage
            teachers = [parsed(fair.nodes[f"teacher/{scope}/seat{s}"]) for s in range(n_agents)]
            distill = parsed(fair.nodes[f"distill/{scope}"])
            rollouts = distill_env_steps([t.pool_teams * t.games_per_slot for t in teachers], distill.episodes, 400)
            assert rollouts == n_agents * 4 * 5 * 8 * 400  # 4 rounds of 5 slots x 8 games, 400 steps each
            assert by_method["ibts"].stage == {**{f"teacher/{scope}/seat{s}": t.total_env_steps
                                                  for s, t in enumerate(teachers)}, f"distill/{scope}": rollouts}
            assert sum(t.total_env_steps for t in teachers) + rollouts == env_steps
            assert {t.total_env_steps for t in teachers} == {(env_steps - rollouts) // n_agents}
            assert parsed(fair.nodes[f"fcp/{scope}"]).total_env_steps == env_steps


def test_the_distillation_count_is_the_one_distill_records():
    # tests/training/test_ibts.py checks that distilling two teachers (3 pool slots x 2 games each, one round)
    # records 2 * 3 * 2 * 400 samples, one per env-step of their rollouts; the sweep counts those samples.
    assert distill_env_steps([3 * 2, 3 * 2], episodes=1, horizon=400) == 2 * 3 * 2 * 400
    assert distill_env_steps([6, 6, 6], episodes=2, horizon=10) == 360


ODD = """
name = "t"
[stages.teacher]
pool_teams = 2
games_per_slot = 1
[stages.distill]
episodes = 1
[settings.forced_coordination_3]
env_steps = 100_001
seeds = [4]
methods = ["ibts"]
"""


def test_teachers_share_what_the_distillation_leaves_to_the_env_step(tmp_path):
    experiment = parse(ODD, Path("t.toml"), runs=tmp_path)
    shares = [experiment.nodes[f"teacher/forced_coordination_3/seed4/seat{s}"].budget_env_steps for s in range(3)]
    rollouts = 3 * 2 * 1 * 400
    assert experiment.nodes["distill/forced_coordination_3/seed4"].budget_env_steps == rollouts
    assert sum(shares) + rollouts == 100_001 and shares == [32_534, 32_534, 32_533]
    given = parse(ODD + "[settings.forced_coordination_3.teacher]\ntotal_env_steps = 50_000\n", Path("t.toml"),
                  runs=tmp_path)  # a teacher budget the file gives is kept, and counted as given
    assert method_budgets(given)["forced_coordination_3/seed4"]["ibts"].total == 3 * 50_000 + rollouts
    seeds = [seed_of(n) for n in experiment.nodes.values()]
    assert seeds == [4200, 4210, 4201, 4202, 4203, 4220, 4900]


def _fair_with(tmp_path, extra: str):
    text = FAIR.read_text() + extra
    return parse(text, tmp_path / "fair.toml", runs=tmp_path)


@pytest.mark.parametrize(("extra", "problem"), [
    ("[settings.pipeline.fcp]\ntotal_env_steps = 4_000_000\n",
     r"pipeline/seed0: the best-response stages differ: fcp 4,000,000; mep 5,000,000; gamma 5,000,000; "
     r"ibts 5,000,000 \(teacher/seat0 2,436,000 \+ teacher/seat1 2,436,000 \+ distill 128,000\)"),
    ("[settings.forced_coordination_3.teacher]\ntotal_env_steps = 3_000_000\n",
     r"forced_coordination_3/seed2: the best-response stages differ: .*ibts 9,192,000 "),
    ("[settings.pipeline.mep_pool]\ntotal_env_steps = 4_000_000\n",
     r"pipeline/seed1: the pools differ per team: sp/pipeline/seed1 5,000,000, mep_pool/pipeline/seed1 4,000,000, "
     r"ibts_pool/pipeline/seed1 5,000,000"),
])
def test_unequal_budgets_are_named_and_refused(tmp_path, capsys, monkeypatch, extra, problem):
    experiment = _fair_with(tmp_path, extra)
    problems = budget_problems(experiment)
    assert any(re.search(problem, p) for p in problems), problems
    assert len(problems) == 3  # one per replicate of the changed setting
    monkeypatch.setenv("IBTS_RUNS_DIR", str(tmp_path / "runs"))
    (tmp_path / "unequal.toml").write_text(FAIR.read_text() + extra)
    assert sweep_main([str(tmp_path / "unequal.toml"), "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert "error: " in err and "says equal_budgets = true, but:" in err and "--allow-unequal" in err
    assert re.search(problem, err)
    assert sweep_main([str(tmp_path / "unequal.toml"), "--dry-run", "--allow-unequal"]) == 0
    captured = capsys.readouterr()
    assert captured.err.startswith("warning: ") and "budgets of pipeline/seed0 [env-steps]:" in captured.out
    (tmp_path / "unequal.toml").write_text((FAIR.read_text() + extra).replace("equal_budgets = true", ""))
    assert sweep_main([str(tmp_path / "unequal.toml"), "--dry-run"]) == 0  # no claim, no check


def test_the_teachers_derived_budget_is_equal_when_stated_by_hand(tmp_path):
    stated = "[settings.pipeline.teacher]\ntotal_env_steps = 2_436_000\n"
    experiment = _fair_with(tmp_path, stated)
    for scope, methods in method_budgets(experiment).items():
        # the shared warm-up comes on top of teachers whose budget is stated: the variants that differ
        totals = {m: b.total for m, b in methods.items() if m != "sp"}
        shared = 2_000_000 + 2 * 2_436_000 + 128_000 if scope.startswith("pipeline") else None
        assert totals.pop("ibts-shared-warmup", None) == totals.pop("ibts-warmup-hsp", None) == shared
        assert totals.pop("ibts-warmup-noisy", None) == shared
        assert set(totals.values()) == {SETTINGS[scope.split("/")[0]]}, scope
    assert all(any(v in problem for v in ("ibts-shared-warmup", "ibts-warmup-hsp", "ibts-warmup-noisy"))
               for problem in budget_problems(experiment))


@pytest.mark.parametrize(("change", "message"), [
    (("seeds = [0, 1, 2]", "seeds = [0, 1, 1]"), r"seeds = \[0, 1, 1\] names a seed twice"),
    (("seeds = [0, 1, 2]", "seeds = []"), r"seeds = \[\], expected a list of non-negative integers"),
    (("seeds = [0, 1, 2]", "seeds = [-1]"), r"seeds = \[-1\], expected"),
    (("seeds = [0, 1, 2]", "seeds = 3"), r"seeds = 3, expected"),
    (("[stages.fcp]\n", "[stages.fcp]\nseed = 7\n"),
     r"\[stages.fcp\]: seed = 7, but the setting has seeds = \[...\]: every stage's seed is derived .*1000 \* seed "
     r"\+ 10 for fcp"),
    (("[defaults]\n", "[defaults]\nseed = 7\n"), r"\[defaults\]: seed = 7, but the setting has seeds"),
    (('"persona:neurotic"', '"persona:grumpy"'), r"\[settings.pipeline.evaluate\]: partners: agent spec "
                                                 r"'persona:grumpy': unknown persona 'grumpy'"),
    (('"greedy", "random"', '"greedy", "greedy"'), r"names a partner twice"),
    (('"sp-heldout-3" = 3', '"sp-heldout-1" = 1'), r"sp-heldout-1 is team 1 of the SP pool, which FCP trains "
                                                   r"with \(pool_teams = 3\): not a held-out partner"),
    (("sp = 0,", "sp = 3,"), r"sp is team 3 of the SP pool, which is also a held-out partner"),
    (('"sp-heldout-4" = 4', '"sp-heldout-x" = 4'), r"sp-heldout-x = 4: in a setting with seeds a held-out team is "
                                                   r"named sp-heldout-<team> \(sp-heldout-4\)"),
    (("equal_budgets = true", "equal_budgets = \"yes\""), r"equal_budgets = 'yes', expected true or false"),
    (("env_steps = 3_000_000", "env_steps = 100_000"), r"env_steps = 100,000, but IBTS's distillation alone plays "
                                                       r"192,000 env-steps"),
])
def test_bad_fair_files_are_named(tmp_path, change, message):
    text = FAIR.read_text()
    assert change[0] in text
    with pytest.raises(ExperimentError, match=message):
        parse(text.replace(change[0], change[1], 1), Path("x.toml"), runs=tmp_path)


@pytest.mark.parametrize(("extra", "message"), [
    ("[settings.pipeline.export]\nepisodes = 1\n", r"\[settings.pipeline.export\] is not a stage of the setting's "
                                                   r"methods .* \(a setting with seeds is evaluated by the evaluate"),
    ("[settings.pipeline.pools.extra]\nteams = 2\n", r"'pools' is not for a setting with seeds"),
    ("[settings.pipeline.ablation]\nepisodes = 2\n", r"\[settings.pipeline.ablation\] is not a stage"),
])
def test_what_a_replicated_setting_does_not_take_is_named(tmp_path, extra, message):
    with pytest.raises(ExperimentError, match=message):
        _fair_with(tmp_path, extra)
    unseeded = "name = \"t\"\n[settings.cramped_room]\nmethods = [\"sp\"]\n[settings.cramped_room.evaluate]\n"
    with pytest.raises(ExperimentError, match=r"the evaluate stage is for settings with seeds"):
        parse(unseeded, Path("x.toml"), runs=tmp_path)


def _write(path: Path, payload: dict) -> None:
    path.mkdir(parents=True, exist_ok=True)
    (path / "result.json").write_text(json.dumps(payload))


def _finish(experiment, scope: str, method: str, scores: dict[str, float], wall: float,
            greedy_by_seat: list[list[int]] | None = None, work: list[tuple[float, float]] | None = None) -> None:
    """Fixture results: a replicate's training nodes of one method (env-steps, wall time) and its evaluation.

    `greedy_by_seat`: the games' scores with greedy partners at each of the policy's seats (evaluation.json);
    `work`: the policy's (chain share, idle) there, seat by seat.
    """
    stages = {"sp": ["sp"], "fcp": ["fcp"], "ibts": ["ibts_pool", "predictor", "teacher", "distill"]}[method]
    for node in experiment.nodes.values():
        if node.scope == scope and node.stage in stages:
            done = {"sp": 4_992_000, "ibts_pool": 4_992_000, "fcp": 4_982_400, "teacher": 2_432_000,
                    "distill": 128_000}.get(node.stage)
            _write(node.run_dir, {"env_steps": done, "wall_time_s": wall, "git_commit": "abc"})
    _write(experiment.runs / f"evaluate/{scope}/{method}", {"scores": scores, "git_commit": "abc"})
    if greedy_by_seat is not None:
        games = {"greedy": {"scores_by_seat": {str(seat): list(g) for seat, g in enumerate(greedy_by_seat)}}}
        if work is not None:
            games["greedy"]["work_by_seat"] = {str(seat): {"share": share, "idle": idle}
                                               for seat, (share, idle) in enumerate(work)}
        (experiment.runs / f"evaluate/{scope}/{method}/evaluation.json").write_text(json.dumps({"partners": games}))


def test_the_report_gives_mean_and_standard_error_over_the_finished_seeds(fair, tmp_path, monkeypatch, capsys):
    partners = list(fair.settings["pipeline"].partners)
    rng = np.random.default_rng(0)
    scores = {(method, seed): dict(zip(partners, rng.uniform(0, 200, len(partners)).round(1).tolist(), strict=True))
              for method in ("sp", "fcp", "ibts") for seed in (0, 1, 2)}
    for seed in (0, 1, 2):
        _finish(fair, f"pipeline/seed{seed}", "sp", scores["sp", seed], wall=100.0 * (seed + 1))
    # FCP with greedy: seat 0 above the all-greedy team's 281.0 in the same games, seat 1 below it
    greedy_games = {0: [[290, 300, 310, 290, 300], [100, 90, 80, 100, 90]], 2: [[300, 280, 300, 300, 290], [150] * 5]}
    work = {0: [(0.5, 0.1), (0.0, 0.6)], 2: [(0.3, 0.2), (None, 0.8)]}  # seed 2's seat 1: its team did no chain
    for seed in (0, 2):  # FCP's seed 1 has not finished
        _finish(fair, f"pipeline/seed{seed}", "fcp", scores["fcp", seed], wall=10.0, greedy_by_seat=greedy_games[seed],
                work=work[seed])
    _finish(fair, "pipeline/seed1", "ibts", scores["ibts", 1], wall=36.0)
    summary = collect(fair, fair.settings["pipeline"])
    rows = summary["policies"]
    assert list(rows) == METHODS + OUTSIDE["pipeline"] + VARIANTS + MIXED["pipeline"] + SELFPLAY["pipeline"]
    assert summary["seeds"] == [0, 1, 2] and summary["partners"] == partners
    assert rows["fcp-warmup"]["seeds_finished"] == []  # the variants' rows come after, empty until they finish
    assert rows["sp"]["seeds_finished"] == [0, 1, 2] and rows["fcp"]["seeds_finished"] == [0, 2]
    assert rows["ibts"]["seeds_finished"] == [1] and rows["mep"]["seeds_finished"] == []
    assert set(rows["fcp"]["per_seed"]) == {"0", "2"}  # never padded
    for method, seeds in (("sp", (0, 1, 2)), ("fcp", (0, 2))):
        for partner in partners:
            values = [scores[method, s][partner] for s in seeds]
            cell = rows[method]["partners"][partner]
            assert cell["mean"] == pytest.approx(np.mean(values)) and cell["sem"] == pytest.approx(sem(values))
            assert cell["n"] == len(seeds)
        overall = [np.mean(list(scores[method, s].values())) for s in seeds]
        assert rows[method]["mean_over_partners"]["mean"] == pytest.approx(np.mean(overall))
        assert rows[method]["mean_over_partners"]["sem"] == pytest.approx(sem(overall))
    assert rows["ibts"]["partners"]["greedy"] == {"mean": scores["ibts", 1]["greedy"], "sem": None, "n": 1}
    assert rows["mep"]["partners"]["greedy"] == {"mean": None, "sem": None, "n": 0}
    # budgets: planned, and done (as the fixture's result.json files say)
    assert rows["fcp"]["budget"] == {"pool_per_team": 5_000_000, "stage": 5_000_000}
    assert rows["fcp"]["per_seed"]["2"]["stage_env_steps"] == 4_982_400
    assert rows["ibts"]["per_seed"]["1"]["stage_env_steps"] == 2 * 2_432_000 + 128_000
    assert rows["sp"]["per_seed"]["1"]["stage_env_steps"] is None
    assert rows["sp"]["wall_time_s"]["mean"] == pytest.approx(200.0)  # the SP pool alone
    assert rows["fcp"]["per_seed"]["0"]["wall_time_s"] == pytest.approx(110.0)  # its SP pool and FCP itself
    assert rows["ibts"]["per_seed"]["1"]["wall_time_s"] == pytest.approx(5 * 36.0)  # pool, predictor, 2, distill

    # by seat, and the all-greedy team in the evaluate stage's games (seeds 900-904), played one at a time here
    seats = {seat: [np.mean(greedy_games[s][seat]) for s in (0, 2)] for seat in (0, 1)}
    for seat, values in seats.items():
        cell = rows["fcp"]["by_seat"]["greedy"][str(seat)]
        assert (cell["mean"], cell["sem"], cell["n"]) == (pytest.approx(np.mean(values)), pytest.approx(sem(values)), 2)
    assert rows["sp"]["by_seat"] == {p: {} for p in partners}  # its fixture wrote no evaluation.json
    from agents.match import play_game
    from agents.specs import load_agent

    layout = get_layout("pipeline")
    alone = [play_game(layout, [load_agent("greedy"), load_agent("greedy")], seed=900 + e).score for e in range(5)]
    assert summary["all_greedy"] == {"spec": "greedy", "seeds": [900, 904], "scores": alone, "mean": np.mean(alone)}
    assert summary["all_greedy"]["mean"] == pytest.approx(281.0)

    table = render(summary)
    target = table[table.index("**With greedy cooks"):]
    assert "an all-greedy team's **281.0** in the same games (seeds 900–904)" in target
    assert rows["fcp"]["work_with_greedy"] == {"0": {"share": 0.4, "idle": 0.15}, "1": {"share": 0.0, "idle": 0.7}}
    assert (f"| fcp | **{np.mean(seats[0]):.1f} ± {sem(seats[0]):.1f}** (0.40 · 0.15) | {np.mean(seats[1]):.1f} ± "
            f"{sem(seats[1]):.1f} (0.00 · 0.70) |") in target and "a bystander's is near 0" in target
    assert "| mep |" not in target  # nothing finished: no row
    assert "pairs at the target: the paper's methods 1 of 2." in target  # FCP's two seats; SP is not counted
    fcp = next(line for line in table.splitlines() if line.startswith("| fcp |"))
    mean, error = rows["fcp"]["partners"][partners[0]]["mean"], rows["fcp"]["partners"][partners[0]]["sem"]
    hours = np.mean([100.0 + 10.0, 300.0 + 10.0]) / 3600
    assert fcp.startswith(f"| fcp | 2/3 (partial) | 4,992,000 | 4,982,400 | {hours:.2f} | {mean:.1f} ± {error:.1f} |")
    assert "| mep | 0/3 (partial) | (5,000,000 planned) | (5,000,000 planned) | – | – |" in table
    assert f"| {scores['ibts', 1]['greedy']:.1f} |" in next(line for line in table.splitlines()
                                                             if line.startswith("| ibts |"))
    assert "nothing is padded" in table

    # the figure: a bar per policy with a finished seed in each partner group and the mean, ± s.e., a dot a seed
    from matplotlib.container import BarContainer

    ax = draw(summary).axes[0]
    bars = {c.get_label(): c for c in ax.containers if isinstance(c, BarContainer)}
    assert list(bars) == ["sp", "fcp", "ibts"] and [t.get_text() for t in ax.get_xticklabels()] == [*partners, "mean"]
    cells = [*(rows["fcp"]["partners"][p] for p in partners), rows["fcp"]["mean_over_partners"]]
    assert [bar.get_height() for bar in bars["fcp"].patches] == pytest.approx([c["mean"] for c in cells])
    caps = [segment[:, 1] for segment in bars["fcp"].errorbar.lines[2][0].get_segments()]
    assert [high - low for low, high in caps] == pytest.approx([2 * c["sem"] for c in cells])
    dots = [line for line in ax.lines if line.get_marker() == "."]
    assert sum(len(line.get_ydata()) for line in dots) == (3 + 2 + 1) * (len(partners) + 1)
    assert draw({**summary, "policies": {p: {**r, "seeds_finished": []} for p, r in rows.items()}}) is None

    # the command writes the JSON, the markdown and the figure; --render prints the tables from the JSON alone
    monkeypatch.setenv("IBTS_RUNS_DIR", str(tmp_path))
    out = tmp_path / "results"
    assert report_main(ReportConfig(file=str(FAIR), out=str(out))) == 0
    stored = json.loads((out / "pipeline.json").read_text())
    assert stored == json.loads(json.dumps(summary)) and (out / "pipeline.md").read_text() == render(stored)
    assert (out / "forced_coordination_3.md").exists()
    assert (out / "pipeline.png").read_bytes().startswith(b"\x89PNG")
    assert not (out / "forced_coordination_3.png").exists()  # nothing finished there: no figure
    capsys.readouterr()
    assert report_main(ReportConfig(file=str(FAIR), out=str(out), render=True)) == 0
    assert render(stored) in capsys.readouterr().out

    # --page refills the setting's block between hand-written prose, and names a finished setting without one
    readme = tmp_path / "README.md"
    readme.write_text("# Results\n\n<!-- fair:pipeline -->\nan old table\n<!-- /fair:pipeline -->\n\nProse.\n")
    assert report_main(ReportConfig(file=str(FAIR), out=str(out), render=True, page=str(readme))) == 0
    block = f"<!-- fair:pipeline -->\n{render(stored)}<!-- /fair:pipeline -->"
    assert readme.read_text() == f"# Results\n\n{block}\n\nProse.\n"
    err = capsys.readouterr().err
    assert "refilled fair:pipeline" in err and "forced_coordination_3" not in err  # FC-3: nothing finished
    readme.write_text("Prose only.\n")
    assert report_main(ReportConfig(file=str(FAIR), out=str(out), page=str(readme))) == 0
    assert readme.read_text() == "Prose only.\n"
    assert "no <!-- fair:pipeline --> ... <!-- /fair:pipeline --> block" in capsys.readouterr().err
    assert report_main(ReportConfig(file=str(FAIR), out=str(out), page=str(tmp_path / "missing.md"))) == 2
    assert "--page" in capsys.readouterr().err and not (tmp_path / "missing.md").exists()

    # runs lost (a fresh machine): the seeds the stored JSON holds are carried over, unless --fresh
    import shutil

    shutil.rmtree(fair.runs / "evaluate" / "pipeline" / "seed2")
    readme.write_text("<!-- fair:pipeline -->\nold\n<!-- /fair:pipeline -->\n")
    assert report_main(ReportConfig(file=str(FAIR), out=str(out), page=str(readme))) == 0
    err = capsys.readouterr().err
    assert f"{out / 'pipeline.json'}: 2 finished seed(s) whose runs {fair.runs} lacks are kept as stored (sp seed 2, " \
           "fcp seed 2); --fresh drops them" in err
    kept = json.loads((out / "pipeline.json").read_text())
    for policy in ("sp", "fcp"):
        assert kept["policies"][policy]["per_seed"]["2"] == {**stored["policies"][policy]["per_seed"]["2"],
                                                             "stored": True}
        assert "stored" not in kept["policies"][policy]["per_seed"]["0"]
    assert render(kept) == render(stored) and render(stored) in readme.read_text()
    assert report_main(ReportConfig(file=str(FAIR), out=str(out), fresh=True)) == 0
    assert json.loads((out / "pipeline.json").read_text())["policies"]["sp"]["seeds_finished"] == [0, 1]


TINY = tiny_toml(seeds=(0, 1), partners=("greedy", "hproxy"))


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the trainer's death signal is Linux's")
def test_a_tiny_fair_experiment_runs_two_seeds_on_ray_and_reports_them(tmp_path):
    pytest.importorskip("ray")
    file = tmp_path / "tiny.toml"
    file.write_text(TINY)
    env = {**os.environ, "IBTS_RUNS_DIR": str(tmp_path)}
    env.pop("RAY_ADDRESS", None)
    run = subprocess.run([sys.executable, "-m", "training.experiments.sweep", str(file), "--no-progress", "--cpus",
                          "2"], cwd=ROOT,
                         env=env, capture_output=True, text=True, timeout=900)
    assert run.returncode == 0, run.stderr
    assert "tiny: 8 nodes, 0 done, 8 to run" in run.stderr
    runs = tmp_path / "tiny"
    results = {p.parent.relative_to(runs).as_posix(): json.loads(p.read_text()) for p in runs.rglob("result.json")}
    assert set(results) == {f"{stage}/forced_coordination/seed{k}" for stage in ("sp", "fcp") for k in (0, 1)} | {
        f"evaluate/forced_coordination/seed{k}/{policy}" for k in (0, 1) for policy in ("sp", "fcp")}
    for k in (0, 1):
        sp, fcp = results[f"sp/forced_coordination/seed{k}"], results[f"fcp/forced_coordination/seed{k}"]
        assert (sp["config"]["seed"], fcp["config"]["seed"], sp["replicate"]) == (1000 * k, 1000 * k + 10, k)
        assert fcp["env_steps"] == fcp["budget_env_steps"] == 900  # 9 slots x 1 game x 50 steps, twice
        evaluation = json.loads((runs / f"evaluate/forced_coordination/seed{k}/fcp/evaluation.json").read_text())
        assert set(evaluation["partners"]) == {"sp-heldout-3", "greedy", "hproxy"} and evaluation["games"] == 6
        assert evaluation["partners"]["sp-heldout-3"]["spec"].startswith(str(runs / "evaluate"))
        assert results[f"evaluate/forced_coordination/seed{k}/fcp"]["scores"] == {
            name: partner["mean"] for name, partner in evaluation["partners"].items()}
    # two replicates, two different pools: their first updates' metrics differ
    rows = [(runs / f"sp/forced_coordination/seed{k}/metrics.csv").read_text().splitlines()[1] for k in (0, 1)]
    assert rows[0] != rows[1]
    out = tmp_path / "report"
    report = subprocess.run([sys.executable, "-m", "training.evaluation.fair_report", str(file), "--out", str(out)],
                            cwd=ROOT,
                            env=env, capture_output=True, text=True, timeout=600)
    assert report.returncode == 0, report.stderr
    summary = json.loads((out / "forced_coordination.json").read_text())
    assert summary["partners"] == ["sp-heldout-3", "greedy", "hproxy"]
    assert {p: r["seeds_finished"] for p, r in summary["policies"].items()} == {"sp": [0, 1], "fcp": [0, 1]}
    greedy = [results[f"evaluate/forced_coordination/seed{k}/fcp"]["scores"]["greedy"] for k in (0, 1)]
    assert summary["policies"]["fcp"]["partners"]["greedy"]["mean"] == pytest.approx(np.mean(greedy))
    assert "| fcp | 2/2 | 800 | 900 |" in (out / "forced_coordination.md").read_text()
