"""The study release's format and its reader: what a release is on disk, read back from its files alone.

The format's name and version, the overcooked-ai encodings of states and joint actions, the measures rows of
a game, and the schema-checked reading of the manifest and tables. The writer (`study.release`) and the
verifier (`study.release_verify`) both build on this module; it imports neither. Columns:
`study/release_schema.py`; the contract other code relies on: `docs/release.md`.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from overcooked.layouts import Layout, parse_layout
from overcooked.measures import CHAIN, replay, seat_rows
from overcooked.rules import RulesConfig
from overcooked.snapshot import Snapshot
from study.release_schema import TABLES, arrow_schema, columns_of

FORMAT = "ibts-study-release"


FORMAT_VERSION = 2
"""2: measures.parquet, games.below_minimum and participants.games_below_minimum (1 had none of them)."""


_ORIENTATION = ([0, -1], [0, 1], [1, 0], [-1, 0])  # Direction order NORTH, SOUTH, EAST, WEST as overcooked-ai vectors


class ReleaseError(ValueError):
    """A release that does not hold: the message names the file and, where it applies, game, step and field."""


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


def layout_of(game: dict[str, Any]) -> Layout:
    return parse_layout(list(game["grid"]), name=str(game["layout"]))


def rules_of(game: dict[str, Any]) -> RulesConfig:
    return RulesConfig(**json.loads(game["rules"]))


def measure_rows(game: dict[str, Any], actions: list[list[int]]) -> list[dict[str, Any]]:
    """The measures.parquet rows of one game (one per seat), from its grid, rules and actions."""
    m = replay(layout_of(game), actions, rules_of(game))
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
