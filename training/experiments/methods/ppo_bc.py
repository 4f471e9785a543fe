"""PPO_BC (Carroll et al.): a best response to the zoo's behaviour-cloned human model of the layout."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from training.experiments.methods.base import Method
from training.experiments.stages import BEST_RESPONSE_WIRED, PER_SEAT, Stage

if TYPE_CHECKING:
    from training.experiments.nodes import Node
    from training.experiments.variants import Variant
    from training.experiments.wiring import Builder, Scope

DEFAULT_PARTNER = "{zoo}/{layout}/bc"
"""The behaviour-cloned model it trains with unless the stage's `partner` names another."""


def best_response(builder: Builder, scope: Scope, table: dict[str, Any], budget: int | None,
                  variant: Variant | None) -> Node:
    """`ppo_bc/<s>` with the `partner` policy directory at every other seat."""
    _, sweep = builder.resolve(scope, "ppo_bc", table.get("ppo_bc", {}), budget,
                               f"[settings.{scope.setting}.ppo_bc]", variant)
    partner = builder.path(str(sweep.get("partner", DEFAULT_PARTNER)), scope.layout)
    return builder.stage(scope, "ppo_bc", table, budget, wiring={"pool_run": str(partner), "method": "bc"}, deps=[],
                         variant=variant)


METHOD = Method(
    name="ppo_bc", label="PPO_BC", colour="#9467bd", best_response=("ppo_bc",), wire=best_response, in_paper=False,
    stages={"ppo_bc": Stage("training.algorithms.best_response", "BestResponseConfig", BEST_RESPONSE_WIRED, "done.json",
                            budget=True, seed_offset=20, sweep_keys=PER_SEAT | {"partner"})})
