"""What the experimenter sees and does: runs, the live monitor, controls (with the audit log), summary and exports.

Database work only (run in a worker thread); `room_actions` adds what needs the live rooms, `routes/admin.py` is
thin over both.
"""

from __future__ import annotations

import csv
import io
import json
import zipfile
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

import numpy as np
from scipy import stats
from sqlalchemy import delete, select
from sqlalchemy.orm import Session

from agents.checkpoints import WEIGHTS_FILE
from agents.match import agent_seed
from agents.specs import AgentSpecError, load_agent
from overcooked.layouts import LAYOUTS, parse_layout
from overcooked.measures import replay_many
from overcooked.rules import RulesConfig
from server import crud
from server import crud_study as q
from server.crud import aware as _aware
from server.errors import Conflict, Invalid, NotFound
from server.game_loop import GameRoom
from server.games import agent_files
from server.models import (
    Assignment,
    Game,
    GameEvent,
    GameStatus,
    Participant,
    ParticipantStatus,
    PhaseEvent,
    QuestionnaireResponse,
    Step,
    StudyRun,
    Team,
    TeamStatus,
)
from server.release import ReleaseOptions, release_zip
from server.rooms import describe
from server.schemas import (
    ConditionCount,
    GameLine,
    LogRow,
    Monitor,
    MonitorParticipant,
    MonitorRun,
    MonitorTeam,
    NoteRow,
    RunGame,
    RunRow,
    SeatLiveness,
    SummaryRow,
)
from server.study_flow import StudyFlow
from server.study_units import Units, finish, get_run
from study.protocol import StudyConfig, phases

SCORE_DEFINITION = """Scores. Participants were shown points: the delivery reward (rules.delivery_reward, 20) per soup
delivered, so points = 20 x game.deliveries at every step. game.score and step.score are the team score of the
paper and of training: every sparse and shaped reward of every seat so far (shaping: rules.onion_in_pot_reward
per onion put in a pot, rules.soup_pickup_reward per soup taken from a pot, rules.dish_pickup_reward per useful
dish pickup); step.sparse and step.shaped hold each seat's rewards of that step. Step sources: human, agent,
agent_error (the agent failed and STAY was played), timeout_fill, absent_fill (STAY for a missing person).
"""


def runs(flow: StudyFlow) -> list[RunRow]:
    """Every study run, oldest first."""
    with flow.sessions() as db:
        return [RunRow(id=r.id, name=r.name, version=r.config_version, sha256=r.config_sha256, status=r.status,
                       created_at=r.created_at.isoformat(), conditions=list(flow.config(r).conditions))
                for r in q.runs(db=db)]


@dataclass(frozen=True)
class Card:
    """A participant's card on the printable links sheet."""

    code: str
    condition: str
    is_pilot: bool


def unstarted(flow: StudyFlow, run_id: int) -> tuple[str, list[Card]]:
    """The run's title and a card per participant who has not started (active, at the first phase)."""
    with flow.sessions() as db:
        run = get_run(db, run_id)
        cards = [Card(code=p.code, condition=p.condition, is_pilot=p.is_pilot)
                 for p in q.participants_of(db=db, study_run_id=run_id)
                 if p.phase_index == 0 and p.status == ParticipantStatus.ACTIVE]
        return f"{run.name} {run.config_version}", cards


def release(flow: StudyFlow, run_id: int, options: ReleaseOptions) -> bytes:
    """The run's dataset release (docs/release.md) as a zip of its directory."""
    with flow.sessions() as db:
        return release_zip(db, run_id, options)


