"""The server's walk through a study: runs, codes, enrollment, the phase walk, matching, units, study games.

The protocol itself (phases, completion rules, assignment, instruments) is data and pure functions in `study/`;
what each phase kind shows, accepts and does is its handler's (`study_phases.HANDLERS`); this module walks the
sequence, stores what happens and creates the games. No FastAPI here; refusals are `server.errors` kinds.
Everything is synchronous database work, run by the handlers in a worker thread; one lock serialises matching and
game creation, so two tabs never race. The database's unique constraints back it up where two server processes
could race: one participant per panel id and run, one game per assignment.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
import threading
from datetime import UTC, datetime, timedelta
from typing import Any

from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, sessionmaker

from overcooked.layouts import LAYOUTS
from overcooked.rules import RulesConfig
from server import crud
from server import crud_study as q
from server.errors import Conflict, Forbidden, Invalid, NotFound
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
from server.study_phases import HANDLERS, PRACTICE, PhaseContext
from server.study_views import Completion, OpenStudy, ParticipantView, PhaseOut, Stored, StudyGame, Teammate
from study.assign import new_code, next_slot, order_for_slot, partner_orders, shown_names
from study.protocol import Phase, StudyConfig, blocking_reason, parse_config, phases

_aware = crud.aware


def _latest(*moments: datetime | None) -> datetime:
    """The latest of some database moments (at least one set), comparable with `crud.now()`."""
    return max(m.replace(tzinfo=UTC) if m.tzinfo is None else m for m in moments if m is not None)


def seat_token(run: StudyRun, assignment_id: int, seat: int) -> str:
    """The seat token of a study game: recomputed from the run's key, so the participant code is enough."""
    return hmac.new(run.token_key.encode(), f"{assignment_id}:{seat}".encode(), hashlib.sha256).hexdigest()[:40]


_OVER = {
    ParticipantStatus.COMPLETE: "You have already completed this study",
    ParticipantStatus.WITHDRAWN: "You withdrew from this study",
    ParticipantStatus.NO_MATCH: "You took part in this study already (no teammate was found in time)",
    ParticipantStatus.PARTIAL: "Your session in this study was ended early",
    ParticipantStatus.DROPPED: "Your session in this study has ended",
    ParticipantStatus.ABANDONED: "Your session in this study ended after a long time without activity",
}
"""What a returning panel member is told, by the status of their earlier participation."""
TAKEN = ("This panel id has already started this study. If it is yours, go on in the browser you started in, or "
         "enter the participant code you were given on the study page.")
"""The refusal of a panel id enrolled before, to a browser that does not show its code: it names nobody."""


