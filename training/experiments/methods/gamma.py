"""GAMMA: a VAE over the MEP pool's partners (`training.algorithms.gamma`), then a best response to decoded partners."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from training.experiments.methods.base import Method
from training.experiments.stages import BEST_RESPONSE_WIRED, PER_SEAT, Stage

if TYPE_CHECKING:
    from training.experiments.nodes import Node
    from training.experiments.variants import Variant
    from training.experiments.wiring import Builder, Scope


def pools(builder: Builder, scope: Scope, table: dict[str, Any], budget: int | None) -> None:
    """The VAE `gamma_vae/<s>` on MEP's pool."""
    builder.stage(scope, "gamma_vae", table, budget, deps=[f"mep_pool/{scope.id}"],
                  wiring={"pool_run": builder.run_of(scope, "mep_pool"), "out": builder.run_of(scope, "gamma_vae")})


def best_response(builder: Builder, scope: Scope, table: dict[str, Any], budget: int | None,
                  variant: Variant | None) -> Node:
    """`gamma/<s>` with the VAE's decoded partners (and the MEP pool for a `gamma_pool_mix`)."""
    return builder.stage(scope, "gamma", table, budget, variant=variant,
                         deps=[f"mep_pool/{scope.id}", f"gamma_vae/{scope.id}"],
                         wiring={"pool_run": builder.run_of(scope, "mep_pool"), "method": "gamma",
                                 "gamma_vae": builder.run_of(scope, "gamma_vae")})


METHOD = Method(
    name="gamma", label="GAMMA", colour="#2ca02c", pool="mep_pool", needs="mep", best_response=("gamma",),
    pools=pools, wire=best_response,
    stages={"gamma_vae": Stage("training.algorithms.gamma", "GammaConfig", frozenset({"pool_run", "out"}), "vae.json",
                               seed_offset=120),
            "gamma": Stage("training.algorithms.best_response", "BestResponseConfig", BEST_RESPONSE_WIRED, "done.json",
                           budget=True, seed_offset=130, sweep_keys=PER_SEAT)})
