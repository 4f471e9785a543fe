"""The study dataset release: write it from plain records, read it, verify it from its files alone.

The reader and the format are `study.release_format`, the checks `study.release_verify`; this module writes a
release and is the command line, and keeps the names other code imports from it (`read_release`, ...).

`python -m study.release verify DIR` replays every game from grid + rules + actions and checks every stored
snapshot, reward and score, the manifest's hashes, the counts per design cell and the de-identification rules;
it exits 0 only when everything holds and otherwise names the first failure (file, game, step, field).
The server turns a study run's database rows into `ReleaseRecords` (`server/release.py`); this module reads
only files. Columns: `study/release_schema.py`; the contract other code relies on: `docs/release.md`.
"""

from __future__ import annotations

import argparse
import gzip
import json
import re
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from overcooked.snapshot import to_snapshot
from overcooked.state import reset
from study.release_docs import write_documents
from study.release_format import (
    FORMAT,
    FORMAT_VERSION,
    ReleaseError,
    count_cells,
    file_sha256,
    layout_of,
    mdp_params,
    measure_rows,
    oai_joint_action,
    oai_state,
    read_manifest,
    read_release,
    read_table,
    rules_of,
)
from study.release_schema import TABLES, Column, arrow_schema, columns_of
from study.release_verify import verify_release

__all__ = ["FORMAT", "FORMAT_VERSION", "ReleaseError", "ReleaseRecords", "main", "read_manifest", "read_release",
           "read_table", "verify_release", "write_manifest", "write_release"]
"""What other code imports from here: the writer, and the reader and verifier it brings together."""

_IPV4 = re.compile(r"(?<![\d.])(?:\d{1,3}\.){3}\d{1,3}(?![\d.])")




@dataclass
class ReleaseRecords:
    """Everything a release holds, as plain records (what `server/release.py` produces from the database).

    `steps` maps a game id to its steps in order, each with: t, actions, sources, latency_ms, sparse, shaped,
    team_score, points, deliveries, snapshot (dict: the state after the step), elapsed_s. The other tables are
    lists of rows with the columns of `study/release_schema.py`; the writer derives the overcooked-ai columns and
    the trajectory files.
    """

    study: dict[str, Any]
    """name, config_version, config_sha256, software_commit."""
    design: dict[str, dict[str, Any]]
    """condition -> n_humans, layouts, partners (labels), target_n."""
    options: dict[str, bool]
    demographics: list[dict[str, Any]]
    games: list[dict[str, Any]]
    steps: dict[str, list[dict[str, Any]]]
    questionnaires: list[dict[str, Any]] = field(default_factory=list)
    participants: list[dict[str, Any]] = field(default_factory=list)
    phase_events: list[dict[str, Any]] = field(default_factory=list)
    exclusions: list[dict[str, Any]] = field(default_factory=list)


# --- encodings ------------------------------------------------------------------------------------------------------












# --- writer ---------------------------------------------------------------------------------------------------------
def _step_columns(game: dict[str, Any], steps: list[dict[str, Any]]) -> dict[str, list[Any]]:
    """The steps.parquet columns of one game, our own and overcooked-ai's."""
    layout, rules = layout_of(game), rules_of(game)
    previous = oai_state(to_snapshot(layout, reset(layout, 1), rules))
    grid, number = repr(list(game["grid"])), int(game["unit"][1:])
    out: dict[str, list[Any]] = {c.name: [] for c in TABLES["steps"]}
    sparse_so_far = 0
    for s in steps:
        state = oai_state(s["snapshot"])
        sparse_so_far += sum(s["sparse"])
        row = {"game_id": game["game_id"], "t": s["t"], "actions": s["actions"], "sources": s["sources"],
               "latency_ms": s["latency_ms"], "sparse": s["sparse"], "shaped": s["shaped"],
               "team_score": s["team_score"], "points": s["points"], "deliveries": s["deliveries"],
               "snapshot": json.dumps(s["snapshot"], separators=(",", ":")), "state": previous, "next_state": state,
               "joint_action": oai_joint_action(s["actions"]), "reward": float(sum(s["sparse"])),
               "score": float(sparse_so_far), "time_left": float(rules.horizon - s["t"] - 1),
               "time_elapsed": float(s["elapsed_s"]), "cur_gameloop": s["t"], "layout": grid,
               "layout_name": game["layout"], "round_type": "main", "workerid_num": number}
        for name, value in row.items():
            out[name].append(value)
        previous = state
    return out




