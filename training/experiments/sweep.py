"""Run an experiments file as a graph of Ray tasks: `python -m training.experiments.sweep experiments/study.toml`.

    python -m training.experiments.sweep experiments/study.toml --dry-run           # nodes, deps, commands, time left
    python -m training.experiments.sweep experiments/study.toml --only 'fcp/*_3'    # these nodes and what they need
    python -m training.experiments.sweep experiments/study.toml --address auto      # on a running Ray cluster

Every node of the graph (`training.experiments.experiment`) is one Ray task asking for the node's cores (and a GPU
where the cluster has one and the stage can use it). A node starts when its dependencies finished and the
cluster has a core for it, the best ready node first (`ranked`: replicate by replicate, the longest work
first). The task runs the stage as a subprocess,
`nice -n 10 python -m training.<package>.<module> ...`, in the node's run directory below the runs root
(`$IBTS_RUNS_DIR/<experiment>/<node id>`, default `~/.cache/ibts/runs`), logging to `log.txt`. The
trainer dies with its task (SIGKILL on the worker's death), and the trainers resume bit-identically from
their checkpoints, so a killed task leaves a run that the next sweep continues. A node that finished
writes `result.json` (its flags, the git commit, the budget, the wall time, its scores); the next sweep
skips it. Nodes that write into the zoo run on the sweep's own machine and refuse a dirty work tree.

One sweep runs an experiment at a time: a second one on the same runs folder exits with status 3 and
names the first (`<runs>/<experiment>/.sweep.lock`), whose trainers it would otherwise collide with.

Exit status: 0 when every selected node finished, 1 when one failed (its log named), 2 on a bad file, 3
when another sweep is running the experiment.
"""

from __future__ import annotations

import ctypes
import fcntl
import json
import logging
import math
import os
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Annotated, Any

import tyro
from tqdm import tqdm

from training.experiments import archive as archives
from training.experiments.budgets import budget_problems, budget_table
from training.experiments.experiment import RESULT_FILE, Experiment, ExperimentError, Node, load, select
from training.experiments.sweep_plan import (
    amount,
    env_steps,
    estimate,
    finished,
    fits_by,
    last_metrics,
    outdated_inputs,
    parse_until,
    ranked,
    read_json,
)
from training.tracking import dirty_paths, git_commit

TASK_FILE = "task.json"
"""Written by a node's task when its subprocess starts: pids, host, start time (what `--dry-run` and tests read)."""
LOG_FILE = "log.txt"
LOCK_FILE = ".sweep.lock"


@dataclass(frozen=True)
class SweepConfig:
    """Run the nodes of an experiments file (TOML) as Ray tasks; finished nodes are skipped, others resume."""

    file: tyro.conf.Positional[Annotated[str, tyro.conf.arg(metavar="FILE")]]
    """The experiments file, e.g. experiments/study.toml (docs/experiments.md)."""
    only: tuple[str, ...] = ()
    """Run only nodes matching these globs (a node id such as fcp/pipeline_3, a stage or a setting name), and
    the nodes they depend on."""
    address: str = ""
    """A Ray cluster to run on (ray.init(address=...), e.g. auto); empty: a local Ray with this machine's cores."""
    dry_run: bool = False
    """Print the graph (nodes, dependencies, commands, status) and run nothing."""
    cpus: int = 0
    """Cores of the local Ray [cores]; 0: all of this machine's."""
    retries: int = 0
    """Times Ray reruns a node whose worker died (the rerun resumes from the run's checkpoint)."""
    progress: bool = True
    """Show the progress bar (nodes done / running / waiting, env-steps/s)."""
    allow_unequal: bool = False
    """Run a file with equal_budgets = true although its budgets differ (say in the file why that is intended)."""
    until: str = ""
    """Start no node that is not expected to finish by then: HH:MM (the next such time) or an ISO date and time
    (e.g. a session's or a cluster allocation's end). A node's time comes from this experiment's finished nodes
    (as in --dry-run); one with nothing to go by starts. What is left is named, for a later sweep."""


