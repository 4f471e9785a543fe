"""The stages of an experiment's graph: what each runs, which flags it takes, and what it derives.

A stage is one kind of node (`training.experiment`): the module it runs, the config dataclass its flags
must be fields of, the fields the graph wires itself, and the file that says it finished. Each method is
a fixed chain of stages (`METHODS`). In a setting with seeds, every stage's seed is derived from the
replicate's (`derived_seed`), and IBTS's teachers share the best-response budget with the distillation's
rollouts (`distill_env_steps`).
"""

from __future__ import annotations

import dataclasses
import functools
import re
import typing
from dataclasses import dataclass
from typing import Any

from training.ablation import AblationConfig
from training.best_response import BestResponseConfig
from training.distill import DistillConfig
from training.export import ExportConfig
from training.fair_eval import EvaluationConfig
from training.gamma import GammaConfig
from training.heldout import HeldoutConfig
from training.mappo import MappoConfig
from training.predictor import PredictorConfig

HELDOUT_PARTNER = "sp-heldout-"
"""Exported policies whose name starts so are the held-out partners of `training.heldout`, not evaluated."""


class ExperimentError(ValueError):
    """The experiments file is wrong; the message names the file, the place and the problem."""


@dataclass(frozen=True)
class Stage:
    """One kind of node: the module it runs and what its flags may name."""

    module: str
    options: type
    """The module's config dataclass: a flag in the file must be one of its scalar fields."""
    wired: frozenset[str]
    """Fields the graph sets (run directories, pools, seats): not flags of the file."""
    marker: str | None
    """A file in the run directory whose presence says the stage finished; None: only result.json does."""
    budget: bool = False
    """Takes the setting's `env_steps` as `total_env_steps` unless the file sets it."""
    gpu: bool = False
    """Can train on a GPU (`--device cuda`) when the cluster has one."""


_POOL = frozenset({"layout", "run_dir", "progress", "device"})
_BR = frozenset({"pool_run", "method", "run_dir", "progress", "seat", "predictor", "gamma_vae"})
STAGES: dict[str, Stage] = {
    "sp": Stage("training.mappo", MappoConfig, _POOL, "done.json", budget=True, gpu=True),
    "fcp": Stage("training.best_response", BestResponseConfig, _BR, "done.json", budget=True),
    "mep_pool": Stage("training.mappo", MappoConfig, _POOL, "done.json", budget=True, gpu=True),
    "mep": Stage("training.best_response", BestResponseConfig, _BR, "done.json", budget=True),
    "gamma_vae": Stage("training.gamma", GammaConfig, frozenset({"pool_run", "out"}), "vae.json"),
    "gamma": Stage("training.best_response", BestResponseConfig, _BR, "done.json", budget=True),
    "ibts_pool": Stage("training.mappo", MappoConfig, _POOL, "done.json", budget=True, gpu=True),
    "predictor": Stage("training.predictor", PredictorConfig, frozenset({"pool_run", "out"}), "predictor.json"),
    "teacher": Stage("training.best_response", BestResponseConfig, _BR, "done.json", budget=True),
    "distill": Stage("training.distill", DistillConfig, frozenset({"teacher", "out", "command"}), None),
    "ppo_bc": Stage("training.best_response", BestResponseConfig, _BR, "done.json", budget=True),
    "pool": Stage("training.mappo", MappoConfig, _POOL, "done.json", budget=True, gpu=True),
    "ablation": Stage("training.ablation", AblationConfig, frozenset({"run", "out"}), "ablation.json"),
    "export": Stage("training.export", ExportConfig, frozenset({"run", "out", "method", "team", "command"}), None),
    "heldout": Stage("training.heldout", HeldoutConfig, frozenset({"layout", "methods", "partners", "zoo"}), None),
    "heldout_hproxy": Stage("training.heldout", HeldoutConfig, frozenset({"layout", "methods", "partners", "zoo"}),
                            None),
    "evaluate": Stage("training.fair_eval", EvaluationConfig, frozenset(
        {"layout", "policy", "method", "team", "pool_run", "heldout_team", "partner", "out"}), "evaluation.json"),
}
METHODS: dict[str, tuple[str, ...]] = {
    "sp": ("sp",), "fcp": ("fcp",), "mep": ("mep_pool", "mep"), "gamma": ("gamma_vae", "gamma"),
    "ibts": ("ibts_pool", "predictor", "teacher", "distill"), "ppo_bc": ("ppo_bc",)}
"""Each method's training stages, in order."""
NEEDS = {"fcp": "sp", "gamma": "mep"}
"""Methods whose stages read another method's pool."""
BEST_RESPONSE_STAGES: dict[str, tuple[str, ...]] = {
    "sp": (), "fcp": ("fcp",), "mep": ("mep",), "gamma": ("gamma",), "ibts": ("teacher", "distill"),
    "ppo_bc": ("ppo_bc",)}
"""Each method's best-response stage: what equal budgets compare, and what a named variant may give flags to (its
other stages are pools, shared with the method)."""
SWEEP_KEYS = {"cpus", "gpus", "after", "preset", "exports", "partner", "runs", "partners"}
"""Keys of a stage table that the sweep reads itself (resources, ordering, inputs), never trainer flags."""
ONLY_FOR = {"preset": {"sp", "mep_pool", "ibts_pool", "pool"}, "exports": {"sp"}, "partner": {"ppo_bc"},
             "runs": {"ablation"}, "partners": {"evaluate"}}
