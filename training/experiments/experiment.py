"""Experiments as data: a TOML file of settings and methods becomes a graph of runnable nodes.

The file (docs/experiments.md; `experiments/study.toml` is the shipped zoo's) names, per setting (a layout
and its team size), the methods to train and the flags of each of their stages; this module turns it into
`Node`s, each one `python -m training.<module> ...` command with its run directory, its dependencies, the
file that says it finished and the cores it needs. `training.experiments.sweep` runs the graph on Ray.

The graph's data classes are `training.experiments.nodes`; the wiring of each method's chain of stages (which nodes a
setting's methods make, with which flags and dependencies) is `training.experiments.wiring`.
"""

from __future__ import annotations

import dataclasses
import fnmatch
import graphlib
import tomllib
from pathlib import Path

from training.experiments.methods import METHODS
from training.experiments.nodes import RESULT_FILE, Experiment, Node, Setting, scope_id
from training.experiments.stages import NAME, TOP_KEYS, ExperimentError
from training.experiments.wiring import Builder, table_of
from training.tracking import runs_root

__all__ = ["REPO", "RESULT_FILE", "Experiment", "ExperimentError", "Node", "Setting", "load", "parse",
           "runs_root", "scope_id", "select", "topological"]

REPO = Path(__file__).resolve().parents[2]




def _ordered(nodes: list[Node], afters: dict[str, list[str]], file: Path) -> dict[str, Node]:
    """The nodes with their `after` edges added, in a topological order; a missing node or a cycle is an error."""
    by_id: dict[str, Node] = {}
    for node in nodes:
        if node.id in by_id:
            raise ExperimentError(f"{file}: two nodes are called {node.id!r}")
        by_id[node.id] = node
    for node_id, patterns in afters.items():
        extra = []
        for pattern in patterns:
            matched = [other for other in by_id if fnmatch.fnmatchcase(other, pattern) and other != node_id]
            if not matched:
                raise ExperimentError(f"{file}: {node_id}: missing dependency: after = {pattern!r} names no node")
            extra += matched
        node = by_id[node_id]
        by_id[node_id] = dataclasses.replace(node, deps=tuple(dict.fromkeys([*node.deps, *extra])))
    return topological(by_id, file)


def topological(nodes: dict[str, Node], file: Path | str = "graph") -> dict[str, Node]:
    """`nodes` in an order where every node comes after its dependencies.

    Raises:
        ExperimentError: a dependency names no node, or the dependencies form a cycle (named in the message).
    """
    sorter: graphlib.TopologicalSorter[str] = graphlib.TopologicalSorter()
    for node in nodes.values():
        for dep in node.deps:
            if dep not in nodes:
                hint = next((f" (add {m!r} to the setting's methods)" for m, method in METHODS.items()
                             if dep.split("/")[0] in method.stages), "")
                raise ExperimentError(f"{file}: missing dependency: {node.id} needs {dep}, which is not in the "
                                      f"graph{hint}")
        sorter.add(node.id, *node.deps)
    try:
        sorter.prepare()
    except graphlib.CycleError as error:
        cycle = " needs ".join(reversed(error.args[1]))
        raise ExperimentError(f"{file}: the dependencies form a cycle: {cycle}") from None
    order: dict[str, Node] = {}
    for node_id in nodes:  # depth first in the file's order, so a setting's nodes stay together
        stack = [(node_id, False)]
        while stack:
            current, expanded = stack.pop()
            if current in order:
                continue
            if expanded:
                order[current] = nodes[current]
                continue
            stack.append((current, True))
            stack.extend((dep, False) for dep in reversed(nodes[current].deps) if dep not in order)
    return order


