"""IBTS's shared warm-up: one seat-agnostic learner with random partners, from which every teacher starts."""

import json
import tarfile
from pathlib import Path

import pytest
import torch
import tyro

from training.algorithms.best_response import BestResponseConfig, shown_run
from training.algorithms.loop import CHECKPOINT_FILE
from training.experiments import archive as archives
from training.experiments.budgets import budget_problems, method_budgets
from training.experiments.experiment import ExperimentError, load, parse, select
from training.experiments.methods import derived_seed

ROOT = Path(__file__).resolve().parents[2]
FAIR = ROOT / "experiments" / "fair.toml"
SMOKE = ROOT / "experiments" / "smoke.toml"
SMOKE_WARMUP = """
[stages.teacher_warmup]
warmup_env_steps = 600
"""
"""experiments/smoke.toml's IBTS with a shared warm-up of two updates (its teachers' 3 slots x 2 games x 50 steps)."""


def parsed(node) -> BestResponseConfig:
    return tyro.cli(BestResponseConfig, args=list(node.argv))


@pytest.fixture
def fair(tmp_path):
    return load(FAIR, runs=tmp_path)


def test_the_variant_warms_up_once_and_every_teacher_starts_from_it(fair):
    for seed in (0, 1, 2):
        scope = f"pipeline/seed{seed}"
        warmup = fair.nodes[f"teacher_warmup/{scope}/ibts-shared-warmup"]
        config = parsed(warmup)
        # random partners for all of its env-steps, at no fixed seat and with no predictor, in the teachers' shape
        assert (config.total_env_steps, config.warmup_env_steps, config.seat, config.predictor) == (
            2_000_000, 2_000_000, -1, "")
        assert (config.pool_teams, config.games_per_slot, config.method) == (5, 8, "mep")
        assert config.seed == derived_seed(seed, "teacher_warmup") and warmup.deps == (f"ibts_pool/{scope}",)
        for seat in (0, 1):
            teacher = fair.nodes[f"teacher/{scope}/ibts-shared-warmup/seat{seat}"]
            own = parsed(teacher)
            assert own.init_from == str(warmup.run_dir) and warmup.id in teacher.deps
            assert "init_from" not in teacher.flags  # a path, wired as pool_run is: archives move between roots
            assert (own.total_env_steps, own.steer_alpha, own.warmup_env_steps) == (1_436_000, 0.05, 0)
            assert own.seed == derived_seed(seed, "teacher", seat)  # the same teachers' seeds as IBTS's own
        budget = method_budgets(fair)[scope]["ibts-shared-warmup"]
        assert budget.total == 5_000_000 == 2_000_000 + 2 * 1_436_000 + 128_000
    shared = ("ibts-shared-warmup", "ibts-warmup-hsp", "ibts-warmup-noisy")  # the same warm-up, then more partners
    assert not any(n.stage == "teacher_warmup" and n.variant not in shared for n in fair.nodes.values())
    assert not any(n.startswith("teacher_warmup/forced_coordination_3") for n in fair.nodes)  # pipeline only
    assert budget_problems(fair) == []


def test_a_warmup_takes_the_teachers_learner_unless_it_sets_its_own(tmp_path):
    text = SMOKE.read_text() + SMOKE_WARMUP
    smoke = parse(text, SMOKE, runs=tmp_path)
    warmup, teacher = (parsed(smoke.nodes[n]) for n in ("teacher_warmup/forced_coordination",
                                                          "teacher/forced_coordination/seat0"))
    same = ("hidden", "rollout_steps", "minibatch", "epochs", "pool_teams", "games_per_slot")
    assert [getattr(warmup, k) for k in same] == [getattr(teacher, k) for k in same] == [16, 50, 100, 2, 3, 2]
    assert teacher.init_from == str(smoke.nodes["teacher_warmup/forced_coordination"].run_dir)
    own = parse(text + "hidden = 32\n", SMOKE, runs=tmp_path)
    assert parsed(own.nodes["teacher_warmup/forced_coordination"]).hidden == 32


@pytest.mark.parametrize(("extra", "message"), [
    ("[stages.teacher_warmup]\nwarmup_env_steps = 600\ntotal_env_steps = 900\n",
     r"\[settings.forced_coordination.teacher_warmup\]: total_env_steps is not for the shared warm-up: its "
     r"env-steps are its warmup_env_steps"),
    ("[stages.teacher_warmup]\nwarmup_env_steps = 600\ninit_from = \"x\"\n", r"'init_from' is set by the graph"),
    ("[stages.teacher_warmup]\nwarmup_env_step = 600\n", r"unknown flag 'warmup_env_step'"),
])
def test_a_bad_warmup_table_is_named(tmp_path, extra, message):
    with pytest.raises(ExperimentError, match=message):
        parse(SMOKE.read_text() + extra, SMOKE, runs=tmp_path)


