"""Each method's budget in an experiment's graph, and whether the budgets are equal (`equal_budgets = true`).

A method's best-response stage is its best response (FCP, MEP, GAMMA, PPO_BC), or for IBTS its seat teachers and
the distillation's rollouts together; its pool is the self-play pool it trains (SP) or trains against (FCP), the MEP
pool (MEP, GAMMA) or the IBTS pool, counted per team. `training.experiments.sweep` refuses a file with unequal
budgets and prints the table with `--dry-run`; `training.evaluation.fair_report` shows them beside the scores.
"""

from __future__ import annotations

from dataclasses import dataclass

from training.experiments.methods import METHODS
from training.experiments.nodes import Experiment, Setting, scope_id


@dataclass(frozen=True)
class MethodBudget:
    """The budgets of one method in one setting or replicate, as the graph plans them [env-steps]."""

    method: str
    scope: str
    """The setting, or `<setting>/seed<k>` of a replicate."""
    pool: str | None
    """The pool's node id."""
    pool_env_steps: int | None
    """The pool's total_env_steps per team."""
    stage: dict[str, int]
    """{node id: env-steps} of the best-response stage (teachers' total_env_steps, distillation rollouts)."""

    @property
    def total(self) -> int | None:
        """The best-response stage's env-steps; None for a method without one (SP)."""
        return sum(self.stage.values()) if self.stage else None

    def describe(self) -> str:
        """`5,000,000`, or for a stage of several nodes `5,000,000 (teacher/seat0 2,436,000 + ... + distill 128,000)`.

        Examples:
            >>> MethodBudget("ibts", "pl", "ibts_pool/pl", 10, {"teacher/pl/seat0": 6, "distill/pl": 4}).describe()
            '10 (teacher/seat0 6 + distill 4)'
        """
        if self.total is None:
            return "none"
        if len(self.stage) == 1:
            return f"{self.total:,}"
        parts = [f"{node_id.replace('/' + self.scope, '', 1)} {steps:,}" for node_id, steps in self.stage.items()]
        return f"{self.total:,} ({' + '.join(parts)})"


def stage_nodes(experiment: Experiment, stage: str, scope: str, variant: str | None = None) -> list[str]:
    """The ids of a stage's nodes in one scope (`<stage>/<scope>[/<name>]`), of the paper's methods or a variant."""
    return [node_id for node_id, node in experiment.nodes.items()
            if node.stage == stage and node.scope == scope and node.variant == variant]


def _method_of(setting: Setting, name: str) -> tuple[str, str | None]:
    """(the paper's method, the variant or None) of a method or variant named in a setting's methods."""
    variant = setting.variants.get(name)
    return (variant.method, name) if variant is not None else (name, None)


def scopes(setting: Setting) -> list[str]:
    """The scopes of a setting: its replicates, or the setting itself without seeds."""
    return [scope_id(setting.name, seed) for seed in setting.seeds] or [setting.name]


def method_budgets(experiment: Experiment) -> dict[str, dict[str, MethodBudget]]:
    """{scope: {method or variant: budget}} of every setting (and replicate) of the experiment."""
    budgets: dict[str, dict[str, MethodBudget]] = {}
    for setting in experiment.settings.values():
        for scope in scopes(setting):
            budgets[scope] = {}
            for name in setting.methods:
                method, variant = _method_of(setting, name)
                pool_stage = METHODS[method].pool
                pool = f"{pool_stage}/{scope}" if pool_stage else None
                stage = {node_id: int(experiment.nodes[node_id].budget_env_steps or 0)
                         for br in METHODS[method].best_response
                         for node_id in stage_nodes(experiment, br, scope, variant)}
                budgets[scope][name] = MethodBudget(
                    name, scope, pool, experiment.nodes[pool].budget_env_steps if pool else None, stage)
    return budgets


def budget_problems(experiment: Experiment) -> list[str]:
    """What makes the budgets unequal, one line per setting or replicate; [] when they are equal.

    Within a scope, every method's best-response stage must have the same env-steps, and every pool the same
    env-steps per team.
    """
    problems = []
    for scope, methods in method_budgets(experiment).items():
        staged = {m: b for m, b in methods.items() if b.total is not None}
        if len({b.total for b in staged.values()}) > 1:
            problems.append(f"{scope}: the best-response stages differ: "
                            + "; ".join(f"{m} {b.describe()}" for m, b in staged.items()))
        pools = {b.pool: b.pool_env_steps for b in methods.values() if b.pool is not None}
        if len(set(pools.values())) > 1:
            problems.append(f"{scope}: the pools differ per team: "
                            + ", ".join(f"{pool} {steps:,}" for pool, steps in pools.items()))
    return problems


def budget_table(experiment: Experiment, only: set[str] | None = None) -> str:
    """Each method's pool and best-response budget per setting or replicate, as text (`--dry-run` prints it)."""
    lines = []
    for scope, methods in method_budgets(experiment).items():
        if only is not None and scope not in only:
            continue
        lines.append(f"budgets of {scope} [env-steps]:")
        width = max([7, *map(len, methods)])  # a variant's name may be longer than the methods'
        for method, budget in methods.items():
            pool = f"{budget.pool_env_steps:,} per team ({budget.pool})" if budget.pool else "no pool"
            lines.append(f"    {method:{width}} best-response stage {budget.describe()}; pool {pool}")
    return "\n".join(lines)
