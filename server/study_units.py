"""Units of a study: matching people into units, each unit's assignments and games, and the backfill rule.

The backfill rule abandons a unit silent for too long, so that the next unit of its condition takes its slot. A unit
is a `Team` row: the participants who play together (one, or two in a 2-human condition), its slot in its
condition's counterbalanced partner orders, and one `Assignment` per (block, game) whose game is created on first
request. The study phases (`server.study_phases`) call this module when a participant reaches the waiting room or a
game; `server.study_flow.StudyFlow` holds one `Units` and shares its lock, so that matching and game creation never
race with the phase walk.
"""

from __future__ import annotations

import hashlib
import hmac
import threading
from collections.abc import Callable
from datetime import UTC, datetime, timedelta

from sqlalchemy.orm import Session, sessionmaker

from overcooked.layouts import LAYOUTS
from overcooked.rules import RulesConfig
from server import crud
from server import crud_study as q
from server.errors import NotFound
from server.games import SeatSpec, create_game
from server.models import (
    Assignment,
    Exclusion,
    GameStatus,
    Participant,
    ParticipantStatus,
    RunStatus,
    StudyRun,
    Team,
    TeamStatus,
)
from server.study_views import StudyGame
from study.assign import next_slot, order_for_slot, partner_orders, shown_names
from study.protocol import Phase, StudyConfig, phases

_aware = crud.aware


def _latest(*moments: datetime | None) -> datetime:
    """The latest of some database moments (at least one set), comparable with `crud.now()`."""
    return max(m.replace(tzinfo=UTC) if m.tzinfo is None else m for m in moments if m is not None)


def seat_token(run: StudyRun, assignment_id: int, seat: int) -> str:
    """The seat token of a study game: recomputed from the run's key, so the participant code is enough."""
    return hmac.new(run.token_key.encode(), f"{assignment_id}:{seat}".encode(), hashlib.sha256).hexdigest()[:40]


def get_run(db: Session, run_id: int) -> StudyRun:
    """The run `run_id`, or `NotFound`."""
    run = db.get(StudyRun, run_id)
    if run is None:
        raise NotFound(f"no study run {run_id}")
    return run


def current_phase(config: StudyConfig, participant: Participant) -> Phase:
    """The phase a participant is at."""
    return phases(config, participant.condition)[participant.phase_index]


def finish(config: StudyConfig, db: Session, participant: Participant, status: ParticipantStatus, code: str | None,
           detail: str) -> None:
    """Send a participant to the completion page with `status` (no_match, partial, withdrawn, dropped, abandoned)."""
    q.add_phase_event(db=db, participant=participant, phase=current_phase(config, participant).name, kind=status,
                      detail=detail)
    participant.status = status
    participant.completion_code = config.completion_codes.issue(code)
    participant.phase_index = len(phases(config, participant.condition)) - 1


