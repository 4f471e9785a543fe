"""Read one study run from the database, pseudonymise it and write its release (`study/release.py`'s format).

`python -m server release --run N --out DIR [--include-pilot] [--include-excluded]`, and the admin page's
"Download release" (a zip of the same directory). De-identification by construction: only the columns of
`study/release_schema.py` are filled, from rows chosen here; panel ids, codes, seat tokens and free text are never
read into a record. Withdrawn participants' units are left out always, pilots and excluded units by default.
"""

from __future__ import annotations

import io
import json
import random
import tempfile
import zipfile
from collections import defaultdict
from dataclasses import asdict, dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from overcooked.rules import RulesConfig
from server import crud_study as q
from server.crud import aware as _aware
from server.errors import NotFound
from server.models import Assignment, Game, GameEvent, Participant, ParticipantStatus, Step, StudyRun, Team
from server.version import git_commit
from study.instruments import INSTRUMENTS
from study.protocol import StudyConfig, parse_config
from study.release import ReleaseRecords, write_release

NEVER_RELEASED = (ParticipantStatus.WITHDRAWN, ParticipantStatus.DELETED)
TARGET = {"team_effectiveness": "ai_partner", "team_effectiveness_teammate": "human_teammate"}


@dataclass(frozen=True)
class ReleaseOptions:
    is_pilot_included: bool = False
    is_excluded_included: bool = False


@dataclass
class _Unit:
    team: Team
    members: list[Participant]
    is_excluded: bool
    reason: str | None
    pseudonym: str = ""


def _pseudonyms(prefix: str, n: int, width: int) -> list[str]:
    """`n` pseudonyms in a random order (fresh for every release: unlinkable to codes and enrollment order)."""
    names = [f"{prefix}{i:0{width}d}" for i in range(1, n + 1)]
    random.SystemRandom().shuffle(names)
    return names


def _units(db: Session, run_id: int, options: ReleaseOptions) -> list[_Unit]:
    people = q.participants_of(db=db, study_run_id=run_id)
    exclusions = {e.participant_id: e.reason for e in q.exclusions_of(db=db, participant_ids=[p.id for p in people])}
    by_team: dict[int, list[Participant]] = defaultdict(list)
    for p in people:
        if p.team_id is not None:
            by_team[p.team_id].append(p)
    units = []
    for team in q.teams_of(db=db, study_run_id=run_id):
        members = sorted(by_team.get(team.id, []), key=lambda p: p.team_seat or 0)
        if not members or any(p.status in NEVER_RELEASED for p in members):
            continue  # a withdrawn participant's data never appears (in 2h1a the shared games are theirs too)
        if any(p.is_pilot for p in members) and not options.is_pilot_included:
            continue
        reasons = [exclusions[p.id] for p in members if p.id in exclusions]
        if reasons and not options.is_excluded_included:
            continue
        units.append(_Unit(team=team, members=members, is_excluded=bool(reasons), reason="; ".join(reasons) or None))
    return units


def _events_summary(events: list[GameEvent]) -> tuple[float, int]:
    """Paused time [s] and the number of disconnections of one game."""
    paused, since = 0.0, None
    for e in events:
        if e.kind == "paused" and since is None:
            since = _aware(e.at)
        elif e.kind == "resumed" and since is not None:
            paused += (_aware(e.at) - since).total_seconds()
            since = None
    return round(paused, 3), sum(1 for e in events if e.kind == "disconnected")


def _seats(game: Game, assignment: Assignment, unit: _Unit, names: dict[int, str]) -> list[dict[str, Any]]:
    humans = [s for s in range(len(game.seats)) if s != assignment.ai_seat]
    holder = {humans[p.team_seat or 0]: names[p.id] for p in unit.members if (p.team_seat or 0) < len(humans)}
    out = []
    for seat in game.seats:
        files = [{"path": k, "sha256": v} for k, v in sorted((seat.agent_files or {}).items())]
        out.append({"seat": seat.seat, "kind": seat.kind,
                    "participant": holder.get(seat.seat) if seat.kind == "human" else None,
                    "agent_spec": seat.agent_spec, "agent_files": files,
                    "is_replacement": seat.kind == "agent" and seat.seat != assignment.ai_seat})
    return out


def _steps(db: Session, game_ids: list[int]) -> dict[int, list[Any]]:
    rows = db.execute(select(Step.game_id, Step.t, Step.actions, Step.sources, Step.latency_ms, Step.sparse,
                             Step.shaped, Step.score, Step.deliveries, Step.snapshot, Step.opened_at, Step.closed_at)
                      .where(Step.game_id.in_(game_ids)).order_by(Step.game_id, Step.t)).all()
    out: dict[int, list[Any]] = defaultdict(list)
    for row in rows:
        out[row.game_id].append(dict(row._mapping))  # a dict: Row.t is a Row attribute, not the column
    return out