def monitor(flow: StudyFlow, run_id: int, rooms: dict[int, GameRoom]) -> Monitor:
    """Every participant and team: phase, current game (layout, partner, step, score, waiting for), connection."""
    with flow.sessions() as db:
        run = get_run(db, run_id)
        config = flow.config(run)
        people = q.participants_of(db=db, study_run_id=run_id)
        excluded = {e.participant_id: e.reason for e in q.exclusions_of(db=db, participant_ids=[p.id for p in people])}
        assignments = q.assignments_of(db=db, study_run_id=run_id)
        games = q.games_by_id(db=db, game_ids=[a.game_id for a in assignments if a.game_id])
        stored = q.step_counts(db=db, game_ids=[game_id for game_id in games if game_id not in rooms])
        now = crud.now()
        participants = []
        for p in people:
            sequence = phases(config, p.condition)
            phase = sequence[p.phase_index]
            seen = _aware(p.last_seen_at)
            current = None
            if p.status == ParticipantStatus.ACTIVE and phase.kind in ("game", "practice"):
                mine = [a for a in assignments if a.game_id and (
                    (phase.kind == "practice" and a.participant_id == p.id) or
                    (phase.kind == "game" and a.team_id == p.team_id and a.block == phase.block
                     and a.position == phase.game))]
                if mine:
                    current = _game_line(mine[-1].game_id or 0, mine[-1].layout, mine[-1].partner_label,
                                         games, rooms, stored)
            participants.append(MonitorParticipant(
                id=p.id, code=p.code, external_id=p.external_id, condition=p.condition, team_id=p.team_id,
                phase=phase.name, phase_index=p.phase_index, n_phases=len(sequence), status=p.status,
                is_pilot=p.is_pilot, excluded=excluded.get(p.id),
                is_online=seen is not None and (now - seen).total_seconds() < config.stale_s,
                last_seen_at=seen.isoformat() if seen else None, game=current))
        teams = []
        for team in q.teams_of(db=db, study_run_id=run_id):
            mine = [a for a in assignments if a.team_id == team.id]
            running = [a for a in mine if a.game_id and games[a.game_id].status == GameStatus.RUNNING]
            teams.append(MonitorTeam(
                id=team.id, condition=team.condition, slot=team.slot, order=team.partner_order,
                shown_names=team.shown_names, status=team.status, replaced_seats=team.replaced_seats,
                games_done=sum(1 for a in mine if a.game_id and games[a.game_id].status == GameStatus.FINISHED),
                n_games=len(mine),
                game=_game_line(running[0].game_id or 0, running[0].layout, running[0].partner_label, games, rooms,
                                stored) if running else None))
        actions = q.admin_actions_of(db=db, study_run_id=run_id)
        notes = [NoteRow(target=a.target, text=a.detail.get("text", ""), at=_aware(a.at).isoformat())
                 for a in actions if a.action == "note"]
        log = [LogRow(action=a.action, target=a.target, at=_aware(a.at).isoformat(),
                      by=a.detail.get("by", "experimenter"), reason=a.detail.get("reason", ""))
               for a in actions[-LOG_ROWS:]]
        counts = {name: ConditionCount(n_humans=c.n_humans, target_n=c.target_n,
                                       units=len(q.held_slots(db=db, study_run_id=run_id, condition=name)))
                  for name, c in config.conditions.items()}
        return Monitor(run=MonitorRun(id=run.id, name=run.name, version=run.config_version, status=run.status,
                                      conditions=counts, is_open_enrollment=config.is_open_enrollment,
                                      abandon_after_s=config.abandon_after_s),
                       participants=participants, teams=teams, notes=notes, log=log[::-1])


LOG_ROWS = 50
"""Audit rows the monitor shows (the newest); the export has them all."""


def _game_line(game_id: int, layout: str, partner: str, games: dict[int, Game],
               rooms: dict[int, GameRoom], stored: dict[int, int]) -> GameLine:
    """A game as the monitor shows it: step, score, whom it waits for (only while it runs), each seat's liveness.

    `seats` is `server.rooms.describe`'s: per seat its kind, connected, absent and `last_seen_s` (seconds since the
    last frame from its socket; None before the first). A game without a live room (none was loaded since the
    server started; the first socket rebuilds it) has `live` false and its stored steps (`stored`) as `t`.
    """
    game = games[game_id]
    room = rooms.get(game_id)
    if room is None:
        return GameLine(game_id=game_id, layout=layout, partner=partner, status=game.status, score=game.score,
                        points=game.deliveries * RulesConfig(**game.rules).delivery_reward,
                        t=stored.get(game_id, 0), live=False, waiting_for=[], paused=False, connected=[],
                        seat_kinds=[], seats=[])
    live = describe(room)
    is_running = game.status == GameStatus.RUNNING and not room.is_over
    return GameLine(game_id=game_id, layout=layout, partner=partner, status=game.status, score=room.score,
                    points=live["points"], t=room.t,
                    waiting_for=room.people_awaited() if is_running else [], paused=room.paused and is_running,
                    pause_reason=room.pause_message().reason if room.paused and is_running else "",
                    connected=sorted(room.clients), seat_kinds=list(room.seat_kinds),
                    seats=[SeatLiveness(**seat) for seat in live["seats"]],
                    agents_waiting=live["agents_waiting"] if is_running else [],
                    step_open_s=live["step_open_s"] if is_running else None)


