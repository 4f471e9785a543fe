"""Finished nodes packed into an archive and unpacked under a fresh runs root (`training.experiments.archive`)."""

import dataclasses
import fcntl
import json
import os
import shutil
import subprocess
import sys
import tarfile
from pathlib import Path

import pytest
import torch

from tests.training.tiny import tiny_toml
from training.algorithms.best_response import fcp_middle
from training.algorithms.loop import ACTORS_ONLY
from training.experiments import archive as archives
from training.experiments.experiment import ExperimentError, parse
from training.experiments.sweep import main, sync

ROOT = Path(__file__).resolve().parents[2]
POOL, FCP = "sp/forced_coordination/seed0", "fcp/forced_coordination/seed0"


def _toml(archive: Path) -> str:
    # a pool of 20 updates with a snapshot every 2: 11 snapshots, of which FCP takes at most 2 + 4 teams
    return f'archive = "{archive}"\n' + tiny_toml() + "\n[settings.forced_coordination.sp]\ntotal_env_steps = 4000\n"


def _sweep(file: Path, runs: Path, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "IBTS_RUNS_DIR": str(runs)}
    env.pop("RAY_ADDRESS", None)
    return subprocess.run([sys.executable, "-m", "training.experiments.sweep", str(file), "--no-progress", "--cpus",
                           "2", *args],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)


def _names(path: Path) -> set[str]:
    with tarfile.open(path, "r:xz") as tar:
        return set(tar.getnames())


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the trainer's death signal is Linux's")
def test_a_fresh_runs_root_goes_on_from_the_archive_as_if_the_runs_were_there(tmp_path):
    pytest.importorskip("ray")
    archive, file = tmp_path / "archive", tmp_path / "tiny.toml"
    file.write_text(_toml(archive))
    first = _sweep(file, tmp_path / "a", "--only", "fcp")
    assert first.returncode == 0, first.stderr
    assert f"packed   {POOL} into {archive / POOL}.tar.xz" in first.stderr and f"packed   {FCP}" in first.stderr

    # the pool's archive: the finished run, less the machine's files and the snapshots FCP does not take
    pool_run = tmp_path / "a" / "tiny" / POOL
    snapshots = sorted((pool_run / "snapshots").glob("update_*.pt"))
    loaded = [torch.load(p, weights_only=False) for p in snapshots]
    taken = {0, len(snapshots) - 1} | {fcp_middle(loaded, team) for team in range(4)}
    members = _names(archive / f"{POOL}.tar.xz")
    assert {m for m in members if m.startswith("snapshots/")} == {f"snapshots/{snapshots[i].name}" for i in taken}
    assert len(snapshots) == 11 and len(taken) < len(snapshots)
    assert {"checkpoint.pt", "config.json", "done.json", "metrics.csv", "result.json", ".archive.json"} <= members
    assert not members & {".sweep.lock", "task.json"}
    assert not any(m.startswith("snapshots") for m in _names(archive / f"{FCP}.tar.xz"))  # nothing reads them

    # a new machine: only the pool is archived; FCP trains from the unpacked pool as it did from the full one
    (archive / f"{FCP}.tar.xz").unlink()
    second = _sweep(file, tmp_path / "b", "--only", "fcp")
    assert second.returncode == 0, second.stderr
    assert f"unpacked {POOL} from {archive / POOL}.tar.xz" in second.stderr
    assert "2 nodes, 1 done, 1 to run" in second.stderr and f"packed   {FCP}" in second.stderr
    moved = tmp_path / "b" / "tiny" / POOL
    assert json.loads((moved / "config.json").read_text())["config"]["run_dir"] == str(moved)
    assert set(torch.load(moved / "checkpoint.pt", weights_only=False)) == {"actors", "counters", ACTORS_ONLY}
    result = json.loads((moved / "result.json").read_text())
    assert str(moved) in result["command"] and str(pool_run) not in result["command"]
    assert result == json.loads((pool_run / "result.json").read_text()) | {"command": result["command"]}
    trained = [torch.load(root / "tiny" / FCP / "checkpoint.pt", weights_only=False)["actors"]
               for root in (tmp_path / "a", tmp_path / "b")]
    assert trained[0].keys() == trained[1].keys()
    assert all(torch.equal(trained[0][key], trained[1][key]) for key in trained[0])

    third = _sweep(file, tmp_path / "b", "--only", "fcp")
    assert third.returncode == 0 and "2 nodes, 2 done, 0 to run" in third.stderr, third.stderr
    assert "packed" not in third.stderr and "unpacked" not in third.stderr


