"""Queries of the study tables: keyword-only functions taking the session."""

from __future__ import annotations

from collections.abc import Sequence
from datetime import UTC, datetime
from typing import Any

from sqlalchemy import and_, func, or_, select
from sqlalchemy.orm import Session

from server.crud import now
from server.models import (
    AdminAction,
    Assignment,
    Exclusion,
    Game,
    GameEvent,
    Participant,
    ParticipantStatus,
    PhaseEvent,
    QuestionnaireResponse,
    Step,
    StudyRun,
    Team,
    TeamStatus,
)

LIVE_UNIT = (TeamStatus.ACTIVE, TeamStatus.COMPLETE)
"""Team statuses that hold a counterbalancing slot; `dropped` and `abandoned` units free theirs (backfill)."""


def runs(*, db: Session) -> Sequence[StudyRun]:
    return db.scalars(select(StudyRun).order_by(StudyRun.id)).all()


def participant_by_code(*, db: Session, code: str) -> Participant | None:
    return db.scalars(select(Participant).where(Participant.code == code.strip().upper())).first()


def participant_by_external_id(*, db: Session, study_run_id: int, external_id: str) -> Participant | None:
    return db.scalars(select(Participant).where(Participant.study_run_id == study_run_id,
                                                Participant.external_id == external_id)).first()


def participants_of(*, db: Session, study_run_id: int) -> Sequence[Participant]:
    rows = select(Participant).where(Participant.study_run_id == study_run_id).order_by(Participant.id)
    return db.scalars(rows).all()


def teams_of(*, db: Session, study_run_id: int) -> Sequence[Team]:
    return db.scalars(select(Team).where(Team.study_run_id == study_run_id).order_by(Team.id)).all()


def members(*, db: Session, team_id: int) -> Sequence[Participant]:
    return db.scalars(select(Participant).where(Participant.team_id == team_id).order_by(Participant.team_seat)).all()


def held_slots(*, db: Session, study_run_id: int, condition: str) -> list[int]:
    """Slots of live and finished teams; dropped and abandoned teams' slots are free again."""
    return list(db.scalars(select(Team.slot).where(Team.study_run_id == study_run_id, Team.condition == condition,
                                                  Team.status.in_(LIVE_UNIT))).all())


def active_teams(*, db: Session, study_run_id: int, formed_before: datetime) -> Sequence[Team]:
    return db.scalars(select(Team).where(Team.study_run_id == study_run_id, Team.status == TeamStatus.ACTIVE,
                                         Team.created_at < formed_before).order_by(Team.id)).all()


def members_last_seen(*, db: Session, team_ids: list[int]) -> dict[int, datetime | None]:
    """Per team: the latest heartbeat (or request) of any of its members."""
    rows = db.execute(select(Participant.team_id, func.max(Participant.last_seen_at))
                      .where(Participant.team_id.in_(team_ids)).group_by(Participant.team_id)).all()
    return {team_id: seen for team_id, seen in rows if team_id is not None}


def games_of_teams(*, db: Session, team_ids: list[int]) -> dict[int, list[int]]:
    """Per team: the ids of the games created for it so far."""
    rows = db.execute(select(Assignment.team_id, Assignment.game_id).where(
        Assignment.team_id.in_(team_ids), Assignment.game_id.is_not(None))).all()
    out: dict[int, list[int]] = {}
    for team_id, game_id in rows:
        if team_id is not None and game_id is not None:
            out.setdefault(team_id, []).append(game_id)
    return out


def last_game_activity(*, db: Session, game_ids: list[int]) -> dict[int, datetime]:
    """Per game: when its last step closed or a seat last connected (the games' signs of life)."""
    out: dict[int, datetime] = {}
    steps = select(Step.game_id, func.max(Step.closed_at)).where(Step.game_id.in_(game_ids)).group_by(Step.game_id)
    joins = select(GameEvent.game_id, func.max(GameEvent.at)).where(
        GameEvent.game_id.in_(game_ids), GameEvent.kind == "connected").group_by(GameEvent.game_id)
    for query in (steps, joins):
        for game_id, at in db.execute(query).all():
            if at is not None:
                out[game_id] = max(out.get(game_id, at), at)
    return out


def step_counts(*, db: Session, game_ids: list[int]) -> dict[int, int]:
    rows = db.execute(select(Step.game_id, func.count()).where(Step.game_id.in_(game_ids)).group_by(Step.game_id))
    return {game_id: n for game_id, n in rows.all()}


