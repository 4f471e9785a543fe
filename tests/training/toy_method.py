"""A toy method, written as a new method is (docs/methods.md): this file, and one `register` line.

TOY is a best response to the final weights of the SP pool's first teams (MEP's kind of pool, on SP's run):
its own stage `toy`, the SP pool borrowed from `sp`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from training.experiments.methods import Method
from training.experiments.stages import BEST_RESPONSE_WIRED, Stage

if TYPE_CHECKING:
    from training.experiments.nodes import Node
    from training.experiments.variants import Variant
    from training.experiments.wiring import Builder, Scope


def best_response(builder: Builder, scope: Scope, table: dict[str, Any], budget: int | None,
                  variant: Variant | None) -> Node:
    return builder.stage(scope, "toy", table, budget, deps=[f"sp/{scope.id}"], variant=variant,
                         wiring={"pool_run": builder.run_of(scope, "sp"), "method": "mep"})


METHOD = Method(
    name="toy", label="TOY", colour="#bcbd22", pool="sp", needs="sp", best_response=("toy",), wire=best_response,
    in_paper=False,
    stages={"toy": Stage("training.algorithms.best_response", "BestResponseConfig", BEST_RESPONSE_WIRED, "done.json",
                         budget=True, seed_offset=40)})