def games_of_run(flow: StudyFlow, run_id: int) -> list[RunGame]:
    """Every game of a run, newest first, for the replay list: who played it, its place, status, steps, score."""
    with flow.sessions() as db:
        get_run(db, run_id)
        assignments = [a for a in q.assignments_of(db=db, study_run_id=run_id) if a.game_id]
        game_ids = [a.game_id for a in assignments if a.game_id]
        games = q.games_by_id(db=db, game_ids=game_ids)
        steps = q.step_counts(db=db, game_ids=game_ids)
        people = q.participants_of(db=db, study_run_id=run_id)
        by_team: dict[int, list[str]] = {}
        for p in people:
            if p.team_id is not None:
                by_team.setdefault(p.team_id, []).append(p.code)
        codes = {p.id: p.code for p in people}
        rows = []
        for a in sorted(assignments, key=lambda a: a.game_id or 0, reverse=True):
            assert a.game_id is not None
            game = games[a.game_id]
            points = game.deliveries * RulesConfig(**game.rules).delivery_reward
            who = [codes[a.participant_id]] if a.participant_id in codes else by_team.get(a.team_id or -1, [])
            rows.append(RunGame(game_id=game.id, status=game.status, layout=game.layout, score=game.score,
                                deliveries=game.deliveries, points=points, steps=steps.get(game.id, 0),
                                horizon=game.rules["horizon"], kind="practice" if a.block is None else "block",
                                block=a.block, position=a.position, partner=a.partner_label, team_id=a.team_id,
                                participants=who, created_at=_aware(game.created_at).isoformat()))
        return rows


def audit(flow: StudyFlow, run_id: int | None, action: str, target: str, detail: dict[str, Any]) -> None:
    with flow.sessions() as db:
        q.add_admin_action(db=db, study_run_id=run_id, action=action, target=target, detail=detail)
        db.commit()


def set_pilot(flow: StudyFlow, participant_id: int, is_pilot: bool) -> None:
    with flow.sessions() as db:
        participant = _participant(db, participant_id)
        participant.is_pilot = is_pilot
        q.add_admin_action(db=db, study_run_id=participant.study_run_id, action="pilot", target=participant.code,
                           detail={"is_pilot": is_pilot})
        db.commit()


def delete_data(flow: StudyFlow, participant_id: int) -> None:
    """Delete a withdrawn participant's answers, phase events and external id; games they played alone go too.

    Shared games of a 2h1a team stay (they are the teammate's data as well); the code row stays, marked
    `deleted`, so counterbalancing history and the audit log keep their references.
    """
    with flow.sessions() as db:
        participant = _participant(db, participant_id)
        if participant.status != ParticipantStatus.WITHDRAWN:
            raise Conflict(f"only a withdrawn participant's data can be deleted ({participant.code} is "
                           f"{participant.status})")
        db.execute(delete(QuestionnaireResponse).where(QuestionnaireResponse.participant_id == participant_id))
        db.execute(delete(PhaseEvent).where(PhaseEvent.participant_id == participant_id))
        game_ids = [a.game_id for a in q.practice_of(db=db, participant_id=participant_id) if a.game_id]
        if participant.team_id is not None and len(q.members(db=db, team_id=participant.team_id)) == 1:
            game_ids += [a.game_id for a in q.assignments_of(db=db, study_run_id=participant.study_run_id)
                         if a.team_id == participant.team_id and a.game_id]
        if game_ids:  # seats, steps and events go with them (ON DELETE CASCADE)
            db.execute(delete(Game).where(Game.id.in_(game_ids)))
        participant.external_id, participant.status = None, ParticipantStatus.DELETED
        q.add_admin_action(db=db, study_run_id=participant.study_run_id, action="delete_data",
                           target=participant.code, detail={"games_deleted": game_ids})
        db.commit()


