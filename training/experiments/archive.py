"""Finished nodes packed into the checkout, so that a sweep's work outlives the machine it ran on.

An experiments file with `archive = "results/fair/runs"` has the sweep pack every node it finishes into
`<archive>/<node id>.tar.xz`, from which a sweep on a fresh machine (a new runs root) unpacks it again before
it starts anything: the node then counts as finished, and what depends on it trains from it. Committing the
archive is what carries the work from one machine to the next; the runs root carries it only while the
machine is kept (docs/experiments.md, "Archived nodes").

A packed node is its run directory as it finished, less what is only this machine's (`.sweep.lock`, `task.json`)
and less the snapshots no dependent reads: a pool keeps its snapshots only when an FCP node trains on it, and
then only those FCP takes (the first, the last and every team's middle one,
`training.algorithms.best_response.fcp_middle`). A trainer's checkpoint.pt keeps its actors and counters only, as every
reader of a finished run's checkpoint takes its actors; the critics, optimizer state, environments and an IBTS
pool's influence model are what only resuming the run would read (an FC-3 IBTS pool's checkpoint: 8.1 MB, its
actors 0.65 MB). A run that a dependent starts from (`--init-from`, IBTS's shared warm-up) keeps its critics
too, as the dependent copies them. Such a checkpoint is marked (`training.algorithms.loop.ACTORS_ONLY`), and a trainer
refuses to resume from it. Nodes that write into a zoo are not packed; the zoo is their artefact. The packed run
keeps its absolute paths (a teacher's config.json names its pool and predictor); unpacked under another runs
root, the JSON files have the old root replaced by the new one.
"""

from __future__ import annotations

import fcntl
import io
import json
import os
import shutil
import tarfile
import tempfile
import time
from pathlib import Path
from typing import Any

import torch

from overcooked.layouts import get_layout
from training.algorithms.best_response import fcp_middle
from training.algorithms.loop import ACTORS_ONLY, CHECKPOINT_FILE
from training.experiments.nodes import RESULT_FILE, Experiment, Node

SUFFIX = ".tar.xz"
MANIFEST = ".archive.json"
"""The member that says which node, runs folder and commit the archive was packed from."""
LOCAL_FILES = frozenset({".sweep.lock", "task.json"})
"""A run directory's files that belong to the machine it ran on (the sweep's lock and its task's pids)."""


class ArchiveError(RuntimeError):
    """An archive could not be read or does not belong to its node; the message names the file."""


def path_of(archive: Path, node: Node) -> Path:
    """Where a node's archive lives: `<archive>/<node id>.tar.xz`."""
    return archive / f"{node.id}{SUFFIX}"


def _dependents(experiment: Experiment, node: Node) -> list[Node]:
    return [other for other in experiment.nodes.values() if node.id in other.deps]


def _reads_snapshots(node: Node) -> bool:
    """Whether a node trains against FCP's pool of snapshots (`training.algorithms.best_response --method fcp`)."""
    argv = list(node.argv)
    if node.module != "training.algorithms.best_response" or "--method" not in argv[:-1]:
        return False
    return argv[argv.index("--method") + 1] == "fcp"


def kept_snapshots(experiment: Experiment, node: Node) -> set[str]:
    """The names of the snapshots a node's dependents read: FCP's picks when an FCP node trains on the run."""
    folder = node.run_dir / "snapshots"
    if not folder.is_dir() or not any(_reads_snapshots(d) for d in _dependents(experiment, node)):
        return set()
    paths = sorted(folder.glob("update_*.pt"))
    loaded = [torch.load(p, weights_only=False) for p in paths]
    teams = loaded[0]["actors"]["weights.0"].shape[0] // get_layout(node.layout).n_agents  # all the run has
    picks = {0, len(paths) - 1} | {fcp_middle(loaded, team) for team in range(teams)}
    return {paths[i].name for i in picks}


def members(experiment: Experiment, node: Node) -> list[Path]:
    """The files of a finished node's run directory that its archive holds, relative to the directory."""
    snapshots = kept_snapshots(experiment, node)
    kept = []
    for path in sorted(node.run_dir.rglob("*")):
        relative = path.relative_to(node.run_dir)
        if not path.is_file() or relative.name in LOCAL_FILES and len(relative.parts) == 1:
            continue
        if relative.parts[0] == "snapshots" and relative.name not in snapshots:
            continue
        kept.append(relative)
    return kept


def packable(node: Node) -> bool:
    """Whether a node is packed when it finishes: every node except those writing into a zoo."""
    return node.zoo_target is None and node.copy_from is None