class NodeError(RuntimeError):
    """A node could not run or its stage failed; the message names the node and its log."""


def is_current(node: Node, result: dict[str, Any]) -> bool:
    """Whether a result.json was written with the flags the file gives the node now (paths may have moved)."""
    return result.get("config") == node.flags


def status(node: Node, finished: set[str], archive: Path | None = None, nodes: dict[str, Node] | None = None) -> str:
    """A node's state in words, for `--dry-run` (with `nodes`, the graph: whether its inputs were redone since)."""
    result = read_json(node.run_dir / RESULT_FILE)
    if result is not None:
        if not is_current(node, result):
            return "done with other flags (delete its result.json to redo it)"
        outdated = outdated_inputs(node, nodes or {})
        return f"done before {', '.join(outdated)} ran again (delete its result.json to redo it)" if outdated \
            else "done"
    packed = archives.archived_result(archive, node) if archive is not None else None
    if packed is not None:
        return "archived: the sweep unpacks it" if is_current(node, packed) else \
            "archived with other flags (delete the archive to train it anew)"
    if node.marker and (node.run_dir / node.marker).exists():
        return "finished, result.json to write"
    row = last_metrics(node.run_dir)
    if row:
        return f"resumes after update {int(row.get('update', 0))} ({int(row.get('env_steps', 0)):,} env-steps)"
    waiting = [dep for dep in node.deps if dep not in finished]
    return f"waiting for {', '.join(waiting)}" if waiting else "ready"


def check_clean(node: Node, repo: Path, archive: Path | None = None) -> None:
    """Refuse to write into a zoo inside the work tree while the tree has changes.

    The zoo itself and the archive of finished nodes, which the sweep writes, do not count.
    """
    if node.zoo is None or not node.zoo.resolve().is_relative_to(repo.resolve()):
        return
    changes = dirty_paths(repo.resolve(), node.zoo, archive)
    if changes:
        shown = "; ".join(changes[:5]) + (f"; ... {len(changes) - 5} more" if len(changes) > 5 else "")
        raise NodeError(f"{node.id}: refusing to write into {node.zoo} from a dirty work tree; commit the changes "
                        f"first, so that what the zoo holds names the code that made it (git status: {shown})")


def check_resumable(node: Node) -> None:
    """Refuse to continue a run directory whose config.json was written with other flags."""
    info = read_json(node.run_dir / "config.json")
    if not info or not isinstance(info.get("config"), dict):
        return
    recorded = info["config"]
    differ = [f"{key} {recorded[key]!r} (file: {value!r})" for key, value in node.flags.items()
              if key in recorded and key != "progress" and recorded[key] != value]
    if differ:
        raise NodeError(f"{node.id}: {node.run_dir} holds a run with other flags: {', '.join(differ)}; move it away "
                        "to train anew")


def _die_with_parent() -> None:
    """Have the kernel SIGKILL this subprocess when its parent, the Ray worker, dies.

    So no trainer outlives its task, and a rerun never finds two trainers in one run directory.
    """
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG


def _mean(values: list[float]) -> float | None:
    finite = [v for v in values if not math.isnan(v)]
    return sum(finite) / len(finite) if finite else None


