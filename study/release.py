"""The study dataset release: write it from plain records, read it, verify it from its files alone.

`python -m study.release verify DIR` replays every game from grid + rules + actions and checks every stored
snapshot, reward and score, the manifest's hashes, the counts per design cell and the de-identification rules;
it exits 0 only when everything holds and otherwise names the first failure (file, game, step, field).
The server turns a study run's database rows into `ReleaseRecords` (`server/release.py`); this module reads
only files. Columns: `study/release_schema.py`; the contract other code relies on: `docs/release.md`.
"""

from __future__ import annotations

import argparse
import gzip
import hashlib
import json
import math
import re
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from overcooked.layouts import Layout, parse_layout
from overcooked.measures import CHAIN, replay, seat_rows
from overcooked.rules import RulesConfig
from overcooked.snapshot import Snapshot, to_snapshot
from overcooked.state import reset
from study.release_docs import write_documents
from study.release_schema import TABLES, Column, arrow_schema, columns_of

FORMAT = "ibts-study-release"
FORMAT_VERSION = 2
"""2: measures.parquet, games.below_minimum and participants.games_below_minimum (1 had none of them)."""
_ORIENTATION = ([0, -1], [0, 1], [1, 0], [-1, 0])  # Direction order NORTH, SOUTH, EAST, WEST as overcooked-ai vectors
_IPV4 = re.compile(r"(?<![\d.])(?:\d{1,3}\.){3}\d{1,3}(?![\d.])")


class ReleaseError(ValueError):
    """A release that does not hold: the message names the file and, where it applies, game, step and field."""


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
def mdp_params(rules: RulesConfig) -> dict[str, Any]:
    """overcooked-ai `OvercookedGridworld` kwargs for these rules (the trace header's `mdp_params`)."""
    return {"old_dynamics": True, "cook_time": rules.cook_time, "delivery_reward": rules.delivery_reward,
            "start_all_orders": [{"ingredients": ["onion"] * 3}],
            "rew_shaping_params": {"PLACEMENT_IN_POT_REW": rules.onion_in_pot_reward,
                                   "SOUP_PICKUP_REWARD": rules.soup_pickup_reward,
                                   "DISH_PICKUP_REWARD": rules.dish_pickup_reward}}


def _oai_object(obj: dict[str, Any], pos: list[int]) -> dict[str, Any]:
    if obj["name"] == "soup":
        return {"name": "soup", "position": pos, "state": ["onion", len(obj["ingredients"]), obj["cooking_tick"]]}
    return {"name": obj["name"], "position": pos}


def oai_state(snapshot: Snapshot) -> str:
    """A snapshot in the encoding of overcooked-ai 1.1.0's human data (`state` column): a Python dict repr."""
    players = []
    for player in snapshot["players"]:
        pos = list(player["pos"])
        entry: dict[str, Any] = {"position": pos, "orientation": _ORIENTATION[player["orient"]]}
        if player["held"] is not None:
            entry["held_object"] = _oai_object(player["held"], pos)
        players.append(entry)
    objects = {f"{o['pos'][0]},{o['pos'][1]}": _oai_object(o, list(o["pos"])) for o in snapshot["counter_objects"]}
    for pot in snapshot["pots"]:
        if pot["num_onions"]:
            objects[f"{pot['pos'][0]},{pot['pos'][1]}"] = {
                "name": "soup", "position": list(pot["pos"]),
                "state": ["onion", pot["num_onions"], max(pot["cooking_tick"], 0)]}
    return repr({"players": players, "objects": objects, "order_list": None, "pot_explosion": False})


def oai_joint_action(actions: list[int]) -> str:
    """A joint action as overcooked-ai's human data writes it: [dx, dy] per seat, [0, 0] for stay, 'INTERACT'."""
    return repr([_ORIENTATION[a] if a < 4 else [0, 0] if a == 4 else "INTERACT" for a in actions])


def _layout_of(game: dict[str, Any]) -> Layout:
    return parse_layout(list(game["grid"]), name=str(game["layout"]))


def _rules_of(game: dict[str, Any]) -> RulesConfig:
    return RulesConfig(**json.loads(game["rules"]))


# --- writer ---------------------------------------------------------------------------------------------------------
def _step_columns(game: dict[str, Any], steps: list[dict[str, Any]]) -> dict[str, list[Any]]:
    """The steps.parquet columns of one game, our own and overcooked-ai's."""
    layout, rules = _layout_of(game), _rules_of(game)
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