def parse(text: str, file: Path, runs: Path | None = None, repo: Path = REPO) -> Experiment:
    """An experiment from the text of its TOML file; runs go below `runs` (default `runs_root()`)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ExperimentError(f"{file}: not valid TOML: {error}") from None
    unknown = set(data) - TOP_KEYS
    if unknown:
        raise ExperimentError(f"{file}: unknown top-level key(s) {sorted(unknown)} (keys: {sorted(TOP_KEYS)})")
    name = data.get("name")
    if not isinstance(name, str) or not NAME.match(name):
        raise ExperimentError(f"{file}: name = {name!r}: give the experiment a name (letters, digits, _ . + -); "
                              "its runs go to <runs root>/<name>/")
    folder = (runs or runs_root()) / name
    zoo_text = data.get("zoo", "agents/zoo")
    if not isinstance(zoo_text, str):
        raise ExperimentError(f"{file}: zoo = {zoo_text!r}, expected a path")
    try:
        zoo = Path(zoo_text.format(runs=folder)).expanduser()
    except (KeyError, IndexError, ValueError):
        raise ExperimentError(f"{file}: zoo = {zoo_text!r}: only {{runs}} is filled in") from None
    builder = Builder(data, file, folder, zoo if zoo.is_absolute() else repo / zoo, repo)
    settings = table_of(f"{file}: [settings]", data.get("settings", {}))
    if not settings:
        raise ExperimentError(f"{file}: no [settings.<name>] table: nothing to run")
    for setting, table in settings.items():
        builder.setting(setting, table_of(f"{file}: [settings.{setting}]", table))
    targets = [n.zoo_target for n in builder.nodes if n.stage == "export"]
    clash = {str(t) for t in targets if targets.count(t) > 1}
    if clash:
        raise ExperimentError(f"{file}: two settings export to the same policy directory: {sorted(clash)}")
    equal = data.get("equal_budgets", False)
    if not isinstance(equal, bool):
        raise ExperimentError(f"{file}: equal_budgets = {equal!r}, expected true or false")
    archive = data.get("archive")
    if archive is not None and (not isinstance(archive, str) or not archive.strip()):
        raise ExperimentError(f"{file}: archive = {archive!r}, expected a folder (relative to the repository)")
    return Experiment(name=name, file=file, runs=folder, zoo=builder.zoo, repo=repo,
                      nodes=_ordered(builder.nodes, builder.afters, file), settings=builder.settings,
                      equal_budgets=equal, archive=None if archive is None else repo / Path(archive).expanduser())


def load(path: str | Path, runs: Path | None = None) -> Experiment:
    """Read and check an experiments file."""
    file = Path(path).resolve()
    try:
        text = file.read_text()
    except OSError as error:
        raise ExperimentError(f"{path}: cannot read the experiments file ({error.strerror})") from None
    return parse(text, file, runs)


def select(experiment: Experiment, patterns: tuple[str, ...] | list[str]) -> list[Node]:
    """The nodes matching any pattern (a glob on node ids, or a stage, setting or variant name), with their deps.

    Examples:
        >>> graph = {"sp/x": Node("sp/x", "sp", "x", "x", "m", (), Path("r"), None),
        ...          "fcp/x": Node("fcp/x", "fcp", "x", "x", "m", (), Path("r"), None, deps=("sp/x",))}
        >>> experiment = Experiment("e", Path("e.toml"), Path("runs"), Path("zoo"), Path("."), graph)
        >>> [node.id for node in select(experiment, ["fcp/*"])]
        ['sp/x', 'fcp/x']
    """
    nodes = experiment.nodes
    if not patterns:
        return list(nodes.values())
    chosen: set[str] = set()
    for pattern in patterns:
        matched = {n.id for n in nodes.values() if fnmatch.fnmatchcase(n.id, pattern)
                   or (fnmatch.fnmatchcase(n.stage, pattern) or fnmatch.fnmatchcase(n.setting, pattern))
                   or (n.variant is not None and fnmatch.fnmatchcase(n.variant, pattern))}
        if not matched:
            raise ExperimentError(f"--only {pattern!r} matches no node of {experiment.file.name} "
                                  f"(ids look like {next(iter(nodes))})")
        chosen |= matched
    stack = list(chosen)
    while stack:
        for dep in nodes[stack.pop()].deps:
            if dep not in chosen:
                chosen.add(dep)
                stack.append(dep)
    return [node for node_id, node in nodes.items() if node_id in chosen]
