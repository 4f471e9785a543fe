"""What a sweep would run, in what order and for how long: the plan of `training.experiments.sweep`.

Reads the finished nodes of an experiment (their `result.json` and `metrics.csv`) to cost the unfinished ones
(`estimate`, per stage and layout), orders the ready nodes best first (`ranked`) and says whether a node is
expected to finish before a deadline (`fits_by`, for `--until`). Nothing here starts a process.
"""

from __future__ import annotations

import json
from datetime import datetime, timedelta
from pathlib import Path
from typing import Any

from overcooked.layouts import get_layout
from training.experiments.experiment import RESULT_FILE, Experiment, Node


def read_json(path: Path) -> dict[str, Any] | None:
    """A JSON file's object, or None when it is missing or half written."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def last_metrics(run_dir: Path) -> dict[str, float]:
    """The last row of a run's metrics.csv (empty without one)."""
    try:
        lines = (run_dir / "metrics.csv").read_text().splitlines()
    except OSError:
        return {}
    if len(lines) < 2:
        return {}
    row = dict(zip(lines[0].split(","), lines[-1].split(","), strict=False))
    try:
        return {key: float(value) for key, value in row.items()}
    except ValueError:
        return {}


def env_steps(node: Node, done: dict[str, Any]) -> int | None:
    """The env-steps a node played: a trainer's (per pool team), or the distillation's rollouts."""
    if node.stage == "distill":  # every recorded sample is one env-step of a teacher's rollout
        return (read_json(node.run_dir / "bundle" / "meta.json") or {}).get("distillation", {}).get("samples")
    return done.get("env_steps")


def finished(node: Node) -> bool:
    """Whether the node has a result.json (the sweep skips it, even when it was written with other flags)."""
    return (node.run_dir / RESULT_FILE).exists()


def made_at(node: Node) -> int | None:
    """When a finished node's output was made [ns], or None if it has not finished.

    That is its trainer's marker file (done.json, ...) where it has one, else its result.json: a result.json written
    again later, for the record's sake, does not count.
    """
    result = node.run_dir / RESULT_FILE
    if not result.exists():
        return None
    marker = node.run_dir / node.marker if node.marker else None
    return (marker if marker is not None and marker.exists() else result).stat().st_mtime_ns


def outdated_inputs(node: Node, nodes: dict[str, Node]) -> list[str]:
    """The dependencies of a finished node that were made again after it was, or are to run again (unfinished).

    The sweep never makes a finished node again by itself, so such a node holds what the old inputs made (a
    distillation after its teachers were retrained, an export after its run): delete its result.json to redo it.
    Archives keep their files' times, so unpacking one changes nothing here.
    """
    made = made_at(node)
    if made is None:
        return []
    return [dep for dep in node.deps if dep in nodes and ((when := made_at(nodes[dep])) is None or when > made)]


def _units(node: Node) -> float:
    """What a stage's rate is per: a trainer's env-steps x teams x agents, else one run."""
    return work(node) * get_layout(node.layout).n_agents if work(node) else 1.0


def stage_rates(experiment: Experiment) -> dict[tuple[str, str | None], tuple[float, float]]:
    """{(stage, layout), (stage, None): (units, core-seconds)} summed over the experiment's finished nodes."""
    seen: dict[tuple[str, str | None], tuple[float, float]] = {}
    for node in experiment.nodes.values():
        result = read_json(node.run_dir / RESULT_FILE)
        if not result or not result.get("wall_time_s"):
            continue
        for key in ((node.stage, node.layout), (node.stage, None)):
            units, core_s = seen.get(key, (0.0, 0.0))
            seen[key] = (units + _units(node), core_s + float(result["wall_time_s"]) * node.cpus)
    return seen


def node_cost(node: Node, rates: dict[tuple[str, str | None], tuple[float, float]]) -> float | None:
    """The core-seconds `node` has left at `rates` (`stage_rates`): 0 when finished, None with nothing to go by."""
    if finished(node):
        return 0.0
    found = rates.get((node.stage, node.layout)) or rates.get((node.stage, None))
    if found is None:
        return None
    done = min(int(last_metrics(node.run_dir).get("env_steps", 0)), node.budget_env_steps or 0)
    left = 1 - done / node.budget_env_steps if work(node) and node.budget_env_steps else 1.0
    return left * _units(node) * found[1] / found[0]


def estimate(experiment: Experiment, nodes: list[Node]) -> tuple[float, list[str]]:
    """The core-seconds the unfinished `nodes` will take, judged by this experiment's finished nodes.

    Returns the core-seconds and the ids of the nodes with nothing to go by.
    A trainer's rate is its stage's env-steps x teams x agents per core-second over the finished nodes of
    the same stage and layout, else of the stage on any layout (the agents scale it); a trainer part way
    through counts only what it has left. Other stages take the mean wall time of their finished nodes.
    Wall times are those measured here, under whatever load there was.
    """
    rates = stage_rates(experiment)
    total, unknown = 0.0, list[str]()
    for node in nodes:
        cost = node_cost(node, rates)
        if cost is None:
            unknown.append(node.id)
        else:
            total += cost
    return total, unknown