def scores(node: Node) -> dict[str, Any]:
    """What a finished node measured: final training scores, a VAE's or predictor's report, evaluations."""
    if node.stage == "gamma_vae":
        report = (read_json(node.run_dir / "vae.json") or {}).get("report", {})
        return {"heldout": report.get("heldout"), "heldout_team_accuracy": report.get("heldout_team_accuracy")}
    if node.stage == "predictor":
        meta = read_json(node.run_dir / "predictor.json") or {}
        return {"test_accuracy": meta.get("report", {}).get("test_accuracy"), "quality": meta.get("quality")}
    if node.stage == "ablation":
        return {name: r["mean"] for name, r in (read_json(node.run_dir / "ablation.json") or {}).items()}
    if node.stage == "heldout" or node.stage == "heldout_hproxy":
        assert node.zoo_target is not None
        name = node.id.rsplit("/", 1)[1]
        measured = (read_json(node.zoo_target) or {}).get(node.layout, {}).get(name, {})
        return {partner: _mean(values) for partner, values in measured.items()}
    if node.stage == "evaluate":
        partners = (read_json(node.run_dir / "evaluation.json") or {}).get("partners", {})
        return {partner: values["mean"] for partner, values in partners.items()}
    if node.stage in ("export", "distill"):
        assert node.stage == "distill" or node.zoo_target is not None
        bundle = node.zoo_target if node.zoo_target is not None else node.run_dir / "bundle"
        meta = read_json(bundle / "meta.json") or {}
        partners = meta.get("evaluation", {}).get("partners", {})
        evaluated = {p: _mean([r["score_mean"] for r in rows]) for p, rows in partners.items()}
        return {**evaluated, **({"distillation_heldout_accuracy": meta["distillation"].get("heldout_accuracy")}
                                if "distillation" in meta else {})}
    try:
        lines = (node.run_dir / "metrics.csv").read_text().splitlines()
    except OSError:
        return {}
    header = lines[0].split(",")
    tail = [dict(zip(header, line.split(","), strict=False)) for line in lines[-10:] if line != lines[0]]
    return {"final_score": _mean([float(row["score"]) for row in tail]),
            "env_steps_per_s": _mean([float(row["env_steps_per_s"]) for row in tail])}


def _run_stage(node: Node, repo: Path, use_gpu: bool) -> None:
    """Run the node's module as a subprocess (or copy a bundle), holding the run directory's lock."""
    if node.copy_from is not None:
        assert node.zoo_target is not None
        staging = node.zoo_target.with_name(node.zoo_target.name + ".sweep-tmp")
        shutil.rmtree(staging, ignore_errors=True)
        shutil.copytree(node.copy_from, staging)
        shutil.rmtree(node.zoo_target, ignore_errors=True)
        staging.rename(node.zoo_target)
        return
    argv = [sys.executable, "-m", node.module, *node.argv, *(["--device", "cuda"] if use_gpu else [])]
    if shutil.which("nice"):
        argv = ["nice", "-n", "10", *argv]
    lock = os.open(node.run_dir / LOCK_FILE, os.O_RDWR | os.O_CREAT)
    try:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise NodeError(f"{node.id}: another process holds {node.run_dir / LOCK_FILE} (a trainer of another "
                            "sweep?)") from None
        with (node.run_dir / LOG_FILE).open("a") as log:
            log.write(f"# {datetime.now(UTC).isoformat()} on {socket.gethostname()}: {shlex.join(argv)}\n")
            log.flush()
            # the trainer inherits the lock: it stays held for as long as the trainer lives; its log keeps the
            # traceback of a failure (training.cli), which a one-line error would drop
            env = {**os.environ, "PYTHONUNBUFFERED": "1", "IBTS_TRACEBACK": "1"}
            process = subprocess.Popen(argv, cwd=repo, stdout=log, stderr=subprocess.STDOUT, pass_fds=(lock,),
                                       preexec_fn=_die_with_parent, env=env)
            task = {"node": node.id, "trainer_pid": process.pid, "worker_pid": os.getpid(),
                    "host": socket.gethostname(), "started_at": time.time()}
            (node.run_dir / TASK_FILE).write_text(json.dumps(task) + "\n")
            code = process.wait()
    finally:
        os.close(lock)
    if code != 0:
        tail = (node.run_dir / LOG_FILE).read_text().splitlines()[-3:]
        raise NodeError(f"{node.id}: {node.module} exited with {code}; log {node.run_dir / LOG_FILE}: "
                        + " | ".join(tail))


