"""FCP: a best response to the SP pool's first teams, each at its initial, middle and final weights."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from training.experiments.methods.base import Method
from training.experiments.stages import BEST_RESPONSE_WIRED, PER_SEAT, Stage

if TYPE_CHECKING:
    from training.experiments.nodes import Node
    from training.experiments.variants import Variant
    from training.experiments.wiring import Builder, Scope


def best_response(builder: Builder, scope: Scope, table: dict[str, Any], budget: int | None,
                  variant: Variant | None) -> Node:
    """`fcp/<s>` on the SP pool `sp/<s>`."""
    return builder.stage(scope, "fcp", table, budget, wiring={"pool_run": builder.run_of(scope, "sp"), "method": "fcp"},
                         deps=[f"sp/{scope.id}"], variant=variant)


METHOD = Method(
    name="fcp", label="FCP", colour="#1f77b4", pool="sp", needs="sp", best_response=("fcp",), wire=best_response,
    stages={"fcp": Stage("training.algorithms.best_response", "BestResponseConfig", BEST_RESPONSE_WIRED, "done.json",
                         budget=True, seed_offset=10, sweep_keys=PER_SEAT)})