def work(node: Node) -> int:
    """A node's estimated work: its trainer's env-steps, times its teams for a pool; 0 for the short stages."""
    return (node.budget_env_steps or 0) * int(node.flags.get("teams", 1))


def amount(core_s: float) -> str:
    """Core-seconds as the dry run says them: `12.3 core-hours`, or `25 core-minutes` under an hour."""
    if core_s >= 3600:
        return f"{core_s / 3600:,.1f} core-hours"
    minutes = round(core_s / 60)
    return f"{minutes:,} core-minute{'' if minutes == 1 else 's'}"


def ranked(experiment: Experiment, nodes: list[Node]) -> list[Node]:
    """The nodes best first, as the sweep starts them when cores are free.

    The paper's methods come before the named variants (a variant's nodes start only on a core that no
    ready node of a paper method wants), so the paper's rows of every replicate complete first. Within each,
    replicates (scopes: `pipeline/seed0`, `pipeline/seed1`, a setting without seeds) come in the file's
    order, so each one's rows complete before the next starts; within one, the node with the most work left
    on its longest chain of dependents goes first (a pool before the best response it feeds, a best response
    before an evaluation). A node's work is what `estimate` expects it to take, judged by the finished
    nodes of its stage, so a stage that is slow per env-step (IBTS's pool, with its influence model) counts
    as slow. Where no node of the experiment has finished yet, it is the trainer's env-steps times its
    teams; a stage with nothing to go by in an experiment that has other measurements is costed at the
    mean rate of the trainers measured. Ray itself runs ready tasks in no stated order.
    """
    dependents: dict[str, list[str]] = {node_id: [] for node_id in experiment.nodes}
    for node in experiment.nodes.values():
        for dep in node.deps:
            dependents[dep].append(node.id)
    rates = stage_rates(experiment)
    trainers = [(units, core_s) for (stage, layout), (units, core_s) in rates.items()
                if layout is None and any(n.stage == stage and work(n) for n in experiment.nodes.values())]
    per_unit = sum(c for _, c in trainers) / sum(u for u, _ in trainers) if trainers else None

    def cost(node: Node) -> float:
        if per_unit is None:  # nothing measured: env-steps x teams, as every trainer's rate were the same
            return float(work(node))
        found = node_cost(node, rates)
        return found if found is not None else _units(node) * per_unit * bool(work(node))

    chain: dict[str, float] = {}
    for node in reversed(experiment.nodes.values()):  # topological order: dependents are done first
        chain[node.id] = cost(node) + max((chain[d] for d in dependents[node.id]), default=0.0)
    scopes = {scope: i for i, scope in enumerate(dict.fromkeys(n.scope for n in experiment.nodes.values()))}
    position = {node_id: i for i, node_id in enumerate(experiment.nodes)}
    return sorted(nodes, key=lambda n: (n.variant is not None, scopes[n.scope], -chain[n.id], position[n.id]))


def parse_until(text: str, now: datetime | None = None) -> datetime:
    """`--until`: `HH:MM` (today, or tomorrow once it has passed) or an ISO date and time, as local time.

    Raises:
        ValueError: neither form (the message says which forms are taken).

    Examples:
        >>> parse_until("12:40", now=datetime(2026, 12, 17, 10, 0)).isoformat()
        '2026-12-17T12:40:00'
        >>> parse_until("07:00", now=datetime(2026, 12, 17, 23, 0)).isoformat()
        '2026-12-18T07:00:00'
    """
    now = now or datetime.now()
    try:
        if len(text) <= 5 and ":" in text:
            hour, minute = (int(part) for part in text.split(":"))
            at = now.replace(hour=hour, minute=minute, second=0, microsecond=0)
            return at if at > now else at + timedelta(days=1)
        at = datetime.fromisoformat(text)
    except ValueError:
        raise ValueError(f"--until {text!r}: give HH:MM or an ISO date and time such as 2026-12-17T12:40") from None
    return at if at.tzinfo is None else at.astimezone().replace(tzinfo=None)


def fits_by(experiment: Experiment, deadline: datetime, clock: Any = datetime.now) -> Any:
    """`fits(node)` for `_run_queue`: None when the node is expected to finish by `deadline`, else why not.

    The expected time is `estimate`'s core-seconds for the node (what it has left) over its cores; a node
    whose stage has not finished anywhere yet has nothing to go by and fits.
    """
    def fits(node: Node) -> str | None:
        left = (deadline - clock()).total_seconds()
        if left <= 0:
            return f"{deadline:%Y-%m-%d %H:%M} has passed"
        core_s, unknown = estimate(experiment, [node])
        need = core_s / max(node.cpus, 1.0)
        if unknown or need <= left:
            return None
        return f"about {need / 60:,.0f} min, and {left / 60:,.0f} min are left before {deadline:%H:%M}"

    return fits
