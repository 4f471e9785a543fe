"""The graph's data: `Node` (one runnable stage of one setting), `Setting` and `Experiment`.

`training.experiments.experiment` makes them from a file (with `training.experiments.wiring`);
`training.experiments.sweep` runs them; `training.evaluation.fair_report` reads their results.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from training.experiments.variants import Variant

RESULT_FILE = "result.json"


@dataclass(frozen=True)
class Node:
    """One runnable step of the graph."""

    id: str
    """`<stage>/<setting>[/<name>]`, also the run directory below the experiment's runs folder."""
    stage: str
    setting: str
    layout: str
    module: str
    argv: tuple[str, ...]
    """Arguments after `python -m <module>`."""
    run_dir: Path
    marker: str | None
    deps: tuple[str, ...] = ()
    cpus: float = 1.0
    gpus: float = 0.0
    """GPUs to ask for when the cluster has any (the stage then trains with --device cuda)."""
    budget_env_steps: int | None = None
    """total_env_steps of a trainer: per pool team, per best response or teacher [env-steps]."""
    flags: dict[str, Any] = field(default_factory=dict)
    """The resolved flags from the file (what result.json records as the node's config)."""
    zoo: Path | None = None
    """The zoo this node writes into: refused from a dirty work tree when the zoo is inside it."""
    zoo_target: Path | None = None
    """What it writes there: a policy directory, or heldout.json."""
    copy_from: Path | None = None
    """Export by copying this directory (a distilled bundle) instead of running a module."""
    lock: Path | None = None
    """A file lock held while the node runs (nodes that merge into the same heldout.json take turns)."""
    replicate: int | None = None
    """The seed of the setting's replicate this node belongs to (`seeds = [...]`); None without seeds."""
    variant: str | None = None
    """The named variant (`[variants.<name>]`) this node trains or evaluates; None for the paper's methods."""
    seat_nodes: tuple[str, ...] = ()
    """A per-seat best response's nodes, seat by seat (`per_seat`; this node is the last of them): its policy plays
    seat s with node s's learner. () for every other node."""

    @property
    def scope(self) -> str:
        """`<setting>` or `<setting>/seed<k>`: what follows the stage in the node's id."""
        return scope_id(self.setting, self.replicate)

    @property
    def command(self) -> list[str]:
        """The command as a person would type it (`python -m ...`), or the copy an export of a bundle does."""
        if self.copy_from is not None:
            return ["cp", "-r", str(self.copy_from), str(self.zoo_target)]
        return ["python", "-m", self.module, *self.argv]


@dataclass(frozen=True)
class Setting:
    """What a setting of the file asks for, beside its nodes (what the report of replicates reads)."""

    name: str
    layout: str
    methods: tuple[str, ...]
    """The paper's methods, then the setting's variants (as the file lists them)."""
    seeds: tuple[int, ...]
    """The replicates' seeds; () for a setting without `seeds` (one pipeline, the file's own seeds)."""
    policies: dict[str, str]
    """{policy: method} of every policy the setting evaluates (not the held-out partners)."""
    partners: tuple[str, ...] = ()
    """The evaluate stage's partner names, in column order (settings with seeds)."""
    variants: dict[str, Variant] = field(default_factory=dict)
    """{name: variant} of the variants among `methods` (each also a policy, evaluated as its method)."""


@dataclass(frozen=True)
class Experiment:
    """A parsed experiments file: its nodes in a topological order."""

    name: str
    file: Path
    runs: Path
    """This experiment's folder below the runs root: every node's run directory is `runs / node.id`."""
    zoo: Path
    repo: Path
    nodes: dict[str, Node]
    settings: dict[str, Setting] = field(default_factory=dict)
    equal_budgets: bool = False
    """The file says its methods get equal budgets (`equal_budgets = true`): the sweep checks that they do."""
    archive: Path | None = None
    """Where finished nodes are packed (`archive = "..."`, `training.experiments.archive`); None: they are not."""


def scope_id(setting: str, replicate: int | None) -> str:
    """`pipeline`, or `pipeline/seed1` for replicate 1: a node's id is `<stage>/<scope>[/<name>]`."""
    return setting if replicate is None else f"{setting}/seed{replicate}"


