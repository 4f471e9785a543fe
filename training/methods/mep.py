"""MEP: a population trained with the population-entropy bonus, then a best response to its final teams."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from training.methods.base import Method
from training.stages import BEST_RESPONSE_WIRED, POOL_WIRED, Stage

if TYPE_CHECKING:
    from training.nodes import Node
    from training.variants import Variant
    from training.wiring import Builder, Scope


def pools(builder: Builder, scope: Scope, table: dict[str, Any], budget: int | None) -> None:
    """The MEP pool `mep_pool/<s>`."""
    builder.stage(scope, "mep_pool", table, budget, wiring={}, deps=[])


def best_response(builder: Builder, scope: Scope, table: dict[str, Any], budget: int | None,
                  variant: Variant | None) -> Node:
    """`mep/<s>` on the MEP pool."""
    return builder.stage(scope, "mep", table, budget, deps=[f"mep_pool/{scope.id}"], variant=variant,
                         wiring={"pool_run": builder.run_of(scope, "mep_pool"), "method": "mep"})


METHOD = Method(
    name="mep", label="MEP", colour="#ff7f0e", pool="mep_pool", best_response=("mep",), pools=pools,
    wire=best_response,
    stages={"mep_pool": Stage("training.mappo", "MappoConfig", POOL_WIRED, "done.json", budget=True, gpu=True,
                              seed_offset=100, sweep_keys=frozenset({"preset"})),
            "mep": Stage("training.best_response", "BestResponseConfig", BEST_RESPONSE_WIRED, "done.json",
                         budget=True, seed_offset=110)})