def end_team(flow: StudyFlow, team_id: int, reason: str) -> list[int]:
    """End a team early: members still active get the partial-completion code; returns its running games."""
    with flow.lock, flow.sessions() as db:
        team = db.get(Team, team_id)
        if team is None:
            raise NotFound(f"no team {team_id}")
        run = db.get(StudyRun, team.study_run_id)
        assert run is not None
        config = flow.config(run)
        team.status = TeamStatus.DROPPED
        for member in q.members(db=db, team_id=team_id):
            if member.status == ParticipantStatus.ACTIVE:
                finish(config, db, member, ParticipantStatus.PARTIAL, config.completion_codes.partial,
                       f"team ended: {reason}")
        running = [a.game_id for a in q.assignments_of(db=db, study_run_id=run.id)
                   if a.team_id == team_id and a.game_id]
        games = q.games_by_id(db=db, game_ids=[g for g in running if g])
        running = [g for g in running if g and games[g].status == GameStatus.RUNNING]
        for game_id in running:
            games[game_id].status = GameStatus.ENDED
        q.add_admin_action(db=db, study_run_id=run.id, action="end_team", target=f"team {team_id}",
                           detail={"reason": reason, "games_ended": running})
        db.commit()
        return [g for g in running if g]


def replacement(flow: StudyFlow, game_id: int, seat: int) -> tuple[str, Any, int | None]:
    """Record that an agent takes a human seat (for the rest of the team's games); returns spec, agent, run id."""
    with flow.lock, flow.sessions() as db:
        game = crud.get_game(db=db, game_id=game_id)
        if game is None:
            raise NotFound(f"no game {game_id}")
        row = next((s for s in game.seats if s.seat == seat), None)
        if row is None or row.kind != "human":
            raise Invalid(f"seat {seat} of game {game_id} is not a human seat")
        assignment = db.scalars(select(Assignment).where(Assignment.game_id == game_id)).first()
        run = db.get(StudyRun, assignment.study_run_id) if assignment else None
        spec = flow.config(run).replacement_agent if run else "greedy"
        try:
            agent = load_agent(spec)
            layout = LAYOUTS[game.layout]
            agent.reset(layout=layout, seat=seat, n_agents=layout.n_agents, seed=agent_seed(game.seed, seat),
                        rules=RulesConfig(**game.rules))
        except (AgentSpecError, ValueError) as error:
            raise Invalid(f"replacement agent {spec!r}: {error}") from None
        files = agent_files(spec)
        row.kind, row.agent_spec, row.token_sha256 = "agent", spec, None
        row.agent_sha256, row.agent_files = files.get(WEIGHTS_FILE), files
        if assignment is not None and assignment.team_id is not None:
            team = db.get(Team, assignment.team_id)
            assert team is not None
            humans = [s for s in range(LAYOUTS[game.layout].n_agents) if s != assignment.ai_seat]
            team.replaced_seats = {**team.replaced_seats, str(seat): spec}
            for member in q.members(db=db, team_id=team.id):
                if humans[member.team_seat or 0] == seat and member.status == ParticipantStatus.ACTIVE \
                        and run is not None:
                    # they played part of the study: the partial code, as a participant whose team was ended
                    config = flow.config(run)
                    finish(config, db, member, ParticipantStatus.DROPPED, config.completion_codes.partial,
                           f"seat {seat} of game {game_id} given to {spec}")
            left = [m for m in q.members(db=db, team_id=team.id) if m.status == ParticipantStatus.ACTIVE]
            if team.status == TeamStatus.ACTIVE and not left:
                team.status = TeamStatus.DROPPED  # nobody left to play its other games; its order goes to the next unit
        q.add_admin_action(db=db, study_run_id=run.id if run else None, action="replace_seat",
                           target=f"game {game_id} seat {seat}", detail={"agent": spec})
        db.commit()
        return spec, agent, run.id if run else None


