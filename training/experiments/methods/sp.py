"""SP: MAPPO self-play (`training.algorithms.mappo`); its teams are exported as policies and held-out partners."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from training.experiments.methods.base import Method, Policy
from training.experiments.stages import NAME, POOL_WIRED, ExperimentError, Stage, table_of

if TYPE_CHECKING:
    from training.experiments.wiring import Builder, Scope


def policies(builder: Builder, scope: Scope, table: dict[str, Any], budget: int | None) -> dict[str, Policy]:
    """The self-play pool `sp/<s>`; its teams named in `exports` (default team 0 as `sp`) are policies."""
    sp = builder.stage(scope, "sp", table, budget, wiring={}, deps=[])
    _, sweep = builder.resolve(scope, "sp", table.get("sp", {}), budget, f"[settings.{scope.setting}.sp]")
    teams = int(sp.flags.get("teams", 1))
    found: dict[str, Policy] = {}
    for policy, team in table_of(f"{builder.file}: sp exports", sweep.get("exports", {"sp": 0})).items():
        if not NAME.match(policy):
            raise ExperimentError(f"{builder.file}: {sp.id}: exports {policy!r}: a policy's name may hold "
                                  "letters, digits and _ . + - only")
        if not isinstance(team, int) or not 0 <= team < teams:
            raise ExperimentError(f"{builder.file}: {sp.id}: exports {policy} = {team!r}, but the pool has "
                                  f"teams 0..{teams - 1}")
        found[policy] = (sp, "sp", team)
    return found


METHOD = Method(
    name="sp", label="SP", colour="#7f7f7f", pool="sp", exports="team", policies=policies,
    stages={"sp": Stage("training.algorithms.mappo", "MappoConfig", POOL_WIRED, "done.json", budget=True, gpu=True,
                        seed_offset=0, sweep_keys=frozenset({"preset", "exports"}))})