def run_node(node: Node, repo: str, use_gpu: bool, archive: str | None = None) -> dict[str, Any]:
    """One node, as a Ray task (the sweep starts it once its dependencies finished).

    Runs the stage unless its finish marker is there already, then writes and returns result.json.
    """
    root = Path(repo)
    began = time.perf_counter()
    node.run_dir.mkdir(parents=True, exist_ok=True)
    check_clean(node, root, Path(archive) if archive else None)
    check_resumable(node)  # also for a finished run adopted into the node's folder
    if not (node.marker and (node.run_dir / node.marker).exists()):
        if node.lock is not None:
            node.lock.parent.mkdir(parents=True, exist_ok=True)
            with node.lock.open("a") as shared:  # runs that merge into one heldout.json take turns
                fcntl.flock(shared, fcntl.LOCK_EX)
                _run_stage(node, root, use_gpu)
        else:
            _run_stage(node, root, use_gpu)
    if node.marker and not (node.run_dir / node.marker).exists():
        raise NodeError(f"{node.id}: {node.module} exited without writing {node.marker}")
    took = time.perf_counter() - began
    done = read_json(node.run_dir / "done.json") or {}
    # the stage's own wall time (a trainer's over all its attempts), also when an earlier task ran it
    marked = (read_json(node.run_dir / node.marker) or {}) if node.marker else {}
    wall = done.get("wall_time", marked.get("wall_time_s"))
    result = {"node": node.id, "stage": node.stage, "setting": node.setting, "layout": node.layout,
              "replicate": node.replicate, "command": node.command, "device": "cuda" if use_gpu else "cpu",
              "deps": list(node.deps), "config": node.flags,
              "git_commit": git_commit(root, Path(archive) if archive else None),
              "budget_env_steps": node.budget_env_steps, "env_steps": env_steps(node, done),
              "wall_time_s": took if wall is None else wall, "task_seconds": took,
              "finished_at": datetime.now(UTC).isoformat(),
              "host": socket.gethostname(), "scores": scores(node)}
    path = node.run_dir / RESULT_FILE
    path.with_suffix(".tmp").write_text(json.dumps(result, indent=1) + "\n")
    path.with_suffix(".tmp").replace(path)
    return result


def describe(experiment: Experiment, nodes: list[Node]) -> str:
    """The graph as text: every node with its status, resources, dependencies and command."""
    done = {n.id for n in nodes if finished(n)}
    packed = {n.id for n in nodes if n.id not in done and experiment.archive is not None
              and is_current(n, archives.archived_result(experiment.archive, n) or {"config": None})}
    lines = [f"{experiment.name}: {len(nodes)} nodes, {len(done)} done"
             + (f", {len(packed)} more in the archive {experiment.archive}" if packed else "")
             + f"; runs in {experiment.runs}, zoo {experiment.zoo}"]
    holder = running_sweep(experiment)
    if holder is not None:
        lines.append(f"note: {_other_sweep(experiment, holder)}")
    for node in nodes:
        gpus = f", {node.gpus:g} GPU where there is one" if node.gpus else ""
        lines.append(f"{node.id}  [{status(node, done | packed, experiment.archive, experiment.nodes)}]  "
                     f"{node.cpus:g} CPU{gpus}")
        if node.deps:
            lines.append(f"    after: {', '.join(node.deps)}")
        lines.append(f"    $ {shlex.join(node.command)}")
    writers = [n for n in nodes if n.zoo is not None and n.zoo.resolve().is_relative_to(experiment.repo.resolve())
               and n.id not in done]
    changes = dirty_paths(experiment.repo.resolve(), experiment.zoo.resolve()) if writers else []
    if changes:
        lines.append(f"note: the work tree has {len(changes)} uncommitted change(s): the {len(writers)} nodes that "
                     "write into the zoo would refuse to run")
    todo = [node for node in nodes if node.id not in done | packed]
    if todo:
        core_s, unknown = estimate(experiment, todo)
        guess = f"{len(todo)} node(s) to run: about {amount(core_s)}, from the wall times of this experiment's " \
                f"{sum(finished(n) for n in experiment.nodes.values())} finished nodes"
        variants = [node for node in todo if node.variant is not None]
        if variants and len(variants) < len(todo):  # they run last (`ranked`): what the paper's rows still need
            extra, _ = estimate(experiment, variants)
            guess += f" ({amount(core_s - extra)} for the paper's methods, then {amount(extra)} for the variants)"
        if unknown:
            guess += f", and {len(unknown)} node(s) whose stage has not finished anywhere yet ({unknown[0]}, ...)"
        lines.append(guess)
    budgets = budget_table(experiment, {node.scope for node in nodes})
    return "\n".join(lines + ([budgets] if budgets else [])) + "\n"