def _participant(db: Session, participant_id: int) -> Participant:
    participant = db.get(Participant, participant_id)
    if participant is None:
        raise NotFound(f"no participant {participant_id}")
    return participant


@dataclass(frozen=True)
class GameWork:
    """How a finished game's team worked (`overcooked.measures`, docs/measures.md): what the admin summary shows."""

    ai_share: float | None
    """The AI seats' part of the team's soup-chain sub-tasks (None: nobody did any)."""
    human_idle: float | None
    """The human seats' mean share of idle steps (None: no human seat)."""
    hand_offs: int
    """Items one seat put on a counter that another took."""


def game_work(flow: StudyFlow, db: Session, games: Sequence[Game]) -> dict[int, GameWork]:
    """Each finished game's `GameWork`, replayed from its stored actions once (grouped by grid and rules) and kept."""
    work = {g.id: flow.work[g.id, g.rules["horizon"]] for g in games if (g.id, g.rules["horizon"]) in flow.work}
    missing = [g for g in games if g.id not in work]
    actions = crud.actions_of(db=db, game_ids=[g.id for g in missing])
    groups: dict[str, list[Game]] = {}
    for game in missing:
        if len(actions[game.id]) == game.rules["horizon"]:  # a finished game played its whole horizon
            groups.setdefault(json.dumps([game.grid, game.rules], sort_keys=True), []).append(game)
    for group in groups.values():
        first = group[0]
        measured = replay_many(parse_layout(first.grid, name=first.layout), [actions[g.id] for g in group],
                               RulesConfig(**first.rules))
        for k, game in enumerate(group):
            ai = [s.seat for s in game.seats if s.kind == "agent"]
            humans = [s.seat for s in game.seats if s.kind == "human"]
            chain = measured["chain"][k]
            work[game.id] = flow.work[game.id, game.rules["horizon"]] = GameWork(
                ai_share=float(chain[ai].sum() / chain.sum()) if chain.sum() else None,
                human_idle=float(measured["idle"][k, humans].mean()) if humans else None,
                hand_offs=int(measured["hand_offs"][k].sum()))
    return work


def mean_of(values: Iterable[float | None]) -> float | None:
    """The mean of the values that are not None (None if none is).

    Examples:
        >>> mean_of([0.25, None, 0.75]), mean_of([None])
        (0.5, None)
    """
    defined = [v for v in values if v is not None]
    return float(np.mean(defined)) if defined else None


def summary(flow: StudyFlow, run_id: int, *, include_pilot: bool = False) -> list[SummaryRow]:
    """Per condition x layout x partner: finished games, units, mean ± SEM of the points, mean score; no pilots.

    Points are what participants saw (deliveries x the delivery reward); the score adds the shaped rewards. The
    SEM is over games (`scipy.stats.sem`; None for a single game); `python -m study.analysis` tests per unit.
    Beside them, how the teams worked (`GameWork`): the AI's share of the soup chain, the humans' idle share and
    the hand-offs per game.
    """
    with flow.sessions() as db:
        teams = {t.id: t for t in q.teams_of(db=db, study_run_id=run_id)}
        pilots = _pilot_teams(db, run_id) if not include_pilot else set()
        assignments = [a for a in q.assignments_of(db=db, study_run_id=run_id)
                       if a.block is not None and a.game_id and a.team_id not in pilots]
        games = q.games_by_id(db=db, game_ids=[a.game_id for a in assignments if a.game_id])
        work = game_work(flow, db, [g for g in games.values() if g.status == GameStatus.FINISHED])
        cells: dict[tuple[str, str, str], list[tuple[int, int, int, GameWork | None]]] = {}
        for a in assignments:
            assert a.team_id is not None and a.game_id is not None
            game = games[a.game_id]
            if game.status == GameStatus.FINISHED:
                points = game.deliveries * RulesConfig(**game.rules).delivery_reward
                key = (teams[a.team_id].condition, game.layout, a.partner_label)
                cells.setdefault(key, []).append((points, game.score, a.team_id, work.get(game.id)))
        rows = []
        for (condition, layout, partner), found in sorted(cells.items()):
            shown = [x for x, *_ in found]
            worked = [w for *_, w in found if w is not None]
            rows.append(SummaryRow(condition=condition, layout=layout, partner=partner, games_done=len(found),
                                   units=len({unit for _, _, unit, _ in found}), mean_points=float(np.mean(shown)),
                                   sem_points=float(stats.sem(shown)) if len(shown) > 1 else None,
                                   mean_score=float(np.mean([y for _, y, _, _ in found])),
                                   ai_share=mean_of([w.ai_share for w in worked]),
                                   human_idle=mean_of([w.human_idle for w in worked]),
                                   hand_offs=float(np.mean([w.hand_offs for w in worked])) if worked else 0.0))
        return rows


