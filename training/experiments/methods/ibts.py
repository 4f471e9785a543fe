"""IBTS: an influence-shaped pool, its trajectory predictor, one steering teacher per seat, one distilled student.

The paper's pipeline as the graph wires it (the trainers are `training.algorithms.mappo --influence-lambda`,
`training.algorithms.predictor`, `training.algorithms.best_response --predictor --seat i` and
`training.algorithms.distill`):
* `ibts_pool/<s>`: MAPPO with the influence reward and the diversity term;
* `predictor/<s>`: the trajectory predictor on the pool's self-play, with the teams' quality S(m);
* `teacher/<s>/seat<i>`: a best response at seat i steered by the predictor (r_env + alpha * r_steer);
* `distill/<s>`: the one student pi(a | o, c) of the teachers, with the predictor: the deployable bundle.

Outside the paper, a file may give the teachers one warm-up to share (`[stages.teacher_warmup]` or a variant's
`teacher_warmup = { warmup_env_steps = N }`; docs/partners.md): `teacher_warmup/<s>` is a seat-agnostic learner
that plays uniformly random partners for N env-steps (`--warmup-env-steps` over its whole run), and every teacher
starts from its actor and critic (`--init-from`). The task is then learned once, not once per seat. Its N
env-steps come out of the teachers' share of the budget where that share is derived, and on top of the teachers'
where the file states their budget.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

from overcooked.rules import RulesConfig
from training.experiments.methods.base import Method
from training.experiments.stages import (
    BEST_RESPONSE_WIRED,
    PER_SEAT,
    POOL_WIRED,
    ExperimentError,
    Stage,
    distill_env_steps,
    stage_default,
)

if TYPE_CHECKING:
    from training.experiments.nodes import Node
    from training.experiments.variants import Variant
    from training.experiments.wiring import Builder, Scope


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
    warmup = shared_warmup(builder, scope, table, budget, variant, flags)
    teacher, distill_stage = METHOD.stages["teacher"], METHOD.stages["distill"]
    games = stage_default(teacher, flags, "pool_teams") * stage_default(teacher, flags, "games_per_slot")
    episodes = stage_default(distill_stage, distill_flags, "episodes")
    rollouts = distill_env_steps([games] * scope.n_agents, episodes, RulesConfig().horizon)
    shares: list[dict[str, Any]] = [{} for _ in range(scope.n_agents)]
    warmup_steps = 0 if warmup is None else int(warmup.budget_env_steps or 0)
    if budget is not None and not builder.sets("teacher", teacher_table, "total_env_steps", variant):
        if rollouts + warmup_steps >= budget:
            what = "distillation alone plays" if warmup is None else "distillation and the shared warm-up play"
            raise ExperimentError(f"{builder.file}: [settings.{name}]: env_steps = {budget:,}, but IBTS's {what} "
                                  f"{rollouts + warmup_steps:,} env-steps (give the teachers total_env_steps, or "
                                  "fewer distill episodes)")
        share, extra = divmod(budget - rollouts - warmup_steps, scope.n_agents)
        shares = [{"total_env_steps": share + (seat < extra)} for seat in range(scope.n_agents)]
    start = {"init_from": str(warmup.run_dir)} if warmup is not None else {}  # a path: wiring, not a flag
    teachers = []
    for seat in range(scope.n_agents):
        teachers.append(builder.stage(scope, "teacher", table, budget, suffix=f"seat{seat}", variant=variant,
                                      seat=seat,
                                      deps=[f"ibts_pool/{s}", f"predictor/{s}", *([warmup.id] if warmup else [])],
                                      wiring={"pool_run": builder.run_of(scope, "ibts_pool"), "method": "mep",
                                              "seat": seat, "predictor": builder.run_of(scope, "predictor"), **start},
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


LEARNER = ("rollout_steps", "hidden", "lr", "epochs", "minibatch", "clip", "value_clip", "gamma", "gae_lambda",
           "entropy_start", "entropy_end", "max_grad_norm", "target_kl", "huber_delta", "checkpoint_every", "device",
           "threads", "pool_teams", "games_per_slot", "reward")
"""The teachers' flags that the shared warm-up takes from them: what its learner is and how it trains."""


def shared_warmup(builder: Builder, scope: Scope, table: dict[str, Any], budget: int | None,
                  variant: Variant | None, teacher: dict[str, Any]) -> Node | None:
    """The teachers' shared warm-up node `teacher_warmup/<s>[/<variant>]`, where the file gives it env-steps; else None.

    It is the teachers' learner (`teacher` being their resolved flags: network, PPO settings, batch shape,
    reward; `LEARNER`), less the steering, wherever its own table does not set a flag, so that every teacher
    can start from its weights.

    Raises:
        ExperimentError: its table sets total_env_steps (its env-steps are its warmup_env_steps).
    """
    where = f"[settings.{scope.setting}.teacher_warmup]"
    warm_table = table.get("teacher_warmup", {})
    if builder.sets("teacher_warmup", warm_table, "total_env_steps", variant):
        raise ExperimentError(f"{builder.file}: {where}: total_env_steps is not for the shared warm-up: its env-steps "
                              "are its warmup_env_steps, all of them with random partners (or the learner's own "
                              "weights, warmup_partners = \"self\")")
    flags, _ = builder.resolve(scope, "teacher_warmup", warm_table, budget, where, variant)
    steps = int(flags.get("warmup_env_steps", 0))
    if not steps:
        return None
    shape = {key: teacher[key] for key in LEARNER
             if key in teacher and not builder.sets("teacher_warmup", warm_table, key, variant)}
    return builder.stage(scope, "teacher_warmup", table, budget, variant=variant, deps=[f"ibts_pool/{scope.id}"],
                         wiring={"pool_run": builder.run_of(scope, "ibts_pool"), "method": "mep"},
                         flags_extra={"total_env_steps": steps, **shape})


METHOD = Method(
    name="ibts", label="IBTS", colour="#d62728", pool="ibts_pool",
    best_response=("teacher_warmup", "teacher", "distill"),
    pools=pools, wire=best_response, exports="bundle", loader="ibts",
    stages={"ibts_pool": Stage("training.algorithms.mappo", "MappoConfig", POOL_WIRED, "done.json", budget=True,
                               gpu=True,
                               seed_offset=200, sweep_keys=frozenset({"preset"})),
            "predictor": Stage("training.algorithms.predictor", "PredictorConfig", frozenset({"pool_run", "out"}),
                               "predictor.json", seed_offset=210),
            "teacher_warmup": Stage("training.algorithms.best_response", "BestResponseConfig", BEST_RESPONSE_WIRED,
                                    "done.json", budget=True, seed_offset=205),
            "teacher": Stage("training.algorithms.best_response", "BestResponseConfig", BEST_RESPONSE_WIRED,
                             "done.json", budget=True, seed_offset=201, sweep_keys=PER_SEAT),
            "distill": Stage("training.algorithms.distill", "DistillConfig", frozenset({"teacher", "out", "command"}),
                             None,
                             seed_offset=220)})