def _postfix(experiment: Experiment, running: dict[str, Any], waiting: int, session: float) -> str:
    """The running / waiting counts and the running trainers' env-steps/s, for the progress bar."""
    started, speed = 0, 0.0
    for node_id in running:
        node = experiment.nodes[node_id]
        task = read_json(node.run_dir / TASK_FILE)
        if task and task.get("started_at", 0) >= session:
            started += 1
            speed += last_metrics(node.run_dir).get("env_steps_per_s", 0.0)
    return f"running {started}, waiting {waiting + len(running) - started}, {speed:,.0f} env-steps/s"


def execute(experiment: Experiment, nodes: list[Node], config: SweepConfig) -> int:
    """Run the unfinished nodes on Ray; 0 when all finished, 1 when any failed, 130 when interrupted.

    With an archive, the archived nodes are unpacked first and every finished node is packed (`sync`).
    """
    holder = _hold_experiment(experiment)
    if holder is None:
        other = _other_sweep(experiment, running_sweep(experiment) or {})
        sys.stderr.write(f"error: {other}; wait for it or stop it (kill <pid>: its trainers stop "
                         "with it and resume later), then rerun\n")
        return 3
    try:
        if experiment.archive is not None:
            sync(experiment, nodes)
        todo = [node for node in nodes if not finished(node)]
        sys.stderr.write(f"{experiment.name}: {len(nodes)} nodes, {len(nodes) - len(todo)} done, {len(todo)} to "
                         f"run (runs in {experiment.runs})\n")
        for node in nodes:
            outdated = outdated_inputs(node, experiment.nodes)
            if outdated:
                sys.stderr.write(f"warning: {node.id} is done, but {', '.join(outdated)} ran again since or will: it "
                                 f"keeps what the old inputs made; delete {node.run_dir / RESULT_FILE} to redo it\n")
        if not todo:
            return 0
        yield_as_niced()
        return _execute(experiment, todo, len(nodes), config)
    finally:
        os.close(holder)


def sync(experiment: Experiment, nodes: list[Node]) -> None:
    """Unpack the archived nodes this runs root lacks, then pack the finished nodes the archive lacks.

    An unreadable archive is named and left alone: its node trains as if it had none.
    """
    assert experiment.archive is not None
    for node in nodes:
        try:
            said = archives.unpack(experiment, experiment.archive, node)
        except archives.ArchiveError as error:
            said = f"warning: {error}; {node.id} trains anew, and is packed once that file is moved away"
        if said:
            sys.stderr.write(said + "\n")
    for node in nodes:
        _pack(experiment, node)


def _pack(experiment: Experiment, node: Node) -> None:
    """Pack a finished node into the experiment's archive (if it has one), saying so."""
    if experiment.archive is None:
        return
    written = archives.pack(experiment, experiment.archive, node, git_commit(experiment.repo, experiment.archive))
    if written is not None:
        tqdm.write(f"packed   {node.id} into {written} ({written.stat().st_size / 1e6:.1f} MB)", file=sys.stderr)


def yield_as_niced() -> bool:
    """Give this sweep's scheduling group its niceness, when the sweep leads a session of its own.

    With Linux's autogroup, processes compete group by group, one group per session, and `nice` only ranks
    processes within their group. A sweep detached with `setsid nice -n 19 ...` would then take half the
    cores from an interactive session however nice it is. So a sweep that leads its own session sets its
    group's niceness (`/proc/self/autogroup`) to its own; inside a shell's session it leaves the group
    alone, since the group holds the shell too. Returns whether it set it.
    """
    path = Path("/proc/self/autogroup")
    niceness = os.nice(0)
    if niceness <= 0 or os.getsid(0) != os.getpid() or not path.exists():
        return False
    try:
        path.write_text(f"{niceness}\n")
    except OSError:  # no autogroup, or not allowed: nice then works as usual
        return False
    return True