class Units:
    """Matching, units, their games, and the backfill rule, over the flow's sessions, lock and configs."""

    def __init__(self, sessions: sessionmaker[Session], lock: threading.Lock,
                 config: Callable[[StudyRun], StudyConfig]) -> None:
        self.sessions, self.lock, self.config = sessions, lock, config
        self._to_hold: set[int] = set()
        self._hold_lock = threading.Lock()

    # --- matching, teams and games --------------------------------------------------------------------------------
    def match(self, db: Session, run: StudyRun, participant: Participant) -> None:
        """Pair the longest-waiting fresh participant with this one, or give the no-match code after the limit."""
        if participant.team_id is not None:
            return
        config = self.config(run)
        assert participant.waiting_since is not None
        if (crud.now() - _aware(participant.waiting_since)).total_seconds() > config.waiting_s:
            finish(config, db, participant, ParticipantStatus.NO_MATCH, config.completion_codes.no_match,
                   f"no teammate within {config.waiting_s} s")
            return
        fresh = crud.now() - timedelta(seconds=config.stale_s)
        others = [p for p in q.waiting(db=db, study_run_id=run.id, condition=participant.condition,
                                       phase_index=participant.phase_index, seen_after=fresh)
                  if p.id != participant.id]
        if others:
            self.form_team(db, run, participant.condition, [others[0], participant])

    def form_team(self, db: Session, run: StudyRun, condition: str, people: list[Participant]) -> Team:
        config = self.config(run)
        spec = config.conditions[condition]
        self.abandon_silent(db, run)  # abandoned units give their slots back before this unit takes one
        slot = next_slot(q.held_slots(db=db, study_run_id=run.id, condition=condition))
        order = order_for_slot(partner_orders(tuple(spec.partners), seed=config.seed, condition=condition), slot)
        names = shown_names(order)
        team = Team(study_run_id=run.id, condition=condition, slot=slot, partner_order=list(order),
                    shown_names=names, status=TeamStatus.ACTIVE, replaced_seats={}, created_at=crud.now())
        db.add(team)
        db.flush()
        for block, label in enumerate(order):
            for position, layout in enumerate(spec.layouts):
                db.add(Assignment(study_run_id=run.id, team_id=team.id, block=block, position=position,
                                  layout=layout, partner_label=label, shown_name=names[label],
                                  agent_spec=spec.spec(label, layout), ai_seat=spec.seat_of_ai(layout)))
        for seat, person in enumerate(people):
            person.team_id, person.team_seat = team.id, seat
            q.add_phase_event(db=db, participant=person, phase=current_phase(config, person).name, kind="matched",
                              detail=f"team {team.id}, slot {slot}, order {'/'.join(order)}")
        return team

    def assignment(self, db: Session, run: StudyRun, participant: Participant, phase: Phase) -> Assignment:
        """The unit's assignment for a game phase, with its game created on first request."""
        assert participant.team_id is not None and phase.block is not None and phase.game is not None
        assignment = q.assignment_for(db=db, team_id=participant.team_id, block=phase.block, position=phase.game)
        assert assignment is not None
        if assignment.game_id is None:
            team = db.get(Team, participant.team_id)
            assert team is not None
            n_seats = LAYOUTS[assignment.layout].n_agents
            humans = [s for s in range(n_seats) if s != assignment.ai_seat]
            self.create_game(db, run, assignment, human_seats=humans, horizon=self.config(run).horizon,
                             replaced={int(k): v for k, v in team.replaced_seats.items()})
        return assignment

    def create_game(self, db: Session, run: StudyRun, assignment: Assignment, *, human_seats: list[int],
                    horizon: int, replaced: dict[int, str] | None = None) -> None:
        layout = LAYOUTS[assignment.layout]
        seats = [SeatSpec(token_sha256=crud.token_hash(seat_token(run, assignment.id, seat)))
                 if seat in human_seats and seat not in (replaced or {})
                 else SeatSpec(agent_spec=(replaced or {}).get(seat, assignment.agent_spec))
                 for seat in range(layout.n_agents)]
        game = create_game(db=db, layout=layout, seats=seats, rules=RulesConfig(horizon=horizon),
                           seed=self.config(run).seed * 100_000 + assignment.id)
        assignment.game_id = game.id

    def game_view(self, db: Session, run: StudyRun, assignment: Assignment, human_seat: int) -> StudyGame:
        """A game of the participant's as the page shows it, with the seat token (recomputed from the run's key)."""
        game = crud.get_game(db=db, game_id=assignment.game_id) if assignment.game_id else None
        assert game is not None
        return StudyGame(game_id=game.id, token=seat_token(run, assignment.id, human_seat), layout=game.layout,
                         partner=assignment.shown_name, horizon=game.rules["horizon"],
                         is_finished=game.status == GameStatus.FINISHED, deliveries=game.deliveries,
                         score=game.deliveries * RulesConfig(**game.rules).delivery_reward)

    @staticmethod
    def human_seat(participant: Participant, assignment: Assignment) -> int:
        humans = [s for s in range(LAYOUTS[assignment.layout].n_agents) if s != assignment.ai_seat]
        return humans[participant.team_seat or 0]

    # --- abandoned units (the backfill rule) ----------------------------------------------------------------------
    def sweep(self, run_id: int) -> list[int]:
        """Apply the backfill rule to a run now (the monitor calls this); return the games it ended."""
        with self.lock, self.sessions() as db:
            ended = self.abandon_silent(db, get_run(db, run_id))
            db.commit()
            return ended

    def sweep_open_runs(self) -> list[int]:
        """Apply the backfill rule to every open run (the server's periodic sweep); return the games it ended."""
        with self.lock, self.sessions() as db:
            ended = [game for run in q.runs(db=db) if run.status == RunStatus.OPEN
                     for game in self.abandon_silent(db, run)]
            db.commit()
            return ended

    def take_games_to_hold(self) -> list[int]:
        """Games ended by the backfill rule since the last call, for the handlers to pause in their live rooms."""
        with self._hold_lock:
            games, self._to_hold = sorted(self._to_hold), set()
            return games

    def abandon_silent(self, db: Session, run: StudyRun) -> list[int]:
        """Abandon every active unit of `run` silent for the config's `abandon_after_s`; return the games it ended.

        Signs of life: a member's request or heartbeat (`last_seen_at`), a step of the unit's games closing (every
        human seat acted) or a seat connecting to one; the unit's forming counts too. The caller holds the lock.
        """
        limit = self.config(run).abandon_after_s
        if limit is None:
            return []
        cutoff = crud.now() - timedelta(seconds=limit)
        teams = q.active_teams(db=db, study_run_id=run.id, formed_before=cutoff)
        if not teams:
            return []
        seen = q.members_last_seen(db=db, team_ids=[t.id for t in teams])
        last = {t.id: _latest(t.created_at, seen.get(t.id)) for t in teams}
        silent = [t for t in teams if last[t.id] < cutoff]
        if not silent:
            return []
        games = q.games_of_teams(db=db, team_ids=[t.id for t in silent])
        activity = q.last_game_activity(db=db, game_ids=[g for ids in games.values() for g in ids])
        ended: list[int] = []
        for team in silent:
            latest = _latest(last[team.id], *(activity.get(g) for g in games.get(team.id, [])))
            if latest < cutoff:
                ended += self._abandon(db, run, team, latest, limit, games.get(team.id, []))
        with self._hold_lock:
            self._to_hold.update(ended)
        return ended

    def _abandon(self, db: Session, run: StudyRun, team: Team, last: datetime, limit: float,
                 game_ids: list[int]) -> list[int]:
        config = self.config(run)
        reason = (f"abandoned: no sign of life for {limit:g} s (heartbeat, answer or game action); "
                  f"last at {last.isoformat(timespec='seconds')}")
        team.status = TeamStatus.ABANDONED  # frees its slot: the next unit of the condition takes it (backfill)
        codes = []
        for member in q.members(db=db, team_id=team.id):
            if member.status == ParticipantStatus.ACTIVE:
                finish(config, db, member, ParticipantStatus.ABANDONED, config.completion_codes.partial, reason)
                db.add(Exclusion(participant_id=member.id, reason=reason, at=crud.now()))
                codes.append(member.code)
        games = q.games_by_id(db=db, game_ids=game_ids)
        ended = sorted(g.id for g in games.values() if g.status == GameStatus.RUNNING)
        for game_id in ended:
            games[game_id].status = GameStatus.ENDED
        q.add_admin_action(db=db, study_run_id=run.id, action="abandon_team", target=f"team {team.id}",
                           detail={"by": "server", "reason": reason, "condition": team.condition, "slot": team.slot,
                                   "participants": codes, "games_ended": ended})
        return ended
