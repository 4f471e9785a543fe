"""The server's walk through a study: a participant's phases, their answers, and leaving the study.

The protocol itself (phases, completion rules, assignment, instruments) is data and pure functions in `study/`;
what each phase kind shows, accepts and does is its handler's (`study_phases.HANDLERS`); this module walks the
sequence and stores what happens. Enrollment (runs, codes, open enrollment) is `server.study_enrollment`'s, and
units (matching, assignments, games, the backfill rule) are `server.study_units`'s; `StudyFlow` holds one of each.
No FastAPI here; refusals are `server.errors` kinds. Everything is synchronous database work, run by the handlers
in a worker thread; one lock, shared by the three, serialises matching and game creation, so two tabs never race.
The database's unique constraints back it up where two server processes could race: one participant per panel id
and run, one game per assignment.
"""

from __future__ import annotations

import threading
from typing import Any

from sqlalchemy.orm import Session, sessionmaker

from server import crud
from server import crud_study as q
from server.errors import Conflict, NotFound
from server.models import Exclusion, GameStatus, Participant, ParticipantStatus, StudyRun, Team, TeamStatus
from server.study_enrollment import Enrollment
from server.study_phases import HANDLERS, PRACTICE, PhaseContext
from server.study_units import Units, current_phase, finish
from server.study_views import Completion, ParticipantView, PhaseOut, Stored, Teammate
from study.protocol import Phase, StudyConfig, blocking_reason, parse_config, phases

_aware = crud.aware


class StudyFlow:
    def __init__(self, sessions: sessionmaker[Session]) -> None:
        self.sessions = sessions
        self.lock = threading.Lock()
        self._configs: dict[int, StudyConfig] = {}
        self.work: dict[tuple[int, int], Any] = {}
        """(game id, steps) -> a finished game's `study_admin.GameWork`: its measures are replayed once."""
        self.units = Units(sessions, self.lock, self.config)
        """Matching, units, their games, the backfill rule (`server.study_units`)."""
        self.enrollment = Enrollment(sessions, self.lock, self.config, self.units)
        """Runs, codes, open enrollment (`server.study_enrollment`)."""

    def config(self, run: StudyRun) -> StudyConfig:
        if run.id not in self._configs:
            self._configs[run.id] = parse_config(run.config)
        return self._configs[run.id]

    def grace_for(self, db: Session, game_id: int) -> float | None:
        """The grace period of a study game's config (None: not a study game, or the server's default)."""
        assignment = q.assignment_of_game(db=db, game_id=game_id)
        run = db.get(StudyRun, assignment.study_run_id) if assignment is not None else None
        return self.config(run).grace_s if run is not None else None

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
                phase = current_phase(self.config(run), participant)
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
        return PhaseContext(units=self.units, db=db, run=run, config=self.config(run), participant=participant,
                            phase=phase)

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

    def practice(self, code: str) -> ParticipantView:
        """Start another practice game (unlimited practice), alternating the practice layouts.

        While the last practice game still runs, the request describes that game and starts none (a double click).
        """
        with self.lock, self.sessions() as db:
            participant = self._participant(db, code)
            run = db.get(StudyRun, participant.study_run_id)
            assert run is not None
            phase = current_phase(self.config(run), participant)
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
                seat = Units.human_seat(participant, a)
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
                finish(self.config(run), db, participant, ParticipantStatus.WITHDRAWN, None, "the participant withdrew")
            return self._commit(db, run, participant)

    # --- helpers --------------------------------------------------------------------------------------------------
    def _participant(self, db: Session, code: str) -> Participant:
        participant = q.participant_by_code(db=db, code=code)
        if participant is None or participant.status == ParticipantStatus.DELETED:
            raise NotFound("unknown participant code: check the link or the code you typed")
        participant.last_seen_at = crud.now()  # every request with the code is a sign of life (the backfill rule)
        return participant

    def _current(self, db: Session, code: str, phase_index: int) -> tuple[Participant, StudyRun, Phase]:
        participant = self._participant(db, code)
        run = db.get(StudyRun, participant.study_run_id)
        assert run is not None
        if participant.status != ParticipantStatus.ACTIVE:
            raise Conflict(f"this participation is over ({participant.status})")
        if phase_index != participant.phase_index:
            raise Conflict(f"phase {phase_index} is not the current phase ({participant.phase_index}); reload")
        return participant, run, current_phase(self.config(run), participant)

    def exclude(self, participant_id: int, reason: str) -> None:
        with self.sessions() as db:
            participant = db.get(Participant, participant_id)
            if participant is None:
                raise NotFound(f"no participant {participant_id}")
            db.add(Exclusion(participant_id=participant_id, reason=reason, at=crud.now()))
            q.add_admin_action(db=db, study_run_id=participant.study_run_id, action="exclude",
                               target=participant.code, detail={"reason": reason})
            db.commit()

