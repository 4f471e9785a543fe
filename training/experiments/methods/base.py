"""The `Method` record of the registry (`training.experiments.methods`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from training.experiments.stages import Stage

if TYPE_CHECKING:
    from training.experiments.nodes import Node
    from training.experiments.variants import Variant
    from training.experiments.wiring import Builder, Scope

Policy = tuple["Node", str, int]
"""A policy a setting trains: (the node whose run holds it, its method, its team in that run)."""
Tables = dict[str, Any]


@dataclass(frozen=True)
class Method:
    """One training method: its stages, its pool, how its nodes are wired, and what its policy is."""

    name: str
    label: str
    """How tables and figures name it (FCP, PPO_BC)."""
    colour: str
    """Its colour in figures (a named variant has its method's, hatched)."""
    stages: dict[str, Stage]
    """Its own training stages, in the order they run."""
    pool: str | None = None
    """The pool stage it trains (SP) or trains against, its own or its `needs`'s; None: no pool (PPO_BC's partner
    is the zoo's behaviour-cloned model)."""
    needs: str | None = None
    """The method whose pool it reads: a setting listing this method must list that one too."""
    best_response: tuple[str, ...] = ()
    """Its best-response stages: what equal budgets compare, and what a named variant may give flags to (its
    other stages are pools, shared with its variants). () for a method without one (SP)."""
    pools: Callable[[Builder, Scope, Tables, int | None], None] | None = None
    """Adds the nodes of its own pools (and of a VAE or predictor on them) to a setting's scope."""
    wire: Callable[[Builder, Scope, Tables, int | None, Variant | None], Node] | None = None
    """Adds its best-response node(s), after its pools, and returns the node whose run holds the policy."""
    policies: Callable[[Builder, Scope, Tables, int | None], dict[str, Policy]] | None = None
    """Instead of `wire`: adds its nodes and returns every policy they hold (SP's exported teams)."""
    exports: Literal["team", "actor", "bundle"] = "actor"
    """What its run holds: a team's per-seat actors (self-play), one seat-agnostic actor (a best response), or a
    ready policy directory `bundle/` below the run (a distilled student)."""
    loader: str = "mlp"
    """The `agents.specs.POLICY_LOADERS` entry that plays its exported policy (meta.json's `loader`)."""
    in_paper: bool = True
    """One of the paper's five methods (its figures and the diagnostics list these)."""

    def __post_init__(self) -> None:
        unknown = [s for s in self.best_response if s not in self.stages]
        if unknown:
            raise ValueError(f"method {self.name!r}: best-response stage(s) {unknown} are not among its stages")
        if (self.wire is None) == (self.policies is None):
            raise ValueError(f"method {self.name!r}: give exactly one of wire and policies")

    @property
    def chain(self) -> tuple[str, ...]:
        """Its own stages' names, in order."""
        return tuple(self.stages)

    @property
    def pipeline(self) -> tuple[str, ...]:
        """Every training stage of one seed of it, from its pool on (the wall time a report row adds up)."""
        borrowed = (self.pool,) if self.pool is not None and self.pool not in self.stages else ()
        return (*borrowed, *self.stages)

    def policy_dir(self, run_dir: Path) -> Path:
        """Where a trained run of it holds what an evaluation loads: the run itself, or its bundle."""
        return run_dir / "bundle" if self.exports == "bundle" else run_dir

    def build(self, builder: Builder, scope: Scope, table: Tables, budget: int | None) -> dict[str, Policy]:
        """Add every node of it to a setting's scope; return its policies."""
        if self.pools is not None:
            self.pools(builder, scope, table, budget)
        if self.policies is not None:
            return self.policies(builder, scope, table, budget)
        assert self.wire is not None
        return {self.name: (self.wire(builder, scope, table, budget, None), self.name, 0)}
