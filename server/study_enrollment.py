"""Enrollment in a study: runs, participant codes, and open enrollment with its returning participants.

An experimenter creates a run of a study config and hands out codes (`make_codes`), or a study with open
enrollment takes anyone with its link (`enroll`), in a condition or in the one furthest from its target. A panel
member who enrolls again gets their own code back only with proof that they hold it. `server.study_flow.StudyFlow`
holds one `Enrollment` and shares its lock and configs.
"""

from __future__ import annotations

import secrets
import threading
from collections.abc import Callable

from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, sessionmaker

from server import crud
from server import crud_study as q
from server.errors import Conflict, Forbidden, Invalid
from server.models import Participant, ParticipantStatus, RunStatus, StudyRun
from server.study_units import Units, current_phase, get_run
from server.study_views import OpenStudy
from study.assign import new_code
from study.protocol import StudyConfig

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


class Enrollment:
    """Runs, codes and open enrollment, over the flow's sessions, lock and configs."""

    def __init__(self, sessions: sessionmaker[Session], lock: threading.Lock,
                 config: Callable[[StudyRun], StudyConfig], units: Units) -> None:
        self.sessions, self.lock, self.config, self.units = sessions, lock, config, units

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
            run = get_run(db, run_id)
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
            run = get_run(db, run_id)
            config = self.config(run)
            if not config.is_open_enrollment:
                raise Forbidden("this study takes participants by their personal link only")
            if condition is not None and condition not in config.conditions:
                raise Invalid(f"no condition {condition!r} in this study")
            self.units.abandon_silent(db, run)
            db.commit()  # an abandoned unit stays abandoned even if this enrollment is refused
            known = q.participant_by_external_id(db=db, study_run_id=run.id, external_id=external_id) \
                if external_id else None
            if known is None and external_id is None and proof:
                same = q.participant_by_code(db=db, code=proof)
                if same is not None and same.study_run_id == run.id and same.status == ParticipantStatus.ACTIVE \
                        and same.external_id is None and condition in (None, same.condition):
                    q.add_phase_event(db=db, participant=same, phase=current_phase(config, same).name, kind="returned",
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
        q.add_phase_event(db=db, participant=known, phase=current_phase(self.config(run), known).name, kind="returned",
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