def _hold_experiment(experiment: Experiment) -> int | None:
    """Lock the experiment's runs folder for this sweep (its file descriptor), or None when another holds it."""
    experiment.runs.mkdir(parents=True, exist_ok=True)
    path = experiment.runs / LOCK_FILE
    fd = os.open(path, os.O_RDWR | os.O_CREAT)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return None
    # os.open's descriptors are not inherited: Ray's processes and the trainers do not hold this lock
    who = {"pid": os.getpid(), "host": socket.gethostname(), "started": datetime.now(UTC).isoformat(timespec="seconds"),
           "command": shlex.join(["python", "-m", "training.experiments.sweep", *sys.argv[1:]])}
    os.ftruncate(fd, 0)
    os.pwrite(fd, (json.dumps(who) + "\n").encode(), 0)
    return fd


def running_sweep(experiment: Experiment) -> dict[str, Any] | None:
    """Who holds the experiment's lock (pid, host, start, command), or None when no sweep runs it."""
    path = experiment.runs / LOCK_FILE
    return (read_json(path) or {}) if archives.held(path) else None


def _other_sweep(experiment: Experiment, other: dict[str, Any]) -> str:
    """The running sweep in words, from what `running_sweep` read of its lock file."""
    return (f"another sweep is running {experiment.name} (pid {other.get('pid', '?')} on {other.get('host', '?')} "
            f"since {other.get('started', '?')}: {other.get('command', '?')})")


def _execute(experiment: Experiment, todo: list[Node], total: int, config: SweepConfig) -> int:
    import ray
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    session = time.time()
    if config.address:
        ray.init(address=config.address, logging_level=logging.WARNING, log_to_driver=False)
    else:
        # "local": a Ray of its own, not one that `ray start` left running on this machine
        ray.init(address="local", num_cpus=config.cpus or os.cpu_count(), include_dashboard=False,
                 logging_level=logging.WARNING, log_to_driver=False)
    try:
        has_gpu = ray.cluster_resources().get("GPU", 0) > 0
        here = NodeAffinitySchedulingStrategy(ray.get_runtime_context().get_node_id(), soft=False)
        task = ray.remote(run_node)

        def submit(node: Node) -> Any:
            use_gpu = bool(node.gpus) and has_gpu
            options: dict[str, Any] = {"num_cpus": node.cpus, "num_gpus": node.gpus if use_gpu else 0,
                                       "max_retries": config.retries, "name": node.id}
            if node.zoo is not None:  # the zoo is this checkout's: write it from this machine
                options["scheduling_strategy"] = here
            archive = str(experiment.archive) if experiment.archive is not None else None
            return task.options(**options).remote(node, str(experiment.repo), use_gpu, archive)

        fits = fits_by(experiment, parse_until(config.until)) if config.until else None
        return _run_queue(experiment, todo, total, submit, lambda: ray.cluster_resources().get("CPU", 0.0),
                          session, config.progress, lambda node: _pack(experiment, node), fits)
    except KeyboardInterrupt:
        sys.stderr.write("interrupted: the trainers stop with their tasks; rerun the sweep to resume\n")
        return 130
    finally:
        ray.shutdown()


