"""The method registry: one `Method` record per training method, and the tables the graph reads from them.

Every place that names methods reads this registry: the experiments graph (`training.experiments.wiring`: which nodes a
method adds), the variants, the sweep's fair report (pools, budgets, colours), the exports and evaluations,
the held-out and paper evaluations, and the diagnostics. A method is one module of this package, holding its
record (`METHOD`) and the wiring of its stages, and one line of `REGISTRY` below. A record names:
* its own stages, in the order they run (`Method.stages`), each a `training.experiments.stages.Stage` with its seed
  offset;
* its best-response stages (what equal budgets compare and what a named variant may give flags to);
* the pool stage it trains, or trains against, and the method whose pool it reads (`needs`);
* how its nodes are wired (`pools`, `best_response` or `policies`, functions of a
  `training.experiments.wiring.Builder`);
* what its policy is (`exports`: a team's per-seat actors, one actor, or a distilled bundle), the
  `agents.specs` loader that plays it, and its label and colour in tables and figures.

`register` adds a record at run time too (a test's toy method does).
"""

from __future__ import annotations

from training.experiments.methods.base import Method, Policy
from training.experiments.stages import COMMON_STAGES, GENERAL_SWEEP_KEYS, REPLICATE_STRIDE, ExperimentError, Stage

METHODS: dict[str, Method] = {}
"""Every registered method by name, in registry order (the order of a setting's nodes and of report rows)."""
STAGES: dict[str, Stage] = dict(COMMON_STAGES)
"""Every stage by name: the shared ones and each registered method's own."""


def register(method: Method) -> None:
    """Add a method and its stages to the registry; a name already taken (method or stage) is refused."""
    if method.name in METHODS:
        raise ValueError(f"method {method.name!r} is registered already")
    taken = sorted(set(method.stages) & set(STAGES))
    if taken:
        raise ValueError(f"method {method.name!r}: stage(s) {taken} belong to another method or to every method")
    if method.needs is not None and method.needs not in METHODS:
        raise ValueError(f"method {method.name!r} needs {method.needs!r}, which is not registered (register it first)")
    METHODS[method.name] = method
    STAGES.update(method.stages)


def unregister(name: str) -> None:
    """Remove a method and its stages (the inverse of `register`, for tests)."""
    method = METHODS.pop(name)
    for stage in method.stages:
        del STAGES[stage]


def method_of_stage(stage: str) -> Method | None:
    """The method whose own stage `stage` is (None for a shared stage)."""
    return next((m for m in METHODS.values() if stage in m.stages), None)


def sweep_keys() -> set[str]:
    """Keys of a stage table that the sweep reads itself, never trainer flags (`Stage.sweep_keys`)."""
    return GENERAL_SWEEP_KEYS | {key for stage in STAGES.values() for key in stage.sweep_keys}


def stages_with_key(key: str) -> set[str]:
    """The stages for which a sweep key other than cpus, gpus and after means something."""
    return {name for name, stage in STAGES.items() if key in stage.sweep_keys}


def derived_seed(replicate: int, stage: str, seat: int = 0) -> int:
    """The seed of a stage of a replicate (docs/experiments.md): distinct across stages, seats and replicates.

    Examples:
        >>> derived_seed(0, "sp"), derived_seed(1, "sp"), derived_seed(2, "teacher", seat=1), derived_seed(1, "distill")
        (0, 1000, 2202, 1220)
    """
    offset = STAGES[stage].seed_offset
    if offset is None:
        raise ExperimentError(f"stage {stage!r} takes no derived seed (it runs in settings without seeds only)")
    return REPLICATE_STRIDE * replicate + offset + seat


def paper_methods() -> tuple[str, ...]:
    """The methods the paper's figures compare (SP, FCP, MEP, GAMMA, IBTS), in registry order."""
    return tuple(name for name, method in METHODS.items() if method.in_paper)


from training.experiments.methods import fcp, gamma, hsp, ibts, mep, ppo_bc, sp  # noqa: E402 (each module's record needs the types)

REGISTRY: tuple[Method, ...] = (sp.METHOD, fcp.METHOD, mep.METHOD, gamma.METHOD, ibts.METHOD, ppo_bc.METHOD,
                                hsp.METHOD)
"""The shipped methods, in the order a setting builds their nodes and a report lists them."""
for _method in REGISTRY:
    register(_method)

__all__ = ["METHODS", "REGISTRY", "STAGES", "Method", "Policy", "derived_seed", "method_of_stage", "paper_methods",
           "register", "sweep_keys", "stages_with_key", "unregister"]
