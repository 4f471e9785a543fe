"""MEP: a population trained with the population-entropy bonus, then a best response to its final teams."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from training.experiments.methods.base import Method
from training.experiments.stages import BEST_RESPONSE_WIRED, PER_SEAT, POOL_WIRED, Stage

if TYPE_CHECKING:
    from training.experiments.nodes import Node
    from training.experiments.variants import Variant
    from training.experiments.wiring import Builder, Scope


Pools = Callable[["Builder", "Scope", dict[str, Any], int | None], None]
Wire = Callable[["Builder", "Scope", dict[str, Any], int | None, "Variant | None"], "Node"]


def pool_then_final_teams(pool: str, stage: str) -> tuple[Pools, Wire]:
    """The wiring of a method that trains a population `pool` and then a best response `stage` to its final teams.

    MEP's and HSP's: the pool node `<pool>/<s>`, then `<stage>/<s>` with `--pool-run` that pool and its final teams
    (`training.algorithms.best_response --method mep`).
    """
    def pools(builder: Builder, scope: Scope, table: dict[str, Any], budget: int | None) -> None:
        builder.stage(scope, pool, table, budget, wiring={}, deps=[])

    def best_response(builder: Builder, scope: Scope, table: dict[str, Any], budget: int | None,
                      variant: Variant | None) -> Node:
        return builder.stage(scope, stage, table, budget, deps=[f"{pool}/{scope.id}"], variant=variant,
                             wiring={"pool_run": builder.run_of(scope, pool), "method": "mep"})

    return pools, best_response


pools, best_response = pool_then_final_teams("mep_pool", "mep")
"""The MEP pool `mep_pool/<s>`, then `mep/<s>` on it."""

METHOD = Method(
    name="mep", label="MEP", colour="#ff7f0e", pool="mep_pool", best_response=("mep",), pools=pools,
    wire=best_response,
    stages={"mep_pool": Stage("training.algorithms.mappo", "MappoConfig", POOL_WIRED, "done.json", budget=True,
                              gpu=True,
                              seed_offset=100, sweep_keys=frozenset({"preset"})),
            "mep": Stage("training.algorithms.best_response", "BestResponseConfig", BEST_RESPONSE_WIRED, "done.json",
                         budget=True, seed_offset=110, sweep_keys=PER_SEAT)})