def _step_records(rows: list[Any], seats: list[dict[str, Any]], rules: RulesConfig) -> list[dict[str, Any]]:
    start: datetime | None = _aware(rows[0]["opened_at"]) if rows else None
    replaced = {s["seat"] for s in seats if s["is_replacement"]}
    out = []
    for row in rows:
        sources = ["replacement" if seat in replaced and source == "agent" else source
                   for seat, source in enumerate(row["sources"])]
        elapsed = (_aware(row["closed_at"]) - start).total_seconds() if start else 0.0
        out.append({"t": row["t"], "actions": row["actions"], "sources": sources, "latency_ms": row["latency_ms"],
                    "sparse": row["sparse"], "shaped": row["shaped"], "team_score": row["score"],
                    "points": row["deliveries"] * rules.delivery_reward, "deliveries": row["deliveries"],
                    "snapshot": row["snapshot"], "elapsed_s": round(elapsed, 3)})
    return out


def _releasable_questions(config: StudyConfig) -> list[dict[str, Any]]:
    """Number and choice questions of the demographics and final questions, and text ones marked releasable."""
    return [{"id": question.id, "label": question.label, "kind": question.kind, "options": list(question.options)}
            for question in (*config.demographics, *config.final_questions)
            if question.kind in ("number", "choice") or question.is_releasable]


def build_records(db: Session, run_id: int, options: ReleaseOptions) -> ReleaseRecords:
    """Everything the release of `run_id` holds, pseudonymised, as plain records."""
    run = db.get(StudyRun, run_id)
    if run is None:
        raise NotFound(f"no study run {run_id}")
    config = parse_config(run.config)
    units = _units(db, run_id, options)
    for unit, name in zip(units, _pseudonyms("u", len(units), 2), strict=True):
        unit.pseudonym = name
    people = [p for unit in units for p in unit.members]
    names = {p.id: n for p, n in zip(people, _pseudonyms("p", len(people), 2), strict=True)}
    unit_of = {unit.team.id: unit for unit in units}
    assignments = sorted((a for a in q.assignments_of(db=db, study_run_id=run_id)
                          if a.block is not None and a.game_id is not None and a.team_id in unit_of),
                         key=lambda a: (unit_of[a.team_id or 0].pseudonym, a.block or 0, a.position))
    game_ids = [a.game_id for a in assignments if a.game_id is not None]
    games_by_id = q.games_by_id(db=db, game_ids=game_ids)
    step_rows = _steps(db, game_ids)
    events: dict[int, list[GameEvent]] = defaultdict(list)
    for e in db.scalars(select(GameEvent).where(GameEvent.game_id.in_(game_ids)).order_by(GameEvent.id)):
        events[e.game_id].append(e)
    games, steps = [], {}
    below: dict[str | None, int] = defaultdict(int)  # participant pseudonym -> games short of the minimum play
    for number, a in enumerate(assignments, start=1):
        unit, game = unit_of[a.team_id or 0], games_by_id[a.game_id or 0]
        gid, rules = f"g{number:04d}", RulesConfig(**game.rules)
        seats = _seats(game, a, unit, names)
        steps[gid] = _step_records(step_rows.get(game.id, []), seats, rules)
        n_steps = len(steps[gid])
        status, reason = ("complete", None) if n_steps == rules.horizon else ("partial", f"game {game.status} after "
                                                                                         f"{n_steps} steps")
        if unit.is_excluded:
            status, reason = "excluded", unit.reason
        paused_s, disconnections = _events_summary(events.get(game.id, []))
        elapsed = steps[gid][-1]["elapsed_s"] if steps[gid] else 0.0
        short = config.minimum_play.short_seats([s["seat"] for s in seats if s["kind"] == "human"],
                                                [r["sources"] for r in steps[gid]], elapsed)
        for seat in short:
            below[next(s["participant"] for s in seats if s["seat"] == seat)] += 1
        games.append({"game_id": gid, "condition": unit.team.condition, "unit": unit.pseudonym, "block": a.block,
                      "position_in_block": a.position, "layout": a.layout, "partner": a.partner_label,
                      "partner_shown": a.shown_name, "ai_seat": a.ai_seat, "agent_spec": a.agent_spec,
                      "agent_files": next((s["agent_files"] for s in seats if s["seat"] == a.ai_seat), []),
                      "seats": seats, "grid": list(game.grid), "rules": _json(rules.to_dict()), "seed": game.seed,
                      "horizon": rules.horizon, "n_steps": n_steps,
                      "points": game.deliveries * rules.delivery_reward, "score": game.score,
                      "deliveries": game.deliveries, "status": status, "status_reason": reason,
                      "paused_s": paused_s, "disconnections": disconnections, "below_minimum": short,
                      "server_commit": game.server_commit,
                      "protocol_version": game.protocol_version, "config_version": run.config_version,
                      "config_sha256": run.config_sha256})
    questions = _releasable_questions(config)
    people_tables = _people_tables(db, units, names, questions)
    for row in people_tables["participants"]:
        row["games_below_minimum"] = below[row["participant"]]
    return ReleaseRecords(
        study={"name": run.name, "config_version": run.config_version, "config_sha256": run.config_sha256,
               "software_commit": git_commit(), "minimum_play": asdict(config.minimum_play)},
        design={name: {"n_humans": c.n_humans, "layouts": list(c.layouts), "partners": list(c.partners),
                       "target_n": c.target_n} for name, c in config.conditions.items()},
        options={"include_pilot": options.is_pilot_included, "include_excluded": options.is_excluded_included},
        demographics=questions, games=games, steps=steps, **people_tables)