class StudyFlow:
    def __init__(self, sessions: sessionmaker[Session]) -> None:
        self.sessions = sessions
        self.lock = threading.Lock()
        self._configs: dict[int, StudyConfig] = {}
        self.work: dict[tuple[int, int], Any] = {}
        """(game id, steps) -> a finished game's `study_admin.GameWork`: its measures are replayed once."""
        self._to_hold: set[int] = set()
        self._hold_lock = threading.Lock()

    def config(self, run: StudyRun) -> StudyConfig:
        if run.id not in self._configs:
            self._configs[run.id] = parse_config(run.config)
        return self._configs[run.id]

    def grace_for(self, db: Session, game_id: int) -> float | None:
        """The grace period of a study game's config (None: not a study game, or the server's default)."""
        assignment = q.assignment_of_game(db=db, game_id=game_id)
        run = db.get(StudyRun, assignment.study_run_id) if assignment is not None else None
        return self.config(run).grace_s if run is not None else None

    # --- runs and codes -------------------------------------------------------------------------------------------
    def create_run(self, config: StudyConfig) -> int:
        with self.sessions() as db:
            run = StudyRun(name=config.name, config_version=config.version, config_sha256=config.sha256,
                           config=config.to_json(), token_key=secrets.token_hex(32), status=RunStatus.OPEN,
                           created_at=crud.now())
            db.add(run)
            db.flush()
            q.add_admin_action(db=db, study_run_id=run.id, action="create_run",
                               detail={"name": config.name, "version": config.version, "sha256": config.sha256})
            db.commit()
            return run.id

    def ensure_run(self, config: StudyConfig) -> int:
        """The open run of exactly this config (by hash), created if there is none (`make serve`)."""
        with self.sessions() as db:
            for run in q.runs(db=db):
                if run.config_sha256 == config.sha256 and run.status == RunStatus.OPEN:
                    return run.id
        return self.create_run(config)

    def open_runs(self) -> list[OpenStudy]:
        """Runs anyone may join (open and with open enrollment), for the home page."""
        with self.sessions() as db:
            runs = [run for run in q.runs(db=db) if run.status == RunStatus.OPEN]
            return [OpenStudy(run_id=run.id, name=run.name, version=run.config_version,
                              conditions=list(self.config(run).conditions))
                    for run in runs if self.config(run).is_open_enrollment]

    def make_codes(self, run_id: int, condition: str, n: int, *, is_pilot: bool = False) -> list[str]:
        with self.sessions() as db:
            run = self.get_run(db, run_id)
            if condition not in self.config(run).conditions:
                raise Invalid(f"no condition {condition!r} in this study "
                              f"(known: {', '.join(self.config(run).conditions)})")
            codes = [self._new_participant(db, run, condition, None, is_pilot).code for _ in range(n)]
            q.add_admin_action(db=db, study_run_id=run_id, action="make_codes", target=condition,
                               detail={"n": n, "is_pilot": is_pilot, "codes": codes})
            db.commit()
            return codes

    def enroll(self, run_id: int, condition: str | None, external_id: str | None, proof: str | None = None) -> str:
        """Open enrollment: a new code in `condition` (or the condition furthest from its target).

        A panel id seen before in this run gets its own code back only with `proof`, the participant code that the
        same browser was given (the route keeps it in a cookie), so the participant resumes their unit at their
        phase, or is told why not when that participation is over or is in another condition. Without the proof
        the reply is a `Conflict` that says nothing about that participant: knowing someone's panel id is not
        being them. Two enrollments with one panel id at once give one participant (the lock here; across
        processes, the database's unique constraint on (run, panel id)). Without a panel id, a browser that still
        holds the code of an active participant of this run (Back, then the study link) goes on as that participant;
        one whose participation is over starts a new one (the next person at a lab computer).
        """
        external_id = (external_id or "").strip()[:128] or None
        with self.lock, self.sessions() as db:
            run = self.get_run(db, run_id)
            config = self.config(run)
            if not config.is_open_enrollment:
                raise Forbidden("this study takes participants by their personal link only")
            if condition is not None and condition not in config.conditions:
                raise Invalid(f"no condition {condition!r} in this study")
            self._sweep(db, run)
            db.commit()  # an abandoned unit stays abandoned even if this enrollment is refused
            known = q.participant_by_external_id(db=db, study_run_id=run.id, external_id=external_id) \
                if external_id else None
            if known is None and external_id is None and proof:
                same = q.participant_by_code(db=db, code=proof)
                if same is not None and same.study_run_id == run.id and same.status == ParticipantStatus.ACTIVE \
                        and same.external_id is None and condition in (None, same.condition):
                    q.add_phase_event(db=db, participant=same, phase=self._phase(run, same).name, kind="returned",
                                      detail="this browser enrolled again: same code, same phase")
                    same.last_seen_at = crud.now()
                    db.commit()
                    return same.code
            if known is None:
                if run.status != RunStatus.OPEN:
                    raise Forbidden("this study takes no new participants")
                if condition is None:
                    counts = {name: len(q.held_slots(db=db, study_run_id=run.id, condition=name)) / spec.target_n
                              for name, spec in config.conditions.items()}
                    condition = min(counts, key=lambda name: counts[name])
                try:
                    code = self._new_participant(db, run, condition, external_id, False).code
                    db.commit()
                    return code
                except IntegrityError:  # another process enrolled this panel id a moment ago
                    db.rollback()
                    known = q.participant_by_external_id(db=db, study_run_id=run.id, external_id=external_id or "")
                    if known is None:
                        raise
            if proof is None or not secrets.compare_digest(proof.encode(), known.code.encode()):
                raise Conflict(TAKEN)
            code = self._returning(db, run, known, condition)
            known.last_seen_at = crud.now()
            db.commit()
            return code

    def _returning(self, db: Session, run: StudyRun, known: Participant, condition: str | None) -> str:
        """The code of a returning panel member, or `Conflict` saying why they cannot go on."""
        if known.status != ParticipantStatus.ACTIVE or q.exclusions_of(db=db, participant_ids=[known.id]):
            text = _OVER.get(known.status, "The experimenter has ended your participation in this study")
            code = f" Your completion code: {known.completion_code}." if known.completion_code else ""
            raise Conflict(f"{text} (condition {known.condition}); each person takes part only once.{code}")
        if condition is not None and condition != known.condition:
            raise Conflict(f"You are already taking part in this study in condition {known.condition}; this link "
                           f"is for {condition}. Please go on with your {known.condition} link.")
        q.add_phase_event(db=db, participant=known, phase=self._phase(run, known).name, kind="returned",
                          detail="the panel id enrolled again: same code, same phase")
        return known.code

    def _new_participant(self, db: Session, run: StudyRun, condition: str, external_id: str | None,
                         is_pilot: bool) -> Participant:
        code = new_code()
        while q.participant_by_code(db=db, code=code) is not None:
            code = new_code()
        participant = Participant(study_run_id=run.id, code=code, external_id=external_id, condition=condition,
                                  phase_index=0, status=ParticipantStatus.ACTIVE, is_pilot=is_pilot,
                                  created_at=crud.now())
        db.add(participant)
        db.flush()
        return participant

    # --- the participant's view -----------------------------------------------------------------------------------
    def view(self, code: str, *, external_id: str | None = None) -> ParticipantView:
        """Everything the participant page needs for the current phase; also the heartbeat and the matcher."""
        with self.lock, self.sessions() as db:
            participant = self._participant(db, code)
            participant.last_seen_at = crud.now()
            external_id = (external_id or "").strip()[:128]
            if external_id and not participant.external_id and q.participant_by_external_id(
                    db=db, study_run_id=participant.study_run_id, external_id=external_id) is None:
                participant.external_id = external_id
            run = db.get(StudyRun, participant.study_run_id)
            assert run is not None
            if participant.status == ParticipantStatus.ACTIVE:
                phase = self._phase(run, participant)
                HANDLERS[phase.kind].refresh(self._context(db, run, participant, phase))
            return self._commit(db, run, participant)

    def _commit(self, db: Session, run: StudyRun, participant: Participant) -> ParticipantView:
        """Describe the participant's phase (which may create its game), then commit everything at once."""
        out = self._describe(db, run, participant)
        db.commit()
        return out

    def heartbeat(self, code: str) -> ParticipantStatus:
        """Mark the participant as seen now; return their status."""
        with self.sessions() as db:
            participant = self._participant(db, code)
            participant.last_seen_at = crud.now()
            status = participant.status
            db.commit()
            return status

    def _describe(self, db: Session, run: StudyRun, participant: Participant) -> ParticipantView:
        """The common part of the view, and the current phase's part from its handler (while active)."""
        config = self.config(run)
        sequence = phases(config, participant.condition)
        phase = sequence[participant.phase_index]
        condition = config.conditions[participant.condition]
        common = {"code": participant.code, "study": config.name, "condition": participant.condition,
                  "n_humans": condition.n_humans, "status": participant.status,
                  "phase": PhaseOut(index=participant.phase_index, total=len(sequence), kind=phase.kind,
                                    name=phase.name, block=phase.block, game=phase.game,
                                    n_blocks=len(condition.partners), n_games=len(condition.layouts))}
        if participant.status != ParticipantStatus.ACTIVE:
            return ParticipantView.model_validate({**common, "completion": self._completion(config, participant)})
        part = HANDLERS[phase.kind].view(self._context(db, run, participant, phase))
        fields: dict[str, Any] = {name: getattr(part, name) for name in part.model_fields_set}
        if participant.team_id is not None:
            fields["teammates"] = [self._teammate(config, member) for member in q.members(
                db=db, team_id=participant.team_id) if member.id != participant.id]
        return ParticipantView.model_validate({**common, **fields})

    def _teammate(self, config: StudyConfig, member: Participant) -> Teammate:
        seen = _aware(member.last_seen_at)
        is_online = seen is not None and (crud.now() - seen).total_seconds() < config.stale_s
        phase = phases(config, member.condition)[member.phase_index]
        return Teammate(phase=phase.name, status=member.status, is_online=is_online)

    def _completion(self, config: StudyConfig, participant: Participant) -> Completion:
        code = participant.completion_code
        url = config.completion_url.replace("{code}", code) if config.completion_url and code else None
        return Completion(code=code, url=url, status=participant.status)

    def _context(self, db: Session, run: StudyRun, participant: Participant, phase: Phase) -> PhaseContext:
        return PhaseContext(flow=self, db=db, run=run, config=self.config(run), participant=participant, phase=phase)

    # --- answers and advancing ------------------------------------------------------------------------------------
    def answer(self, code: str, phase_index: int, item_id: str, value: Any) -> Stored:
        """Store one answer at once (so a reload loses nothing); the phase's handler refuses a wrong one, naming it."""
        with self.lock, self.sessions() as db:
            participant, run, phase = self._current(db, code, phase_index)
            HANDLERS[phase.kind].accept(self._context(db, run, participant, phase), item_id, value)
            db.commit()
            return Stored(stored=item_id)

    def advance(self, code: str, phase_index: int, *, consent_version: str | None = None) -> ParticipantView:
        """Leave the current phase when its completion rules allow.

        A repeated request for a phase already left changes nothing (a double click or a reload never skips one).
        """
        with self.lock, self.sessions() as db:
            participant = self._participant(db, code)
            run = db.get(StudyRun, participant.study_run_id)
            assert run is not None
            if phase_index < participant.phase_index or participant.status != ParticipantStatus.ACTIVE:
                return self._commit(db, run, participant)
            participant, run, phase = self._current(db, code, phase_index)
            handler, context = HANDLERS[phase.kind], self._context(db, run, participant, phase)
            reason = blocking_reason(phase, handler.progress(context, consent_version))
            if reason:
                raise Conflict(f"cannot leave {phase.name}: {reason}")
            q.add_phase_event(db=db, participant=participant, phase=phase.name, kind="completed")
            handler.on_leave(context)
            self._enter(db, run, participant, participant.phase_index + 1)
            return self._commit(db, run, participant)

    def _enter(self, db: Session, run: StudyRun, participant: Participant, index: int) -> None:
        participant.phase_index = index
        phase = phases(self.config(run), participant.condition)[index]
        q.add_phase_event(db=db, participant=participant, phase=phase.name, kind="entered")
        HANDLERS[phase.kind].on_enter(self._context(db, run, participant, phase))

    def finish(self, db: Session, run: StudyRun, participant: Participant, status: ParticipantStatus, code: str | None,
               detail: str) -> None:
        """Send a participant to the completion page with `status` (no_match, partial, withdrawn, dropped)."""
        q.add_phase_event(db=db, participant=participant, phase=self._phase(run, participant).name, kind=status,
                          detail=detail)
        participant.status = status
        participant.completion_code = self.config(run).completion_codes.issue(code)
        participant.phase_index = len(phases(self.config(run), participant.condition)) - 1

    def practice(self, code: str) -> ParticipantView:
        """Start another practice game (unlimited practice), alternating the practice layouts.

        While the last practice game still runs, the request describes that game and starts none (a double click).
        """
        with self.lock, self.sessions() as db:
            participant = self._participant(db, code)
            run = db.get(StudyRun, participant.study_run_id)
            assert run is not None
            phase = self._phase(run, participant)
            if participant.status != ParticipantStatus.ACTIVE or phase.kind != "practice":
                raise Conflict(f"practice games are for the practice phase (you are at {phase.name})")
            PRACTICE.start(self._context(db, run, participant, phase))
            return self._commit(db, run, participant)

    def running_seats(self, code: str) -> list[tuple[int, int]]:
        """(game id, seat) of every running game in which this participant holds a human seat."""
        with self.sessions() as db:
            participant = self._participant(db, code)
            if participant.team_id is None:
                return []
            mine = [a for a in q.assignments_of(db=db, study_run_id=participant.study_run_id)
                    if a.team_id == participant.team_id and a.game_id is not None]
            games = q.games_by_id(db=db, game_ids=[a.game_id for a in mine if a.game_id is not None])
            found = []
            for a in mine:
                assert a.game_id is not None
                seat = self.human_seat(participant, a)
                if games[a.game_id].status == GameStatus.RUNNING and any(
                        s.seat == seat and s.kind == "human" for s in games[a.game_id].seats):
                    found.append((a.game_id, seat))
            return found

    def withdraw(self, code: str) -> ParticipantView:
        with self.lock, self.sessions() as db:
            participant = self._participant(db, code)
            run = db.get(StudyRun, participant.study_run_id)
            assert run is not None
            if participant.status in (ParticipantStatus.ACTIVE, ParticipantStatus.COMPLETE):
                team = db.get(Team, participant.team_id) if participant.team_id else None
                if team is not None and team.status == TeamStatus.ACTIVE and \
                        self.config(run).conditions[participant.condition].n_humans == 1:
                    team.status = TeamStatus.DROPPED  # frees the unit's order for the next participant
                self.finish(db, run, participant, ParticipantStatus.WITHDRAWN, None, "the participant withdrew")
            return self._commit(db, run, participant)

    # --- matching, teams and games --------------------------------------------------------------------------------
    def match(self, db: Session, run: StudyRun, participant: Participant) -> None:
        """Pair the longest-waiting fresh participant with this one, or give the no-match code after the limit."""
        if participant.team_id is not None:
            return
        config = self.config(run)
        assert participant.waiting_since is not None
        if (crud.now() - _aware(participant.waiting_since)).total_seconds() > config.waiting_s:
            self.finish(db, run, participant, ParticipantStatus.NO_MATCH, config.completion_codes.no_match,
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
        self._sweep(db, run)  # abandoned units give their slots back before this unit takes one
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
            q.add_phase_event(db=db, participant=person, phase=self._phase(run, person).name, kind="matched",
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

    def human_seat(self, participant: Participant, assignment: Assignment) -> int:
        humans = [s for s in range(LAYOUTS[assignment.layout].n_agents) if s != assignment.ai_seat]
        return humans[participant.team_seat or 0]

    # --- abandoned units (the backfill rule) ----------------------------------------------------------------------
    def sweep(self, run_id: int) -> list[int]:
        """Apply the backfill rule to a run now (the monitor calls this); return the games it ended."""
        with self.lock, self.sessions() as db:
            ended = self._sweep(db, self.get_run(db, run_id))
            db.commit()
            return ended

    def sweep_open_runs(self) -> list[int]:
        """Apply the backfill rule to every open run (the server's periodic sweep); return the games it ended."""
        with self.lock, self.sessions() as db:
            ended = [game for run in q.runs(db=db) if run.status == RunStatus.OPEN for game in self._sweep(db, run)]
            db.commit()
            return ended

    def take_games_to_hold(self) -> list[int]:
        """Games ended by the backfill rule since the last call, for the handlers to pause in their live rooms."""
        with self._hold_lock:
            games, self._to_hold = sorted(self._to_hold), set()
            return games

    def _sweep(self, db: Session, run: StudyRun) -> list[int]:
        """Abandon every active unit of `run` silent for the config's `abandon_after_s`; return the games it ended.

        Signs of life: a member's request or heartbeat (`last_seen_at`), a step of the unit's games closing (every
        human seat acted) or a seat connecting to one; the unit's forming counts too.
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
                self.finish(db, run, member, ParticipantStatus.ABANDONED, config.completion_codes.partial, reason)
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

    # --- helpers --------------------------------------------------------------------------------------------------
    def get_run(self, db: Session, run_id: int) -> StudyRun:
        """The run `run_id`, or `NotFound`."""
        run = db.get(StudyRun, run_id)
        if run is None:
            raise NotFound(f"no study run {run_id}")
        return run

    def _participant(self, db: Session, code: str) -> Participant:
        participant = q.participant_by_code(db=db, code=code)
        if participant is None or participant.status == ParticipantStatus.DELETED:
            raise NotFound("unknown participant code: check the link or the code you typed")
        participant.last_seen_at = crud.now()  # every request with the code is a sign of life (the backfill rule)
        return participant

    def _phase(self, run: StudyRun, participant: Participant) -> Phase:
        return phases(self.config(run), participant.condition)[participant.phase_index]

    def _current(self, db: Session, code: str, phase_index: int) -> tuple[Participant, StudyRun, Phase]:
        participant = self._participant(db, code)
        run = db.get(StudyRun, participant.study_run_id)
        assert run is not None
        if participant.status != ParticipantStatus.ACTIVE:
            raise Conflict(f"this participation is over ({participant.status})")
        if phase_index != participant.phase_index:
            raise Conflict(f"phase {phase_index} is not the current phase ({participant.phase_index}); reload")
        return participant, run, self._phase(run, participant)

    def exclude(self, participant_id: int, reason: str) -> None:
        with self.sessions() as db:
            participant = db.get(Participant, participant_id)
            if participant is None:
                raise NotFound(f"no participant {participant_id}")
            db.add(Exclusion(participant_id=participant_id, reason=reason, at=crud.now()))
            q.add_admin_action(db=db, study_run_id=participant.study_run_id, action="exclude",
                               target=participant.code, detail={"reason": reason})
            db.commit()

