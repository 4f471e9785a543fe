"""Verify a study release from its files alone; the first failure names the file, game, step and field.

Checks, in order: manifest (format, every listed file present with its sha256 and size, nothing unlisted),
table schemas, de-identification (every value of every column allowed by the schema; no IP address anywhere),
re-simulation of every game from grid + rules + actions (every snapshot, per-seat reward, running scores, the
overcooked-ai columns, the final score, deliveries and points), the trajectory files, and counts per design cell.
"""

from __future__ import annotations

import gzip
import json
import re
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from overcooked.dynamics import step
from overcooked.layouts import LayoutError
from overcooked.rewards import compute_rewards
from overcooked.snapshot import to_snapshot
from overcooked.state import reset
from overcooked.trace import first_difference
from study.protocol import MinimumPlay
from study.release_format import (
    ReleaseError,
    count_cells,
    file_sha256,
    layout_of,
    measure_rows,
    oai_joint_action,
    oai_state,
    read_manifest,
    read_table,
    rules_of,
)
from study.release_schema import TABLES, Column, columns_of

_IPV4 = re.compile(r"(?<![\d.])(?:\d{1,3}\.){3}\d{1,3}(?![\d.])")
STAY = 4


def verify_release(root: str | Path) -> str:
    """Check everything; return a one-line summary, or raise `ReleaseError` at the first failure."""
    root = Path(root)
    manifest = read_manifest(root)
    _check_files(root, manifest)
    demographics = manifest.get("demographics", [])
    tables = {name: read_table(root, name, demographics) for name in TABLES}
    for name, table in tables.items():
        _check_values(name, table, columns_of(name, demographics))
    games = tables["games"].to_pylist()
    steps = _steps_by_game(tables["steps"])
    _check_games(games, steps)
    _check_trajectories(root, games, steps)
    _check_design(manifest, games, tables["participants"].to_pylist())
    _check_minimum_play(manifest, games, steps, tables["participants"].to_pylist())
    _check_measures(games, steps, tables["measures"].to_pylist())
    n_steps = sum(len(s["t"]) for s in steps.values())
    return (f"{len(games)} games and {n_steps} steps re-simulated exactly; {len(manifest['files'])} files match the "
            f"manifest; counts match the design; no forbidden column or value")


def _check_files(root: Path, manifest: dict[str, Any]) -> None:
    listed: dict[str, dict[str, Any]] = manifest.get("files", {})
    for name, entry in sorted(listed.items()):
        path = root / name
        if not path.is_file():
            raise ReleaseError(f"{name}: missing (listed in manifest.json)")
        if path.stat().st_size != entry["bytes"]:
            raise ReleaseError(f"{name}: {path.stat().st_size} bytes, manifest.json says {entry['bytes']}: "
                               "truncated or edited")
        if file_sha256(path) != entry["sha256"]:
            raise ReleaseError(f"{name}: sha256 differs from manifest.json: edited or corrupt")
    present = {p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file()} - {"manifest.json"}
    unlisted = sorted(present - set(listed))
    if unlisted:
        raise ReleaseError(f"{unlisted[0]}: not listed in manifest.json (added after the release was written)")
    for name in ("DATACARD.md", "codebook.md", "schema.json", *(f"{t}.parquet" for t in TABLES)):
        if name not in listed:
            raise ReleaseError(f"{name}: missing (a release has it, and manifest.json does not list it)")


def _strings(value: Any) -> list[str]:
    if isinstance(value, str):
        return [value]
    if isinstance(value, list):
        return [s for v in value for s in _strings(v)]
    if isinstance(value, dict):
        return [s for v in value.values() for s in _strings(v)]
    return []


def _check_values(name: str, table: pa.Table, columns: tuple[Column, ...]) -> None:
    """Every value allowed by its column (the de-identification rules are the columns' patterns and values)."""
    for column in columns:
        values = table.column(column.name).to_pylist()
        pattern = re.compile(column.pattern) if column.pattern else None
        for row, value in enumerate(values):
            where = f"{name}.parquet row {row} column {column.name}"
            if value is None:
                if not column.is_nullable:
                    raise ReleaseError(f"{where}: null in a column that is never null")
                continue
            strings = _strings(value) if column.name != "seats" else []
            for text in strings:
                if column.allowed and text not in column.allowed:
                    raise ReleaseError(f"{where}: value {text!r} is not one of {list(column.allowed)}")
                if pattern and not pattern.match(text):
                    raise ReleaseError(f"{where}: value {text[:80]!r} does not match {column.pattern}")
                if _IPV4.search(text):
                    raise ReleaseError(f"{where}: holds what looks like an IP address ({_IPV4.search(text)})")
            if column.name == "seats":
                _check_seats(where, value)


