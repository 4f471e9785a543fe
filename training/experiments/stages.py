"""The stages of an experiment's graph: what each runs, which flags it takes, and what it derives.

A stage is one kind of node (`training.experiments.experiment`): the module it runs, the config dataclass its flags
must be fields of, the fields the graph wires itself, and the file that says it finished. Each method's
own stages are part of its record in `training.experiments.methods`; the stages here are the ones every method shares
(extra pools, exports, evaluations). In a setting with seeds, every stage's seed is derived from the
replicate's (`training.experiments.methods.derived_seed`), and IBTS's teachers share the best-response budget with the
distillation's rollouts (`distill_env_steps`).

A `Stage` names its config class by module and class name and imports it only when a flag is checked, so
reading the graph imports no trainer.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import re
import typing
from dataclasses import dataclass
from typing import Any

HELDOUT_PARTNER = "sp-heldout-"
"""Exported policies whose name starts so are the held-out partners of `training.evaluation.heldout`, not evaluated."""


class ExperimentError(ValueError):
    """The experiments file is wrong; the message names the file, the place and the problem."""


@dataclass(frozen=True)
class Stage:
    """One kind of node: the module it runs and what its flags may name."""

    module: str
    config: str
    """The name of the module's config dataclass: a flag in the file must be one of its scalar fields."""
    wired: frozenset[str]
    """Fields the graph sets (run directories, pools, seats): not flags of the file."""
    marker: str | None
    """A file in the run directory whose presence says the stage finished; None: only result.json does."""
    budget: bool = False
    """Takes the setting's `env_steps` as `total_env_steps` unless the file sets it."""
    gpu: bool = False
    """Can train on a GPU (`--device cuda`) when the cluster has one."""
    seed_offset: int | None = None
    """A replicate's seed of this stage is REPLICATE_STRIDE * its seed + this (+ the seat, for a teacher); None:
    the stage takes no derived seed (it runs in settings without seeds only)."""
    sweep_keys: frozenset[str] = frozenset()
    """Keys of its tables, beside the sweep's own (`SWEEP_KEYS`), that the sweep reads: `preset`, `exports`, ..."""

    @property
    def options(self) -> type:
        """The config dataclass itself (imported on first use)."""
        return _config_class(self.module, self.config)


@functools.cache
def _config_class(module: str, name: str) -> type:
    return getattr(importlib.import_module(module), name)


POOL_WIRED = frozenset({"layout", "run_dir", "progress", "device"})
"""What the graph sets of a population trainer (`training.algorithms.mappo`)."""
BEST_RESPONSE_WIRED = frozenset({"pool_run", "method", "run_dir", "progress", "seat", "predictor", "gamma_vae",
                                 "init_from"})
"""What the graph sets of a best response (`training.algorithms.best_response`)."""
_HELDOUT = frozenset({"layout", "methods", "partners", "zoo"})
COMMON_STAGES: dict[str, Stage] = {
    "pool": Stage("training.algorithms.mappo", "MappoConfig", POOL_WIRED, "done.json", budget=True, gpu=True,
                  sweep_keys=frozenset({"preset"})),
    "ablation": Stage("training.evaluation.ablation", "AblationConfig", frozenset({"run", "out"}), "ablation.json",
                      sweep_keys=frozenset({"runs"})),
    "export": Stage("training.algorithms.export", "ExportConfig", frozenset({"run", "seat_run", "out", "method", "team",
                                                                             "command"}), None),
    "heldout": Stage("training.evaluation.heldout", "HeldoutConfig", _HELDOUT, None),
    "heldout_hproxy": Stage("training.evaluation.heldout", "HeldoutConfig", _HELDOUT, None),
    "evaluate": Stage("training.evaluation.fair_eval", "EvaluationConfig", frozenset(
        {"layout", "policy", "method", "team", "pool_run", "heldout_team", "partner", "out"}), "evaluation.json",
        seed_offset=900, sweep_keys=frozenset({"partners"})),
}
"""The stages every method shares; each method's own are in its `training.experiments.methods` record."""
EVALUATION_STAGES = ("export", "heldout", "heldout_hproxy", "ablation", "evaluate")
PER_SEAT = frozenset({"per_seat"})
"""A best-response stage's `per_seat = [{...}, ...]`: one run per seat, each with these flags over the stage's
(`own_seat_only = true` in an entry trains that run at its seat only); the export puts them into one policy."""
GENERAL_SWEEP_KEYS = {"cpus", "gpus", "after"}
"""Keys of any stage's table that the sweep reads itself (resources, ordering); a stage's `sweep_keys` add more."""
SETTING_KEYS = {"layout", "env_steps", "methods", "human_proxy", "pools", "seeds", "variants", "partner_pool"}
TOP_KEYS = {"name", "description", "zoo", "defaults", "stages", "settings", "equal_budgets", "variants", "archive"}
NAME = re.compile(r"^[A-Za-z0-9_.+-]+$")
"""What the names of experiments, settings, pools, policies and variants may hold (they become paths)."""
REPLICATE_STRIDE = 1000
PARTNERS = ("greedy", "random", "hproxy")
"""The evaluate stage's partners when the file names none (beside the SP teams exported as sp-heldout-*)."""
HUMAN_PROXY = "hproxy"
"""The partner standing for the shipped human proxy of the layout (agents/zoo/<layout>/hproxy), where it exists."""


def table_of(where: str, value: Any) -> dict[str, Any]:
    """A table of the file, or an error naming where a table was expected."""
    if not isinstance(value, dict):
        raise ExperimentError(f"{where}: expected a table, got {value!r}")
    return value


def distill_env_steps(teacher_games: list[int], episodes: int, horizon: int) -> int:
    """The env-steps `training.algorithms.distill` plays: `episodes` whole-horizon rounds of every teacher's games.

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