def _pilot_teams(db: Session, run_id: int) -> set[int]:
    return {p.team_id for p in q.participants_of(db=db, study_run_id=run_id) if p.is_pilot and p.team_id}


FORMULA_STARTS = ("=", "+", "-", "@", "\t", "\r")
"""What a spreadsheet reads as the start of a formula: such a text cell is written with a leading apostrophe."""


def csv_cell(value: Any) -> Any:
    """A value as the raw CSV export writes it: lists and dicts as JSON, formula-like text behind an apostrophe.

    Text that a spreadsheet would run as a formula (it starts with = + - @, a tab or a carriage return) gets
    a leading apostrophe; numbers stay numbers.

    Examples:
        >>> csv_cell("=SUM(A1)"), csv_cell("-3 points"), csv_cell(-3), csv_cell([1, 2])
        ("'=SUM(A1)", "'-3 points", -3, '[1, 2]')
    """
    if isinstance(value, list | dict):
        return json.dumps(value)
    if isinstance(value, str) and value.startswith(FORMULA_STARTS):
        return "'" + value
    return value


def _csv(rows: Iterable[dict[str, Any]]) -> str:
    rows = list(rows)
    out = io.StringIO()
    if rows:
        writer = csv.DictWriter(out, fieldnames=list(rows[0]))
        writer.writeheader()
        for row in rows:
            writer.writerow({k: csv_cell(v) for k, v in row.items()})
    return out.getvalue()


def short_games(flow: StudyFlow, db: Session, config: StudyConfig, assignments: Sequence[Assignment],
                people: Sequence[Participant]) -> dict[int, list[int]]:
    """Participant id -> the block games (database ids) in which they fell short of `config.minimum_play`."""
    minimum = config.minimum_play
    played = [a for a in assignments if a.block is not None and a.game_id is not None and a.team_id is not None]
    if not played or (minimum.actions <= 0 and minimum.seconds <= 0):
        return {}
    rows = db.execute(select(Step.game_id, Step.sources, Step.opened_at, Step.closed_at)
                      .where(Step.game_id.in_([a.game_id for a in played])).order_by(Step.game_id, Step.t)).all()
    steps: dict[int, list[Any]] = {}
    for row in rows:
        steps.setdefault(row.game_id, []).append(row)
    games = q.games_by_id(db=db, game_ids=[a.game_id for a in played if a.game_id])
    out: dict[int, list[int]] = {}
    for a in played:
        mine, game = steps.get(a.game_id or 0, []), games[a.game_id or 0]
        seconds = (_aware(mine[-1].closed_at) - _aware(mine[0].opened_at)).total_seconds() if mine else 0.0
        human = [seat.seat for seat in game.seats if seat.kind == "human"]
        short = set(minimum.short_seats(human, [row.sources for row in mine], seconds))
        for p in people:
            if p.team_id == a.team_id and Units.human_seat(p, a) in short:
                out.setdefault(p.id, []).append(a.game_id or 0)
    return out


