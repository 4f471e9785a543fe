"""Run bookkeeping shared by every trainer: run directory, resolved config, git commit, metrics CSV."""

from __future__ import annotations

import csv
import dataclasses
import json
import subprocess
from pathlib import Path
from typing import Any


def git_commit() -> str:
    """The current commit (with `-dirty` when the tree has changes), or "unknown" outside git."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain"], capture_output=True, text=True, check=True).stdout
        return head + ("-dirty" if dirty.strip() else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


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
