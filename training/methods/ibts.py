"""IBTS: an influence-shaped pool, its trajectory predictor, one steering teacher per seat, one distilled student.

The paper's pipeline as the graph wires it (the trainers are `training.mappo --influence-lambda`,
`training.predictor`, `training.best_response --predictor --seat i` and `training.distill`):
* `ibts_pool/<s>`: MAPPO with the influence reward and the diversity term;
* `predictor/<s>`: the trajectory predictor on the pool's self-play, with the teams' quality S(m);
* `teacher/<s>/seat<i>`: a best response at seat i steered by the predictor (r_env + alpha * r_steer);
* `distill/<s>`: the one student pi(a | o, c) of the teachers, with the predictor: the deployable bundle.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

from overcooked.rules import RulesConfig
from training.methods.base import Method
from training.stages import BEST_RESPONSE_WIRED, POOL_WIRED, ExperimentError, Stage, distill_env_steps, stage_default

if TYPE_CHECKING:
    from training.nodes import Node
    from training.variants import Variant
    from training.wiring import Builder, Scope


def pools(builder: Builder, scope: Scope, table: dict[str, Any], budget: int | None) -> None:
    """The pool `ibts_pool/<s>` and its predictor `predictor/<s>`."""
    builder.stage(scope, "ibts_pool", table, budget, wiring={}, deps=[])
    builder.stage(scope, "predictor", table, budget, deps=[f"ibts_pool/{scope.id}"],
                  wiring={"pool_run": builder.run_of(scope, "ibts_pool"), "out": builder.run_of(scope, "predictor")})


def best_response(builder: Builder, scope: Scope, table: dict[str, Any], budget: int | None,
                  variant: Variant | None) -> Node:
    """One steering teacher per seat (on the pool and predictor) -> the distilled student bundle.

    IBTS's best-response stage is its teachers and the distillation's rollouts together: a teacher whose
    `total_env_steps` the file does not set gets an equal share of the setting's `env_steps` less those
    rollouts (the first seats one env-step more where it does not divide).
    """
    name, s = scope.setting, scope.id
    teacher_table, distill_table = table.get("teacher", {}), table.get("distill", {})
    flags, _ = builder.resolve(scope, "teacher", teacher_table, budget, f"[settings.{name}.teacher]", variant)
    distill_flags, _ = builder.resolve(scope, "distill", distill_table, budget, f"[settings.{name}.distill]",
                                       variant)
    teacher, distill_stage = METHOD.stages["teacher"], METHOD.stages["distill"]
    games = stage_default(teacher, flags, "pool_teams") * stage_default(teacher, flags, "games_per_slot")
    episodes = stage_default(distill_stage, distill_flags, "episodes")
    rollouts = distill_env_steps([games] * scope.n_agents, episodes, RulesConfig().horizon)
    shares: list[dict[str, Any]] = [{} for _ in range(scope.n_agents)]
    if budget is not None and not builder.sets("teacher", teacher_table, "total_env_steps", variant):
        if rollouts >= budget:
            raise ExperimentError(f"{builder.file}: [settings.{name}]: env_steps = {budget:,}, but IBTS's "
                                  f"distillation alone plays {rollouts:,} env-steps (give the teachers "
                                  "total_env_steps, or fewer distill episodes)")
        share, extra = divmod(budget - rollouts, scope.n_agents)
        shares = [{"total_env_steps": share + (seat < extra)} for seat in range(scope.n_agents)]
    teachers = []
    for seat in range(scope.n_agents):
        teachers.append(builder.stage(scope, "teacher", table, budget, suffix=f"seat{seat}", variant=variant,
                                      deps=[f"ibts_pool/{s}", f"predictor/{s}"],
                                      wiring={"pool_run": builder.run_of(scope, "ibts_pool"), "method": "mep",
                                              "seat": seat, "predictor": builder.run_of(scope, "predictor")},
                                      flags_extra={"seed": int(flags.get("seed", 0)) + seat, **shares[seat]}))
    distill = "/".join(["distill", s, *([variant.name] if variant else [])])
    bundle = builder.runs / distill / "bundle"
    # the bundle's card is what the zoo ships (its export copies it): it names the node that rebuilds the
    # zoo's copy; a replicate's bundle stays in its run folder, and its own node rebuilds it
    rebuilt_by = distill if scope.replicate is not None else f"export/{name}/ibts"
    node = builder.stage(scope, "distill", table, budget, deps=[t.id for t in teachers], variant=variant,
                         wiring={"teacher": [str(t.run_dir) for t in teachers], "out": str(bundle),
                                 "command": f"{builder.sweep_command} --only {rebuilt_by}"})
    builder.nodes[-1] = node = dataclasses.replace(node, budget_env_steps=rollouts)
    return node


METHOD = Method(
    name="ibts", label="IBTS", colour="#d62728", pool="ibts_pool", best_response=("teacher", "distill"),
    pools=pools, wire=best_response, exports="bundle", loader="ibts",
    stages={"ibts_pool": Stage("training.mappo", "MappoConfig", POOL_WIRED, "done.json", budget=True, gpu=True,
                               seed_offset=200, sweep_keys=frozenset({"preset"})),
            "predictor": Stage("training.predictor", "PredictorConfig", frozenset({"pool_run", "out"}),
                               "predictor.json", seed_offset=210),
            "teacher": Stage("training.best_response", "BestResponseConfig", BEST_RESPONSE_WIRED, "done.json",
                             budget=True, seed_offset=201),
            "distill": Stage("training.distill", "DistillConfig", frozenset({"teacher", "out", "command"}), None,
                             seed_offset=220)})