def completions(flow: StudyFlow, run_id: int) -> str:
    """The completions list, as CSV: each participant's panel id, status, code given and short games.

    The short games are the block games in which they fell short of the config's `minimum_play`. It is what the
    experimenter checks a panel's submissions against before paying; it holds panel ids, so it is for the
    experimenter only (never released).
    """
    with flow.sessions() as db:
        run = get_run(db, run_id)
        config = flow.config(run)
        people = q.participants_of(db=db, study_run_id=run_id)
        excluded = {e.participant_id: e.reason for e in q.exclusions_of(db=db, participant_ids=[p.id for p in people])}
        short = short_games(flow, db, config, q.assignments_of(db=db, study_run_id=run_id), people)
        rows = [{"panel_id": p.external_id or "", "participant_code": p.code, "condition": p.condition,
                 "status": p.status, "completion_code": p.completion_code or "", "is_pilot": p.is_pilot,
                 "excluded": excluded.get(p.id, ""), "games_below_minimum": len(short.get(p.id, [])),
                 "game_ids_below_minimum": " ".join(str(g) for g in short.get(p.id, [])),
                 "started_at": _aware(p.created_at).isoformat(),
                 "last_seen_at": seen.isoformat() if (seen := _aware(p.last_seen_at)) else ""}
                for p in people if p.status != ParticipantStatus.DELETED]
    return _csv(rows) if rows else ",".join(COMPLETIONS_COLUMNS) + "\n"


COMPLETIONS_COLUMNS = ("panel_id", "participant_code", "condition", "status", "completion_code", "is_pilot",
                       "excluded", "games_below_minimum", "game_ids_below_minimum", "started_at", "last_seen_at")


RAW_EXPORT_LEFT_OUT = ("token_key", "token_sha256", "external_id")
"""Columns the raw export never holds: the run's token key, seat token hashes and the panel id."""


def _row(obj: Any) -> dict[str, Any]:
    return {c.key: (v.isoformat() if isinstance(v := getattr(obj, c.key), datetime) else v)
            for c in obj.__table__.columns if c.key not in RAW_EXPORT_LEFT_OUT}


def export(flow: StudyFlow, run_id: int, *, include_pilot: bool = False) -> bytes:
    """The raw export: a zip of one CSV per table (this run's rows) and the config; pilots left out by default."""
    with flow.sessions() as db:
        run = get_run(db, run_id)
        people = [p for p in q.participants_of(db=db, study_run_id=run_id) if include_pilot or not p.is_pilot]
        pilots = set() if include_pilot else _pilot_teams(db, run_id)
        ids = [p.id for p in people]
        assignments = [a for a in q.assignments_of(db=db, study_run_id=run_id)
                       if a.team_id not in pilots and (a.participant_id is None or a.participant_id in ids)]
        game_ids = [a.game_id for a in assignments if a.game_id]
        games = list(q.games_by_id(db=db, game_ids=game_ids).values())
        tables = {
            "participant": [_row(p) for p in people],
            "team": [_row(t) for t in q.teams_of(db=db, study_run_id=run_id) if t.id not in pilots],
            "assignment": [_row(a) for a in assignments],
            "phase_event": [_row(e) for e in q.phase_events_of(db=db, participant_ids=ids)],
            "questionnaire_response": [_row(r) for r in q.responses_of(db=db, participant_ids=ids)],
            "exclusion": [_row(e) for e in q.exclusions_of(db=db, participant_ids=ids)],
            "admin_action": [_row(a) for a in q.admin_actions_of(db=db, study_run_id=run_id)],
            "game": [_row(g) for g in games],
            "seat": [_row(s) for g in games for s in g.seats],
            "step": [_row(s) for s in db.scalars(select(Step).where(Step.game_id.in_(game_ids)).order_by(Step.id))],
            "game_event": [_row(e) for e in db.scalars(select(GameEvent).where(GameEvent.game_id.in_(game_ids))
                                                        .order_by(GameEvent.id))],
        }
        buffer = io.BytesIO()
        with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
            archive.writestr("config.json", json.dumps(run.config, indent=2))
            archive.writestr("README.txt", f"Raw export of study run {run.id} ({run.name} {run.config_version}), "
                             f"{datetime.now(UTC).isoformat()}; pilot participants "
                             f"{'included' if include_pilot else 'left out'}. One CSV per table; JSON in cells. "
                             "Panel ids (participant.external_id), seat token hashes and the token key are "
                             "never exported.\n\n"
                             + SCORE_DEFINITION)
            for name, rows in tables.items():
                archive.writestr(f"{name}.csv", _csv(rows))
        return buffer.getvalue()