def _check_seats(where: str, seats: list[dict[str, Any]]) -> None:
    for seat in seats:
        if seat["kind"] not in ("human", "agent"):
            raise ReleaseError(f"{where}: seat {seat['seat']} kind {seat['kind']!r} is not human or agent")
        if seat["kind"] == "human" and not re.match(r"^p\d{2,}$", seat["participant"] or ""):
            raise ReleaseError(f"{where}: seat {seat['seat']} participant {seat['participant']!r} is not a pseudonym")
        for text in _strings(seat):
            if _IPV4.search(text):
                raise ReleaseError(f"{where}: seat {seat['seat']} holds what looks like an IP address")


def _steps_by_game(table: pa.Table) -> dict[str, dict[str, list[Any]]]:
    data = {name: table.column(name).to_pylist() for name in table.column_names}
    out: dict[str, dict[str, list[Any]]] = defaultdict(lambda: {name: [] for name in data})
    for i, game_id in enumerate(data["game_id"]):
        columns = out[game_id]
        for name, values in data.items():
            columns[name].append(values[i])
    return dict(out)


def _fail(game_id: str, t: int, field: str, stored: Any, actual: Any) -> ReleaseError:
    return ReleaseError(f"steps.parquet: game {game_id}, step t={t}: {field}: stored {json.dumps(stored)}, "
                        f"re-simulated {json.dumps(actual)}")


def _check_games(games: list[dict[str, Any]], steps: dict[str, dict[str, list[Any]]]) -> None:
    """Re-simulate every game (batched per grid and rules) and compare every stored value."""
    known = {g["game_id"] for g in games}
    stray = sorted(set(steps) - known)
    if stray:
        raise ReleaseError(f"steps.parquet: steps of game {stray[0]}, which games.parquet does not have")
    groups: dict[tuple[tuple[str, ...], str], list[dict[str, Any]]] = defaultdict(list)
    for game in games:
        mine = steps.get(game["game_id"], {"t": []})
        if mine["t"] != list(range(len(mine["t"]))):
            raise ReleaseError(f"steps.parquet: game {game['game_id']}: steps are not t = 0, 1, ... in order")
        if len(mine["t"]) != game["n_steps"]:
            raise ReleaseError(f"games.parquet: game {game['game_id']}: n_steps {game['n_steps']}, steps.parquet "
                               f"has {len(mine['t'])}")
        groups[(tuple(game["grid"]), game["rules"])].append(game)
    for group in groups.values():
        _simulate_group(group, steps)
    for game in games:
        _check_totals(game, steps.get(game["game_id"]))


def _simulate_group(games: list[dict[str, Any]], steps: dict[str, dict[str, list[Any]]]) -> None:
    try:
        layout = layout_of(games[0])
        rules = rules_of(games[0])
    except (LayoutError, TypeError, ValueError) as error:
        raise ReleaseError(f"games.parquet: game {games[0]['game_id']}: grid or rules unusable: {error}") from None
    n = layout.n_agents
    state = reset(layout, len(games))
    previous = [oai_state(to_snapshot(layout, state, rules, 0))] * len(games)
    sparse_total, score_total, deliveries = [0] * len(games), [0] * len(games), [0] * len(games)
    records = [steps.get(g["game_id"], {"t": []}) for g in games]
    for k in range(max(len(r["t"]) for r in records)):
        actions = np.full((len(games), n), STAY, dtype=np.int64)
        for b, r in enumerate(records):
            if k < len(r["t"]):
                if len(r["actions"][k]) != n or any(not 0 <= a <= 5 for a in r["actions"][k]):
                    raise ReleaseError(f"steps.parquet: game {games[b]['game_id']}, step t={k}: actions: "
                                       f"{r['actions'][k]} is not one action id 0..5 per seat ({n} seats)")
                actions[b] = r["actions"][k]
        state, events = step(layout, state, actions, rules)
        rewards = compute_rewards(events, rules)
        for b, r in enumerate(records):
            if k >= len(r["t"]):
                continue
            game_id, snapshot = games[b]["game_id"], to_snapshot(layout, state, rules, b)
            stored = json.loads(r["snapshot"][k])
            if stored != snapshot:
                found = first_difference(stored, snapshot, "snapshot") or ("snapshot", stored, snapshot)
                raise _fail(game_id, k, *found)
            sparse, shaped = rewards.sparse[b].tolist(), rewards.shaped[b].tolist()
            deliveries[b] += int(events.soup_delivered[b].sum())
            sparse_total[b] += sum(sparse)
            score_total[b] += sum(sparse) + sum(shaped)
            state_text = oai_state(snapshot)
            expected = {"sparse": sparse, "shaped": shaped, "team_score": score_total[b],
                        "state": previous[b], "next_state": state_text,
                        "joint_action": oai_joint_action(r["actions"][k]), "reward": float(sum(sparse)),
                        "score": float(sparse_total[b]), "time_left": float(rules.horizon - k - 1),
                        "cur_gameloop": k, "layout_name": games[b]["layout"],
                        "layout": repr(list(games[b]["grid"])), "workerid_num": int(games[b]["unit"][1:]),
                        "deliveries": deliveries[b], "points": deliveries[b] * rules.delivery_reward}
            for name, value in expected.items():
                if r[name][k] != value:
                    raise _fail(game_id, k, name, r[name][k], value)
            previous[b] = state_text