def waiting(*, db: Session, study_run_id: int, condition: str, phase_index: int,
            seen_after: datetime) -> Sequence[Participant]:
    """Unmatched, active participants in the waiting room whose tab was heard from after `seen_after`."""
    return db.scalars(select(Participant).where(
        Participant.study_run_id == study_run_id, Participant.condition == condition,
        Participant.phase_index == phase_index, Participant.status == ParticipantStatus.ACTIVE,
        Participant.team_id.is_(None),
        Participant.last_seen_at >= seen_after).order_by(Participant.waiting_since, Participant.id)).all()


def assignment_for(*, db: Session, team_id: int, block: int, position: int) -> Assignment | None:
    return db.scalars(select(Assignment).where(Assignment.team_id == team_id, Assignment.block == block,
                                               Assignment.position == position)).first()


def assignments_of(*, db: Session, study_run_id: int) -> Sequence[Assignment]:
    return db.scalars(select(Assignment).where(Assignment.study_run_id == study_run_id).order_by(Assignment.id)).all()


def practice_of(*, db: Session, participant_id: int) -> Sequence[Assignment]:
    return db.scalars(select(Assignment).where(Assignment.participant_id == participant_id,
                                               Assignment.block.is_(None)).order_by(Assignment.position)).all()


def games_by_id(*, db: Session, game_ids: list[int]) -> dict[int, Game]:
    return {g.id: g for g in db.scalars(select(Game).where(Game.id.in_(game_ids))).all()} if game_ids else {}


def add_phase_event(*, db: Session, participant: Participant, phase: str, kind: str, detail: str = "") -> None:
    db.add(PhaseEvent(participant_id=participant.id, phase_index=participant.phase_index, phase=phase, kind=kind,
                      detail=detail[:256], at=now()))


def phase_events_of(*, db: Session, participant_ids: list[int]) -> Sequence[PhaseEvent]:
    return db.scalars(select(PhaseEvent).where(PhaseEvent.participant_id.in_(participant_ids))
                      .order_by(PhaseEvent.id)).all()


def responses_of(*, db: Session, participant_ids: list[int]) -> Sequence[QuestionnaireResponse]:
    return db.scalars(select(QuestionnaireResponse).where(QuestionnaireResponse.participant_id.in_(participant_ids))
                      .order_by(QuestionnaireResponse.id)).all()


def answers_at(*, db: Session, participant_id: int, phase_index: int) -> dict[str, Any]:
    rows = db.scalars(select(QuestionnaireResponse).where(QuestionnaireResponse.participant_id == participant_id,
                                                          QuestionnaireResponse.phase_index == phase_index)).all()
    return {row.item_id: row.raw for row in rows}


def put_answer(*, db: Session, participant: Participant, phase_index: int, block: int | None,
               partner_label: str | None, instrument_id: str, instrument_version: str, item_id: str, wording: str,
               raw: Any, scored: float | None) -> None:
    """Insert or overwrite one answer (a participant may change an answer until they leave the page)."""
    row = db.scalars(select(QuestionnaireResponse).where(QuestionnaireResponse.participant_id == participant.id,
                                                         QuestionnaireResponse.phase_index == phase_index,
                                                         QuestionnaireResponse.item_id == item_id)).first()
    if row is None:
        row = QuestionnaireResponse(participant_id=participant.id, phase_index=phase_index, item_id=item_id)
        db.add(row)
    row.block, row.partner_label, row.instrument_id = block, partner_label, instrument_id
    row.instrument_version, row.wording, row.raw, row.scored, row.answered_at = (
        instrument_version, wording[:512], raw, scored, now())


def add_admin_action(*, db: Session, study_run_id: int | None, action: str, target: str = "",
                     detail: dict[str, Any] | None = None) -> None:
    db.add(AdminAction(study_run_id=study_run_id, action=action, target=target, detail=detail or {}, at=now()))


def admin_actions_of(*, db: Session, study_run_id: int) -> Sequence[AdminAction]:
    """A run's audit log: its own actions, and the server's (logins, refused ones too) since the run was made."""
    run = db.get(StudyRun, study_run_id)
    since = run.created_at if run is not None else datetime.min.replace(tzinfo=UTC)
    server_wide = and_(AdminAction.study_run_id.is_(None), AdminAction.at >= since)
    return db.scalars(select(AdminAction).where(or_(AdminAction.study_run_id == study_run_id, server_wide))
                      .order_by(AdminAction.id)).all()


def exclusions_of(*, db: Session, participant_ids: list[int]) -> Sequence[Exclusion]:
    return db.scalars(select(Exclusion).where(Exclusion.participant_id.in_(participant_ids))).all()


def assignment_of_game(*, db: Session, game_id: int) -> Assignment | None:
    return db.scalars(select(Assignment).where(Assignment.game_id == game_id)).first()