def measure_rows(game: dict[str, Any], actions: list[list[int]]) -> list[dict[str, Any]]:
    """The measures.parquet rows of one game (one per seat), from its grid, rules and actions."""
    m = replay(_layout_of(game), actions, _rules_of(game))
    seats = {s["seat"]: s for s in game["seats"]}

    def defined(value: float) -> float | None:
        return None if math.isnan(value) else float(value)

    rows: list[dict[str, Any]] = []
    for row in seat_rows(m):
        seat = len(rows)
        enabled = m["enabled"][0, :, seat]
        rows.append({"game_id": game["game_id"], "seat": seat, "kind": seats[seat]["kind"],
                     "participant": seats[seat]["participant"],
                     **{name: int(row[name]) for name in (*CHAIN, "chain", "put_down", "picked_up", "blocked",
                                                          "noop_interacts", "still")},
                     "share": defined(row["share"]), "idle": float(row["idle"]),
                     "hand_offs_given": int(row["hand_offs_given"]),
                     "hand_offs_received": int(row["hand_offs_received"]),
                     "hand_offs_from": [int(v) for v in m["hand_offs"][0, :, seat]],
                     "enabled_by": None if np.isnan(enabled).all() else [float(v) for v in enabled],
                     "team_concurrent": float(m["concurrent"][0]),
                     "team_hand_off_wait": defined(float(m["hand_off_wait"][0]))})
    return rows


def _trace_lines(game: dict[str, Any], steps: list[dict[str, Any]]) -> Iterator[str]:
    """The game in the engine's trace schema (overcooked/trace.py), so `python -m overcooked check-trace` replays it."""
    layout, rules = _layout_of(game), _rules_of(game)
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


def count_cells(games: list[dict[str, Any]]) -> dict[str, dict[str, dict[str, int]]]:
    """Games per condition x layout x partner."""
    counts: dict[str, dict[str, dict[str, int]]] = {}
    for g in games:
        cell = counts.setdefault(g["condition"], {}).setdefault(g["layout"], {})
        cell[g["partner"]] = cell.get(g["partner"], 0) + 1
    return counts


def file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as handle:
        for chunk in iter(lambda: handle.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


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
def read_manifest(root: str | Path) -> dict[str, Any]:
    path = Path(root) / "manifest.json"
    if not path.is_file():
        raise ReleaseError(f"{path}: missing (not a release directory?)")
    try:
        manifest: dict[str, Any] = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise ReleaseError(f"{path}: not valid JSON ({error}): corrupt or truncated") from None
    if manifest.get("format") != FORMAT or manifest.get("format_version") != FORMAT_VERSION:
        raise ReleaseError(f"{path}: format {manifest.get('format')!r} version {manifest.get('format_version')!r}, "
                           f"expected {FORMAT!r} version {FORMAT_VERSION}")
    return manifest


def read_table(root: str | Path, name: str, demographics: list[dict[str, Any]] | None = None) -> pa.Table:
    """Read `<name>.parquet` and check its schema against the code's; a corrupt or edited file is refused."""
    path = Path(root) / f"{name}.parquet"
    if not path.is_file():
        raise ReleaseError(f"{path.name}: missing")
    try:
        table = pq.read_table(path)
    except (pa.ArrowException, OSError) as error:
        raise ReleaseError(f"{path.name}: not a readable parquet file ({error}): corrupt or truncated") from None
    expected = arrow_schema(columns_of(name, demographics or []))
    if not table.schema.equals(expected):
        have = {f.name: str(f.type) for f in table.schema}
        want = {f.name: str(f.type) for f in expected}
        extra, missing = sorted(set(have) - set(want)), sorted(set(want) - set(have))
        wrong = sorted(n for n in set(have) & set(want) if have[n] != want[n])
        raise ReleaseError(f"{path.name}: schema differs from the code's: extra columns {extra}, missing {missing}, "
                           f"wrong type {[(n, have[n], want[n]) for n in wrong]}")
    return table


def read_release(root: str | Path) -> dict[str, pa.Table]:
    """Every table of a release, schema-checked (no hash or replay check: that is `verify_release`)."""
    manifest = read_manifest(root)
    return {name: read_table(root, name, manifest.get("demographics", [])) for name in TABLES}


def main(argv: list[str] | None = None) -> int:
    """`python -m study.release verify DIR`: exit 0 only when every check holds."""
    parser = argparse.ArgumentParser(prog="python -m study.release", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    verify = commands.add_parser("verify", help="check a release from its files alone")
    verify.add_argument("directory")
    args = parser.parse_args(argv)
    import study.release as module  # under `python -m` this file is __main__: catch the class the verifier raises
    from study.release_verify import verify_release  # builds on this module's reader

    try:
        summary = verify_release(args.directory)
    except module.ReleaseError as error:
        print(f"FAIL {args.directory}: {error}", file=sys.stderr)  # noqa: T201
        return 1
    print(f"ok {args.directory}: {summary}")  # noqa: T201
    return 0


if __name__ == "__main__":
    sys.exit(main())