def _check_totals(game: dict[str, Any], steps: dict[str, list[Any]] | None) -> None:
    gid = game["game_id"]
    last = {"team_score": 0, "deliveries": 0, "points": 0}
    if steps and steps["t"]:
        last = {name: steps[name][-1] for name in last}
    for name, stored in (("score", game["score"]), ("deliveries", game["deliveries"]), ("points", game["points"])):
        replayed = last["team_score" if name == "score" else name]
        if stored != replayed:
            raise ReleaseError(f"games.parquet: game {gid}: {name}: stored {stored}, re-simulated {replayed}")
    if game["status"] == "complete" and game["n_steps"] != game["horizon"]:
        raise ReleaseError(f"games.parquet: game {gid}: status complete but {game['n_steps']} of "
                           f"{game['horizon']} steps")
    if game["horizon"] != rules_of(game).horizon:
        raise ReleaseError(f"games.parquet: game {gid}: horizon {game['horizon']} differs from the rules'")


def _check_trajectories(root: Path, games: list[dict[str, Any]], steps: dict[str, dict[str, list[Any]]]) -> None:
    """Every game's trace file holds the same actions, states and rewards as steps.parquet."""
    for game in games:
        gid = game["game_id"]
        path = root / "trajectories" / f"{gid}.jsonl.gz"
        if not path.is_file():
            raise ReleaseError(f"trajectories/{gid}.jsonl.gz: missing")
        try:
            with gzip.open(path, "rt") as handle:
                records = [json.loads(line) for line in handle]
        except (OSError, EOFError, json.JSONDecodeError) as error:
            raise ReleaseError(f"trajectories/{gid}.jsonl.gz: unreadable ({error}): corrupt or truncated") from None
        mine = steps.get(gid, {"t": [], "actions": [], "snapshot": [], "sparse": [], "shaped": []})
        moves = [r for r in records if r.get("type") == "step"]
        if len(moves) != len(mine["t"]) or records[0].get("grid") != list(game["grid"]):
            raise ReleaseError(f"trajectories/{gid}.jsonl.gz: {len(moves)} steps or its grid differ from the tables")
        for k, record in enumerate(moves):
            for name, stored in (("actions", mine["actions"][k]), ("state", json.loads(mine["snapshot"][k])),
                                 ("sparse_reward_by_agent", mine["sparse"][k]),
                                 ("shaped_reward_by_agent", mine["shaped"][k])):
                if record[name] != stored:
                    raise ReleaseError(f"trajectories/{gid}.jsonl.gz: step t={k}: {name} differs from steps.parquet")