"""Sweep keys that mean something for some stages only."""
SETTING_KEYS = {"layout", "env_steps", "methods", "human_proxy", "pools", "seeds", "variants"}
TOP_KEYS = {"name", "description", "zoo", "defaults", "stages", "settings", "equal_budgets", "variants", "archive"}
NAME = re.compile(r"^[A-Za-z0-9_.+-]+$")
"""What the names of experiments, settings, pools, policies and variants may hold (they become paths)."""
REPLICATE_STRIDE = 1000
SEED_OFFSETS = {"sp": 0, "fcp": 10, "ppo_bc": 20, "mep_pool": 100, "mep": 110, "gamma_vae": 120, "gamma": 130,
                "ibts_pool": 200, "teacher": 201, "predictor": 210, "distill": 220, "evaluate": 900}
"""A replicate's seed of each stage is REPLICATE_STRIDE * its seed + this (+ the seat, for a teacher): replicate 0
keeps the study's pool seeds (SP 0, MEP 100, IBTS 200, teachers 201 + seat)."""
PARTNERS = ("greedy", "random", "hproxy")
"""The evaluate stage's partners when the file names none (beside the SP teams exported as sp-heldout-*)."""
HUMAN_PROXY = "hproxy"
"""The partner standing for the shipped human proxy of the layout (agents/zoo/<layout>/hproxy), where it exists."""


def derived_seed(replicate: int, stage: str, seat: int = 0) -> int:
    """The seed of a stage of a replicate (docs/experiments.md): distinct across stages, seats and replicates.

    Examples:
        >>> derived_seed(0, "sp"), derived_seed(1, "sp"), derived_seed(2, "teacher", seat=1), derived_seed(1, "distill")
        (0, 1000, 2202, 1220)
    """
    return REPLICATE_STRIDE * replicate + SEED_OFFSETS[stage] + seat


def distill_env_steps(teacher_games: list[int], episodes: int, horizon: int) -> int:
    """The env-steps `training.distill` plays: `episodes` whole-horizon rounds of every teacher's games.

    A teacher's games are its pool slots times `games_per_slot` (`demonstrations` rolls each teacher out
    in an env of that many games); the bundle's meta.json counts the same steps as `distillation.samples`.

    Examples:
        >>> distill_env_steps([5 * 8, 5 * 8], episodes=4, horizon=400)  # 2 teachers, the study recipe
        128000
    """
    return episodes * horizon * sum(teacher_games)


def to_flags(values: dict[str, Any]) -> list[str]:
    """The tyro command-line flags of config fields.

    Examples:
        >>> to_flags({"total_env_steps": 5_000_000, "progress": False, "mep_lambda": 0.01, "teacher": ["a", "b"]})
        ['--total-env-steps', '5000000', '--no-progress', '--mep-lambda', '0.01', '--teacher', 'a', '--teacher', 'b']
    """
    argv: list[str] = []
    for key, value in values.items():
        flag = "--" + key.replace("_", "-")
        if isinstance(value, bool):
            argv.append(flag if value else "--no-" + key.replace("_", "-"))
        elif isinstance(value, list | tuple):
            for item in value:
                argv += [flag, str(item)]
        else:
            argv += [flag, str(value)]
    return argv


_hints = functools.cache(typing.get_type_hints)


def check_flag(where: str, stage: Stage, key: str, value: Any) -> None:
    """Refuse a flag that the stage's module does not take, or a value of the wrong type."""
    hints = _hints(stage.options)
    fields = {f.name for f in dataclasses.fields(stage.options)}
    if key in stage.wired:
        raise ExperimentError(f"{where}: {key!r} is set by the graph (run directories, pools, seats), not the file")
    if key not in fields:
        known = ", ".join(sorted(fields - stage.wired))
        raise ExperimentError(f"{where}: unknown flag {key!r} for {stage.module} (it takes: {known})")
    hint = hints[key]
    if typing.get_origin(hint) is typing.Literal:
        if value not in typing.get_args(hint):
            raise ExperimentError(f"{where}: {key} = {value!r}, expected one of {list(typing.get_args(hint))}")
        return
    ok = {bool: isinstance(value, bool), int: isinstance(value, int) and not isinstance(value, bool),
          float: isinstance(value, int | float) and not isinstance(value, bool), str: isinstance(value, str)}
    if hint not in ok:
        raise ExperimentError(f"{where}: {key!r} is not a scalar flag; the graph sets it")
    if not ok[hint]:
        raise ExperimentError(f"{where}: {key} = {value!r} is not a {hint.__name__}")


def stage_default(stage: Stage, flags: dict[str, Any], key: str) -> Any:
    """A flag's resolved value, or its trainer's default."""
    if key in flags:
        return flags[key]
    default = {f.name: f.default for f in dataclasses.fields(stage.options)}[key]
    if default is dataclasses.MISSING:
        raise KeyError(key)
    return default