def test_a_checkpoint_cut_to_its_actors_serves_its_readers_and_refuses_to_resume(tmp_path):
    """What an archive keeps of a finished trainer's checkpoint: the actors bit for bit, the counters."""
    from agents.specs import load_agent
    from training.algorithms.mappo import PRESETS, train
    from training.evaluation.fair_eval import write_policy

    config = dataclasses.replace(PRESETS["smoke"][1], run_dir=str(tmp_path / "run"), mep_lambda=0.01,
                                 influence_lambda=1.0)
    train(config)
    checkpoint = tmp_path / "run" / "checkpoint.pt"
    full, size = torch.load(checkpoint, weights_only=False), checkpoint.stat().st_size
    checkpoint.write_bytes(archives.actors_only(checkpoint))
    cut = torch.load(checkpoint, weights_only=False)
    assert set(cut) == {"actors", "counters", ACTORS_ONLY} and cut["counters"] == full["counters"]
    assert cut["actors"].keys() == full["actors"].keys()
    assert all(torch.equal(cut["actors"][key], full["actors"][key]) for key in full["actors"])
    assert checkpoint.stat().st_size < size / 2  # the influence model and the optimizer state are the bulk
    load_agent(str(write_policy(tmp_path / "run", "sp", 0, tmp_path / "policy")))  # a reader takes the actors
    with pytest.raises(ValueError, match="holds only a finished run's actors"):
        train(config)


@pytest.fixture
def tiny(tmp_path):
    return parse(_toml(tmp_path / "archive"), tmp_path / "tiny.toml", runs=tmp_path / "runs")


def _finish(node, text: str = "trained") -> None:
    node.run_dir.mkdir(parents=True)
    (node.run_dir / "weights.txt").write_text(text)
    (node.run_dir / "result.json").write_text(json.dumps({"config": node.flags}))