def test_a_warmup_that_leaves_the_teachers_nothing_is_refused(tmp_path):
    text = FAIR.read_text().replace("ibts-shared-warmup = { teacher_warmup = { warmup_env_steps = 2_000_000 } }",
                                    "ibts-shared-warmup = { teacher_warmup = { warmup_env_steps = 4_872_000 } }")
    with pytest.raises(ExperimentError, match=r"env_steps = 5,000,000, but IBTS's distillation and the shared "
                                              r"warm-up play 5,000,000 env-steps"):
        parse(text, FAIR, runs=tmp_path)


def test_an_archived_warmup_keeps_the_critics_its_teachers_copy(fair, tmp_path):
    """A run a dependent starts from keeps its critics in its archive; other runs keep their actors only."""
    warmup = fair.nodes["teacher_warmup/pipeline/seed0/ibts-shared-warmup"]
    pool = fair.nodes["ibts_pool/pipeline/seed0"]
    assert archives.started_from(fair, warmup) and not archives.started_from(fair, pool)
    payload = {"actors": {"weights.0": torch.ones(1, 2, 3)}, "critics": {"weights.0": torch.full((1, 4, 1), 2.0)},
               "optimizer": {"state": {}}, "counters": {"update": 3}}
    warmup.run_dir.mkdir(parents=True)
    torch.save(payload, warmup.run_dir / CHECKPOINT_FILE)
    (warmup.run_dir / "result.json").write_text(json.dumps({"config": warmup.flags}))
    packed = archives.pack(fair, tmp_path / "archive", warmup, "abc")
    assert packed is not None
    with tarfile.open(packed, "r:xz") as tar:
        handle = tar.extractfile(CHECKPOINT_FILE)
        assert handle is not None
        kept = torch.load(handle, weights_only=False)
    assert set(kept) == {"actors", "critics", "counters", "actors_only"}
    assert torch.equal(kept["critics"]["weights.0"], payload["critics"]["weights.0"])


def test_the_smoke_ibts_trains_its_teachers_from_one_warmup(tmp_path):
    """experiments/smoke.toml's IBTS with a shared warm-up, each node run as the sweep's Ray task runs it."""
    from training.experiments.sweep import run_node

    smoke = parse(SMOKE.read_text() + SMOKE_WARMUP, SMOKE, runs=tmp_path)
    chosen = select(smoke, ["distill/forced_coordination"])
    assert [n.id for n in chosen] == ["ibts_pool/forced_coordination", "predictor/forced_coordination",
                                      "teacher_warmup/forced_coordination", "teacher/forced_coordination/seat0",
                                      "teacher/forced_coordination/seat1", "distill/forced_coordination"]
    for node in chosen:
        run_node(node, str(ROOT), False)
    warm = torch.load(chosen[2].run_dir / CHECKPOINT_FILE, weights_only=False)
    metrics = (chosen[2].run_dir / "metrics.csv").read_text().splitlines()
    assert len(metrics) == 1 + 2 and metrics[-1].split(",")[1] == "600"  # two updates, all of them warm-up
    for teacher in chosen[3:5]:
        config = json.loads((teacher.run_dir / "config.json").read_text())["config"]
        assert config["init_from"] == str(chosen[2].run_dir) and config["predictor"]
        first = torch.load(teacher.run_dir / CHECKPOINT_FILE, weights_only=False)["actors"]["weights.0"]
        source = warm["actors"]["weights.0"]
        # the teacher's first layer is the warm-up's plus its c_t inputs: two updates moved it a little from
        # the warm-up's weights (a fresh network would be uncorrelated with them)
        assert first.shape[1] > source.shape[1] and first.shape[2] == source.shape[2]
        own = first[:, :source.shape[1]].flatten()
        assert torch.nn.functional.cosine_similarity(own, source.flatten(), dim=0) > 0.9
    bundle = chosen[-1].run_dir / "bundle"
    meta = json.loads((bundle / "meta.json").read_text())  # the card says how the recipe departs from the paper's
    said = f"started from a warm-up of 600 env-steps with uniformly random partners (`{shown_run(chosen[2].run_dir)}`)"
    assert meta["outside_the_paper"] == [said]
    assert f"Outside the paper: {said}" in (bundle / "README.md").read_text()