def pack(experiment: Experiment, archive: Path, node: Node, commit: str) -> Path | None:
    """Write a finished node's archive unless it has one; returns the archive written, else None.

    A node whose result.json was made with other flags than the file now gives is not packed (the sweep
    does not redo it, but it is not the node the file describes).
    """
    target = path_of(archive, node)
    if target.exists() or not packable(node):
        return None
    try:
        result = json.loads((node.run_dir / RESULT_FILE).read_text())
    except (OSError, ValueError):
        return None
    if result.get("config") != node.flags:
        return None
    target.parent.mkdir(parents=True, exist_ok=True)
    manifest = {"node": node.id, "runs": str(experiment.runs), "git_commit": commit,
                "packed_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    partial = target.with_name(target.name + ".tmp")
    with tarfile.open(partial, "w:xz") as tar:  # the manifest and result.json first: `read_member` stops there
        _add_bytes(tar, MANIFEST, (json.dumps(manifest, indent=1) + "\n").encode())
        for relative in sorted(members(experiment, node), key=lambda path: str(path) != RESULT_FILE):
            if str(relative) == CHECKPOINT_FILE:
                _add_bytes(tar, CHECKPOINT_FILE, actors_only(node.run_dir / CHECKPOINT_FILE,
                                                             critics=started_from(experiment, node)))
            else:
                tar.add(node.run_dir / relative, arcname=str(relative), recursive=False)
    partial.replace(target)
    return target


def started_from(experiment: Experiment, node: Node) -> bool:
    """Whether a dependent of the node starts from its weights (`--init-from` its run), critics included."""
    def starts_from(argv: list[str]) -> str | None:
        return argv[argv.index("--init-from") + 1] if "--init-from" in argv[:-1] else None

    return any(starts_from(list(d.argv)) == str(node.run_dir) for d in _dependents(experiment, node))


def actors_only(checkpoint: Path, critics: bool = False) -> bytes:
    """A finished trainer's checkpoint cut down to what its readers take: its actors and counters.

    `critics`: keep the critics too (a run that a dependent starts from, `started_from`).
    """
    payload = torch.load(checkpoint, weights_only=False)
    keys = ("actors", "critics", "counters") if critics else ("actors", "counters")
    kept = {key: payload[key] for key in keys if key in payload} | {ACTORS_ONLY: True}
    buffer = io.BytesIO()
    torch.save(kept, buffer)
    return buffer.getvalue()


def _add_bytes(tar: tarfile.TarFile, name: str, data: bytes) -> None:
    info = tarfile.TarInfo(name)
    info.size, info.mtime = len(data), int(time.time())
    tar.addfile(info, io.BytesIO(data))


def read_member(path: Path, name: str) -> dict[str, Any]:
    """A JSON member of an archive (its manifest, or the node's result.json)."""
    try:
        with tarfile.open(path, "r:xz") as tar:
            for member in tar:  # in order, without reading the whole archive's headers first
                handle = tar.extractfile(member) if member.name == name else None
                if handle is not None:
                    return json.loads(handle.read())
    except (OSError, tarfile.TarError, EOFError, ValueError) as error:
        raise ArchiveError(f"{path}: not a node archive with a readable {name} ({error})") from None
    raise ArchiveError(f"{path}: not a node archive with a readable {name} (it has no such member)")


def archived_result(archive: Path, node: Node) -> dict[str, Any] | None:
    """The result.json in a node's archive, or None when the node has no archive (or an unreadable one)."""
    path = path_of(archive, node)
    if not path.exists():
        return None
    try:
        return read_member(path, RESULT_FILE)
    except ArchiveError:
        return None


def unpack(experiment: Experiment, archive: Path, node: Node) -> str | None:
    """Restore a node from its archive when its run directory has not finished; returns what was done, in words.

    Returns None when there is nothing to do (no archive, or the node finished here). An archive whose
    result was made with other flags than the file now gives the node is left alone, and so is a node
    whose run directory a trainer holds. A run directory part way through is moved aside, not deleted.

    Raises:
        ArchiveError: the archive is unreadable or names another node.
    """
    path = path_of(archive, node)
    if not path.exists() or (node.run_dir / RESULT_FILE).exists():
        return None
    manifest = read_member(path, MANIFEST)
    if manifest.get("node") != node.id:
        raise ArchiveError(f"{path}: packed from node {manifest.get('node')!r}, not {node.id!r}")
    result = read_member(path, RESULT_FILE)
    if result.get("config") != node.flags:
        return f"not unpacked {node.id}: {path} was made with other flags (delete it to train the node anew)"
    if held(node.run_dir / ".sweep.lock"):
        return f"not unpacked {node.id}: a trainer is running in {node.run_dir}"
    node.run_dir.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=node.run_dir.name + ".unpacking-", dir=node.run_dir.parent))
    try:
        with tarfile.open(path, "r:xz") as tar:
            tar.extractall(staging, filter="data")
    except (OSError, tarfile.TarError, EOFError) as error:
        shutil.rmtree(staging, ignore_errors=True)
        raise ArchiveError(f"{path}: cannot unpack it ({error})") from None
    (staging / MANIFEST).unlink()
    old_runs = manifest.get("runs")
    if old_runs and old_runs != str(experiment.runs):
        _move_root(staging, old_runs, str(experiment.runs))
    said = f"unpacked {node.id} from {path}"
    if node.run_dir.exists():
        aside = node.run_dir.with_name(f"{node.run_dir.name}.partial-{time.strftime('%Y%m%dT%H%M%S')}")
        node.run_dir.rename(aside)
        said += f" (the unfinished run that was there is now {aside})"
    staging.rename(node.run_dir)
    return said


def held(lock: Path) -> bool:
    """Whether a process holds this lock file (a sweep its experiment's, a trainer its run directory's)."""
    if not lock.exists():
        return False
    fd = os.open(lock, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)
    return False


def _move_root(folder: Path, old: str, new: str) -> None:
    """Replace the runs folder a packed run's JSON files name (its own and its dependencies' paths)."""
    for path in folder.rglob("*.json"):
        text = path.read_text()
        moved = text
        for end in ("/", '"'):  # the folder itself, or a path below it
            moved = moved.replace(json.dumps(old)[1:-1] + end, json.dumps(new)[1:-1] + end)
        if moved != text:
            path.write_text(moved)