def _run_queue(experiment: Experiment, todo: list[Node], total: int, submit: Any, cores: Any, session: float,
               progress: bool, on_done: Any = None, fits: Any = None) -> int:
    """Start the best ready nodes (`ranked`) while the cluster has cores for them, report each as it ends.

    A node is ready when its dependencies finished; it is skipped when one of them failed. `submit(node)`
    starts its task, `cores()` says how many the cluster has and `on_done(node)` follows each success. When
    nothing runs, the best ready node starts even if it asks for more cores than there are (Ray then says why
    it waits). A ready node for which `fits(node)` gives a reason (`--until`: it would not finish in time)
    is left for a later sweep, with what depends on it, and the next best node may start instead. The exit
    status: 1 when a node failed, else 0.
    """
    import ray

    waiting = ranked(experiment, todo)
    unfinished = {node.id for node in todo}
    running: dict[str, Any] = {}
    failed: list[str] = []
    later: list[str] = []
    # on a terminal the bar redraws in place; into a log file each redraw is a new line, so it redraws once a minute
    tty = sys.stderr.isatty()
    bar = tqdm(total=total, initial=total - len(todo), unit="node", desc=experiment.name, disable=not progress,
               file=sys.stderr, mininterval=0.1 if tty else 60.0)
    while waiting or running:
        free = cores() - sum(experiment.nodes[node_id].cpus for node_id in running)
        left = len(waiting)
        for node in list(waiting):
            blocked = [dep for dep in node.deps if dep in failed]
            deferred = [dep for dep in node.deps if dep in later]
            if blocked:  # `waiting` is ranked, not topological: a dependent seen first is skipped next round
                waiting.remove(node)
                failed.append(node.id)
                tqdm.write(f"skipped  {node.id}: {blocked[0]} failed", file=sys.stderr)
            elif deferred:
                waiting.remove(node)
                later.append(node.id)
            elif all(dep not in unfinished for dep in node.deps) and (node.cpus <= free or not running):
                why = fits(node) if fits is not None else None
                waiting.remove(node)
                if why:
                    later.append(node.id)
                    tqdm.write(f"later    {node.id}: {why}", file=sys.stderr)
                    continue
                running[node.id] = submit(node)
                free -= node.cpus
        if not running:  # nodes were skipped or left, and their dependents follow in the next round
            if waiting:
                assert len(waiting) < left, f"no node can start: {[n.id for n in waiting]}"
            continue
        ready, _ = ray.wait(list(running.values()), num_returns=1, timeout=1.0)
        for node_id in [i for i, ref in running.items() if ref in ready]:
            ref = running.pop(node_id)
            try:
                ray.get(ref)
                unfinished.discard(node_id)
                bar.update(1)
                tqdm.write(f"done     {node_id}", file=sys.stderr)
                if on_done is not None:
                    on_done(experiment.nodes[node_id])
            except ray.exceptions.RayError as error:
                failed.append(node_id)
                cause = getattr(error, "cause", None) or error
                tqdm.write(f"failed   {node_id}: {str(cause).strip().splitlines()[-1][:500]}", file=sys.stderr)
        bar.set_postfix_str(_postfix(experiment, running, len(waiting), session), refresh=tty)
    bar.set_postfix_str(f"{len(todo) - len(failed) - len(later)} run, {len(failed)} did not finish")
    bar.close()
    if later:
        sys.stderr.write(f"{len(later)} node(s) left for a later sweep, as they would not finish in time: "
                         f"{', '.join(later[:5])}{', ...' if len(later) > 5 else ''}\n")
    if failed:
        sys.stderr.write(f"{len(failed)} node(s) did not finish: {', '.join(failed)}; rerun to resume them\n")
    return 1 if failed else 0


def main(argv: list[str] | None = None) -> int:
    config = tyro.cli(SweepConfig, args=argv)
    if config.until:
        try:
            parse_until(config.until)
        except ValueError as error:
            sys.stderr.write(f"error: {error}\n")
            return 2
    try:
        experiment = load(config.file)
        nodes = select(experiment, config.only)
    except ExperimentError as error:
        sys.stderr.write(f"error: {error}\n")
        return 2
    problems = budget_problems(experiment) if experiment.equal_budgets else []
    if problems:
        what = "warning" if config.allow_unequal else "error"
        sys.stderr.write(f"{what}: {config.file} says equal_budgets = true, but:\n"
                         + "".join(f"  {problem}\n" for problem in problems))
        if not config.allow_unequal:
            sys.stderr.write("pass --allow-unequal if that is intended\n")
            return 2
    if config.dry_run:
        sys.stdout.write(describe(experiment, nodes))
        return 0
    return execute(experiment, nodes, config)


if __name__ == "__main__":
    from training.experiments.sweep import (
        main as sweep_main,  # Ray pickles tasks by reference to training.experiments.sweep, not __main__
    )

    sys.exit(sweep_main())