def _trace_lines(game: dict[str, Any], steps: list[dict[str, Any]]) -> Iterator[str]:
    """The game in the engine's trace schema (overcooked/trace.py), so `python -m overcooked check-trace` replays it."""
    layout, rules = layout_of(game), rules_of(game)
    yield json.dumps({"type": "header", "game_id": game["game_id"], "layout": game["layout"],
                      "grid": list(game["grid"]), "num_players": layout.n_agents, "dynamics": "old",
                      "horizon": rules.horizon, "mdp_params": mdp_params(rules)})
    yield json.dumps({"type": "reset", "episode": 0, "state": to_snapshot(layout, reset(layout, 1), rules)})
    for s in steps:
        yield json.dumps({"type": "step", "episode": 0, "t": s["t"], "actions": s["actions"], "state": s["snapshot"],
                          "sparse_reward_by_agent": s["sparse"], "shaped_reward_by_agent": s["shaped"],
                          "done": s["t"] + 1 >= rules.horizon})
    yield json.dumps({"type": "episode_end", "episode": 0})


def _write_table(path: Path, columns: tuple[Column, ...], data: dict[str, list[Any]]) -> None:
    arrays = [pa.array(data[c.name], type=c.type) for c in columns]
    pq.write_table(pa.Table.from_arrays(arrays, schema=arrow_schema(columns)), path)


def _rows_to_columns(rows: list[dict[str, Any]], columns: tuple[Column, ...]) -> dict[str, list[Any]]:
    return {c.name: [row.get(c.name) for row in rows] for c in columns}






def write_manifest(root: Path, manifest: dict[str, Any]) -> None:
    """Write manifest.json with the sha256 and size of every other file under `root`."""
    files = sorted(p for p in root.rglob("*") if p.is_file() and p.name != "manifest.json")
    manifest["files"] = {p.relative_to(root).as_posix(): {"sha256": file_sha256(p), "bytes": p.stat().st_size}
                         for p in files}
    (root / "manifest.json").write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")


def write_release(records: ReleaseRecords, out: str | Path) -> Path:
    """Write a release directory (which must not exist yet or be empty) and return its path."""
    root = Path(out)
    if root.exists() and any(root.iterdir()):
        raise ReleaseError(f"{root}: exists and is not empty (a release is written into a new directory)")
    (root / "trajectories").mkdir(parents=True, exist_ok=True)
    step_data: dict[str, list[Any]] = {c.name: [] for c in TABLES["steps"]}
    for game in records.games:
        steps = records.steps.get(game["game_id"], [])
        for name, values in _step_columns(game, steps).items():
            step_data[name] += values
        with gzip.open(root / "trajectories" / f"{game['game_id']}.jsonl.gz", "wt", compresslevel=6) as handle:
            for line in _trace_lines(game, steps):
                handle.write(line + "\n")
    _write_table(root / "games.parquet", TABLES["games"], _rows_to_columns(records.games, TABLES["games"]))
    measures = [row for game in records.games
                for row in measure_rows(game, [s["actions"] for s in records.steps.get(game["game_id"], [])])]
    _write_table(root / "measures.parquet", TABLES["measures"], _rows_to_columns(measures, TABLES["measures"]))
    _write_table(root / "steps.parquet", TABLES["steps"], step_data)
    for name in ("questionnaires", "participants", "phase_events", "exclusions"):
        columns = columns_of(name, records.demographics)
        _write_table(root / f"{name}.parquet", columns, _rows_to_columns(getattr(records, name), columns))
    manifest: dict[str, Any] = {
        "format": FORMAT, "format_version": FORMAT_VERSION, "created_at": datetime.now(UTC).isoformat(),
        "software_commit": records.study["software_commit"], "study": records.study, "design": records.design,
        "options": records.options, "demographics": records.demographics, "counts": count_cells(records.games),
        "n_games": len(records.games), "n_steps": len(step_data["t"]),
        "n_participants": len(records.participants)}
    write_documents(root, manifest)
    write_manifest(root, manifest)
    return root


# --- reader ---------------------------------------------------------------------------------------------------------






def main(argv: list[str] | None = None) -> int:
    """`python -m study.release verify DIR`: exit 0 only when every check holds."""
    parser = argparse.ArgumentParser(prog="python -m study.release", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    verify = commands.add_parser("verify", help="check a release from its files alone")
    verify.add_argument("directory")
    args = parser.parse_args(argv)
    try:
        summary = verify_release(args.directory)
    except ReleaseError as error:
        print(f"FAIL {args.directory}: {error}", file=sys.stderr)  # noqa: T201
        return 1
    print(f"ok {args.directory}: {summary}")  # noqa: T201
    return 0


if __name__ == "__main__":
    sys.exit(main())