def _check_design(manifest: dict[str, Any], games: list[dict[str, Any]], people: list[dict[str, Any]]) -> None:
    """Every game in a cell of the design, at most one per unit and cell, every cell for a complete unit."""
    design: dict[str, dict[str, Any]] = manifest["design"]
    cells: dict[str, dict[tuple[str, str], int]] = defaultdict(lambda: defaultdict(int))
    conditions: dict[str, str] = {}
    for g in games:
        spec = design.get(g["condition"])
        if spec is None or g["layout"] not in spec["layouts"] or g["partner"] not in spec["partners"]:
            raise ReleaseError(f"games.parquet: game {g['game_id']}: ({g['condition']}, {g['layout']}, "
                               f"{g['partner']}) is not a cell of the design in manifest.json")
        if conditions.setdefault(g["unit"], g["condition"]) != g["condition"]:
            raise ReleaseError(f"games.parquet: unit {g['unit']} has games in two conditions")
        cells[g["unit"]][(g["layout"], g["partner"])] += 1
        if cells[g["unit"]][(g["layout"], g["partner"])] > 1:
            raise ReleaseError(f"games.parquet: unit {g['unit']} has two games of ({g['layout']}, {g['partner']})")
    members: dict[str, list[str]] = defaultdict(list)
    for p in people:
        members[p["unit"]].append(p["status"])
    for unit, statuses in members.items():
        if statuses and all(s == "complete" for s in statuses) and unit in conditions:
            spec = design[conditions[unit]]
            missing = [(lay, par) for lay in spec["layouts"] for par in spec["partners"]
                       if (lay, par) not in cells[unit]]
            if missing:
                raise ReleaseError(f"games.parquet: unit {unit} completed the study but has no game of {missing[0]}")
    units = {g["unit"] for g in games}
    unknown = sorted(units - set(members))
    if unknown:
        raise ReleaseError(f"games.parquet: unit {unknown[0]} has no participant in participants.parquet")
    if count_cells(games) != manifest["counts"]:
        raise ReleaseError("manifest.json: counts per condition x layout x partner differ from games.parquet")


def _check_minimum_play(manifest: dict[str, Any], games: list[dict[str, Any]],
                        steps: dict[str, dict[str, list[Any]]], people: list[dict[str, Any]]) -> None:
    """Every game's `below_minimum` and every participant's `games_below_minimum` follow from the steps."""
    minimum = MinimumPlay(**manifest["study"].get("minimum_play", {}))
    counts: dict[str, int] = defaultdict(int)
    for game in games:
        mine = steps.get(game["game_id"], {"sources": [], "time_elapsed": []})
        seats = game["seats"]
        seconds = mine["time_elapsed"][-1] if mine["time_elapsed"] else 0.0
        short = minimum.short_seats([s["seat"] for s in seats if s["kind"] == "human"], mine["sources"], seconds)
        if list(game["below_minimum"]) != short:
            raise ReleaseError(f"games.parquet: game {game['game_id']}: below_minimum {game['below_minimum']}, "
                               f"the steps give {short}")
        for seat in short:
            counts[next(s["participant"] for s in seats if s["seat"] == seat)] += 1
    for person in people:
        if person["games_below_minimum"] != counts[person["participant"]]:
            raise ReleaseError(f"participants.parquet: {person['participant']}: games_below_minimum "
                               f"{person['games_below_minimum']}, the games give {counts[person['participant']]}")


def _same(stored: Any, recomputed: Any) -> bool:
    """Equal, floats to 1e-9 (a list element by element)."""
    if isinstance(recomputed, list) and isinstance(stored, list):
        return len(stored) == len(recomputed) and all(_same(a, b) for a, b in zip(stored, recomputed, strict=True))
    if isinstance(recomputed, float) and isinstance(stored, float):
        return abs(stored - recomputed) <= 1e-9
    return bool(stored == recomputed)


def _check_measures(games: list[dict[str, Any]], steps: dict[str, dict[str, list[Any]]],
                    stored: list[dict[str, Any]]) -> None:
    """measures.parquet holds exactly the rows that the games' actions give (`overcooked.measures`)."""
    by_key = {(row["game_id"], row["seat"]): row for row in stored}
    expected = [row for game in games
                for row in measure_rows(game, steps.get(game["game_id"], {"actions": []})["actions"])]
    if len(by_key) != len(stored) or set(by_key) != {(row["game_id"], row["seat"]) for row in expected}:
        raise ReleaseError(f"measures.parquet: {len(stored)} rows, the games give {len(expected)} "
                           "(one per game and seat)")
    for row in expected:
        mine = by_key[row["game_id"], row["seat"]]
        for name, value in row.items():
            if not _same(mine[name], value):
                raise ReleaseError(f"measures.parquet: game {row['game_id']}, seat {row['seat']}: {name}: "
                                   f"stored {mine[name]}, recomputed {value}")
