"""Run bookkeeping shared by every trainer: run directory, resolved config, git commit, metrics CSV."""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import subprocess
from pathlib import Path
from typing import Any


def runs_root() -> Path:
    """Where runs live: `$IBTS_RUNS_DIR`, else the user cache (`~/.cache/ibts/runs`), outside any checkout."""
    if os.environ.get("IBTS_RUNS_DIR"):
        return Path(os.environ["IBTS_RUNS_DIR"]).expanduser().resolve()
    return Path(os.environ.get("XDG_CACHE_HOME") or "~/.cache").expanduser() / "ibts" / "runs"


def _git(repo: Path | None, *args: str) -> str | None:
    """A git command's output in `repo` (the current directory when None), or None outside git."""
    try:
        return subprocess.run(["git", *(["-C", str(repo)] if repo is not None else []), *args], capture_output=True,
                              text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None


def head(repo: Path | None = None) -> str | None:
    """The commit checked out in `repo` (or the current directory), or None outside git."""
    out = _git(repo, "rev-parse", "HEAD")
    return out.strip() if out is not None else None


def toplevel(repo: Path | None = None) -> Path | None:
    """The root of the work tree holding `repo` (or the current directory), or None outside git."""
    out = _git(repo, "rev-parse", "--show-toplevel")
    return Path(out.strip()) if out is not None else None


def dirty_paths(repo: Path, *exclude: Path | None, untracked: bool = True) -> list[str]:
    """`git status --porcelain` lines of the work tree at `repo`, less the `exclude` folders in it; [] outside git.

    The excluded folders are what the caller writes itself (a zoo, an archive, a results folder); untracked files
    count unless `untracked` is False.
    """
    repo = repo.resolve()
    inside = [path.resolve() for path in exclude if path is not None and path.resolve().is_relative_to(repo)]
    pathspec = ["--", ".", *(f":(exclude){path.relative_to(repo)}" for path in inside)]
    out = _git(repo, "status", "--porcelain", *([] if untracked else ["--untracked-files=no"]), *pathspec)
    return [line for line in (out or "").splitlines() if line.strip()]


def git_commit(repo: Path | None = None, *exclude: Path | None) -> str:
    """The commit, with `-dirty` when the work tree has changes outside `exclude`, or "unknown" outside git."""
    commit = head(repo)
    if commit is None:
        return "unknown"
    return commit + ("-dirty" if dirty_paths(repo or Path.cwd(), *exclude) else "")


def write_config(run_dir: Path, config: Any, **extra: Any) -> None:
    """Write the resolved config (and git commit, seed, ...) as `config.json` beside the checkpoints."""
    run_dir.mkdir(parents=True, exist_ok=True)
    payload = {"config": dataclasses.asdict(config), "git_commit": git_commit(), **extra}
    (run_dir / "config.json").write_text(json.dumps(payload, indent=2, default=str) + "\n")


class MetricsLog:
    """Append-only CSV of one row per update; on resume, rows past the checkpoint are dropped."""

    def __init__(self, path: Path, keep_updates: int | None = None) -> None:
        self.path = path
        if keep_updates is not None and path.exists():
            with path.open() as handle:
                rows = list(csv.DictReader(handle))
            kept = [row for row in rows if int(row["update"]) <= keep_updates]
            self._rewrite(kept)
        elif keep_updates is None and path.exists():
            path.unlink()

    def _rewrite(self, rows: list[dict[str, str]], fieldnames: list[str] | None = None) -> None:
        if not rows and fieldnames is None:
            self.path.unlink(missing_ok=True)
            return
        with self.path.open("w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=fieldnames or list(rows[0]), restval="")
            writer.writeheader()
            writer.writerows(rows)

    def append(self, row: dict[str, float | int]) -> None:
        """Add one row; new columns (a run resumed by a newer trainer) widen the file, a missing one reads as nan."""
        fields, is_new = list(row), not self.path.exists()
        if not is_new:
            with self.path.open() as handle:
                reader = csv.DictReader(handle)
                header = list(reader.fieldnames or [])
                old = list(reader) if any(name not in header for name in fields) else None
            if old is not None:
                header += [name for name in fields if name not in header]
                self._rewrite(old, header)
            fields = header
        with self.path.open("a", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=fields, restval="")
            if is_new:
                writer.writeheader()
            writer.writerow(row)


def read_metrics(path: Path) -> list[dict[str, float]]:
    """The metrics CSV as rows of floats."""
    with path.open() as handle:
        return [{key: float(value) if value != "" else float("nan") for key, value in row.items()}
                for row in csv.DictReader(handle)]