def test_an_archived_node_is_unpacked_over_an_unfinished_run_which_is_moved_aside(tiny, tmp_path, capsys,
                                                                                  monkeypatch):
    node = tiny.nodes[FCP]
    _finish(node)
    assert archives.pack(tiny, tiny.archive, node, "abc") == tiny.archive / f"{FCP}.tar.xz"
    assert archives.pack(tiny, tiny.archive, node, "abc") is None  # packed once
    other = tiny.nodes[POOL]
    _finish(dataclasses.replace(other, flags={**other.flags, "teams": 9}))
    assert archives.pack(tiny, tiny.archive, other, "abc") is None  # finished with other flags: not this node
    manifest = archives.read_member(tiny.archive / f"{FCP}.tar.xz", archives.MANIFEST)
    assert manifest["node"] == FCP and manifest["git_commit"] == "abc"

    (node.run_dir / "result.json").unlink()
    (node.run_dir / "weights.txt").write_text("half trained")  # a run part way through
    (tmp_path / "tiny.toml").write_text(_toml(tiny.archive))
    monkeypatch.setenv("IBTS_RUNS_DIR", str(tmp_path / "runs"))
    assert main([str(tmp_path / "tiny.toml"), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert f"{FCP}  [archived: the sweep unpacks it]" in out
    assert "1 done, 1 more in the archive" in out  # the pool is done, with other flags

    said = archives.unpack(tiny, tiny.archive, node)
    assert said is not None and said.startswith(f"unpacked {FCP}") and ".partial-" in said
    assert (node.run_dir / "weights.txt").read_text() == "trained" and (node.run_dir / "result.json").exists()
    aside = [p for p in node.run_dir.parent.iterdir() if ".partial-" in p.name]
    assert len(aside) == 1 and (aside[0] / "weights.txt").read_text() == "half trained"
    assert not (node.run_dir / archives.MANIFEST).exists()
    assert archives.unpack(tiny, tiny.archive, node) is None  # finished here: left alone


def test_an_archive_that_does_not_fit_its_node_is_left_alone_and_named(tiny, capsys):
    node = tiny.nodes[FCP]
    _finish(node)
    archives.pack(tiny, tiny.archive, node, "abc")
    path = tiny.archive / f"{FCP}.tar.xz"
    shutil.rmtree(node.run_dir)

    other_flags = dataclasses.replace(node, flags={**node.flags, "epochs": 9})
    said = archives.unpack(tiny, tiny.archive, other_flags)
    assert said is not None and "other flags" in said and str(path) in said and not node.run_dir.exists()

    node.run_dir.mkdir(parents=True)
    lock = os.open(node.run_dir / ".sweep.lock", os.O_RDWR | os.O_CREAT)
    fcntl.flock(lock, fcntl.LOCK_EX)  # a trainer runs there
    try:
        said = archives.unpack(tiny, tiny.archive, node)
        assert said is not None and "a trainer is running" in said and not (node.run_dir / "result.json").exists()
    finally:
        os.close(lock)

    pool = tiny.nodes[POOL]
    (tiny.archive / POOL).parent.mkdir(parents=True)
    path.rename(tiny.archive / f"{POOL}.tar.xz")  # FCP's archive under the pool's name
    with pytest.raises(archives.ArchiveError, match=f"packed from node '{FCP}', not '{POOL}'"):
        archives.unpack(tiny, tiny.archive, pool)

    (tiny.archive / f"{POOL}.tar.xz").write_bytes(b"not an archive")
    sync(tiny, [pool])
    err = capsys.readouterr().err
    assert f"warning: {tiny.archive / POOL}.tar.xz: not a node archive" in err and f"{POOL} trains anew" in err
    assert not (pool.run_dir / "result.json").exists()
    assert (tiny.archive / f"{POOL}.tar.xz").read_bytes() == b"not an archive"  # nothing stored is overwritten


def test_the_archive_key_must_name_a_folder(tmp_path):
    with pytest.raises(ExperimentError, match=r"archive = 3, expected a folder"):
        parse("archive = 3\n" + tiny_toml(), tmp_path / "t.toml", runs=tmp_path)
    experiment = parse('archive = "results/x"\n' + tiny_toml(), tmp_path / "t.toml", runs=tmp_path)
    assert experiment.archive == ROOT / "results" / "x"
    assert parse(tiny_toml(), tmp_path / "t.toml", runs=tmp_path).archive is None


def test_every_committed_archive_is_a_finished_node_of_its_file_with_the_flags_it_gives_now(tmp_path):
    """results/fair/runs: what a fresh machine unpacks is what experiments/fair.toml describes."""
    fair = parse((ROOT / "experiments" / "fair.toml").read_text(), ROOT / "experiments" / "fair.toml",
                 runs=tmp_path)
    assert fair.archive == ROOT / "results" / "fair" / "runs"
    packed = sorted(fair.archive.rglob(f"*{archives.SUFFIX}"))
    by_path = {archives.path_of(fair.archive, node): node for node in fair.nodes.values()}
    for path in packed:
        assert path in by_path, f"{path} names no node of experiments/fair.toml"
        node = by_path[path]
        assert archives.read_member(path, archives.MANIFEST)["node"] == node.id
        result = archives.read_member(path, "result.json")
        assert result["node"] == node.id and result["config"] == node.flags, path