def _json(value: Any) -> str:
    return json.dumps(value, sort_keys=True)


def _people_tables(db: Session, units: list[_Unit], names: dict[int, str],
                   questions: list[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    unit_by_person = {p.id: unit for unit in units for p in unit.members}
    ids = list(unit_by_person)
    asked = {q_["id"] for q_ in questions}
    participants: dict[int, dict[str, Any]] = {}
    for p in sorted((p for unit in units for p in unit.members), key=lambda p: names[p.id]):
        unit = unit_by_person[p.id]
        participants[p.id] = {"participant": names[p.id], "condition": p.condition, "unit": unit.pseudonym,
                              "team_seat": p.team_seat, "status": p.status, "is_pilot": p.is_pilot,
                              "is_excluded": unit.is_excluded, "consent_version": p.consent_version}
    questionnaires = []
    for r in q.responses_of(db=db, participant_ids=ids):
        unit = unit_by_person[r.participant_id]
        if r.instrument_id in INSTRUMENTS:
            item = next(i for i in INSTRUMENTS[r.instrument_id].items if i.id == r.item_id)
            questionnaires.append({
                "participant": names[r.participant_id], "unit": unit.pseudonym, "condition": unit.team.condition,
                "block": r.block, "partner": r.partner_label, "target": TARGET.get(r.instrument_id, "self"),
                "instrument": r.instrument_id, "instrument_version": r.instrument_version, "item_id": r.item_id,
                "wording": r.wording, "subscale": item.subscale, "raw": float(r.raw),
                "scored": float(r.scored) if r.scored is not None else float(r.raw)})
        elif r.item_id in asked and r.raw is not None:  # number, choice, or text marked releasable
            participants[r.participant_id][f"demographic_{r.item_id}"] = str(r.raw)
    phase_events: list[dict[str, Any]] = []
    first_at: dict[int, datetime] = {}
    for e in q.phase_events_of(db=db, participant_ids=ids):
        at = _aware(e.at)
        start = first_at.setdefault(e.participant_id, at)
        phase_events.append({"participant": names[e.participant_id], "phase_index": e.phase_index, "phase": e.phase,
                             "kind": e.kind, "seconds": round((at - start).total_seconds(), 3)})
    exclusions = [{"participant": names[e.participant_id], "unit": unit_by_person[e.participant_id].pseudonym,
                   "reason": e.reason} for e in q.exclusions_of(db=db, participant_ids=ids)]
    return {"participants": list(participants.values()), "questionnaires": questionnaires,
            "phase_events": phase_events, "exclusions": exclusions}


def sweep_partial_releases(older_than_s: float = 3600.0, root: Path | None = None) -> list[Path]:
    """Remove the temporary folders of web releases that a killed server left behind; returns what it removed.

    Only folders untouched for `older_than_s`: another server on the same machine may be writing one now.
    """
    import shutil
    import time

    folder = Path(root or tempfile.gettempdir())
    removed = []
    for path in folder.glob(f"{PARTIAL_PREFIX}*"):
        if path.is_dir() and time.time() - path.stat().st_mtime > older_than_s:
            shutil.rmtree(path, ignore_errors=True)
            removed.append(path)
    return removed


def release(db: Session, run_id: int, out: str | Path, options: ReleaseOptions = ReleaseOptions()) -> Path:
    """Write the release of `run_id` into the new directory `out`."""
    return write_release(build_records(db, run_id, options), out)


PARTIAL_PREFIX = "ibts-release-"
"""The prefix of the temporary folder a web release is written in (`sweep_partial_releases` finds strays by it)."""


def release_zip(db: Session, run_id: int, options: ReleaseOptions = ReleaseOptions()) -> bytes:
    """The release as a zip (its directory `release/`), for the admin page's download."""
    with tempfile.TemporaryDirectory(prefix=PARTIAL_PREFIX) as tmp:
        root = release(db, run_id, Path(tmp) / "release", options)
        buffer = io.BytesIO()
        with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
            for path in sorted(root.rglob("*")):
                if path.is_file():
                    archive.write(path, f"release/{path.relative_to(root).as_posix()}")
        return buffer.getvalue()

