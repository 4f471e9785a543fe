"""One handler per phase kind, after oTree's `Page`: what the page shows, the answers it takes, when it may be left.

`StudyFlow` walks `study.protocol.phases` and asks the current phase's handler (`HANDLERS[phase.kind]`):

- `view`: the kind's part of the participant's view, a pydantic model whose fields join the common ones
  (`study_views.ParticipantView`); `web/js/study.js` mirrors each as a typedef and draws it by kind;
- `accept`: store one answer (the questionnaires and questions; any other kind refuses answers);
- `progress`: what `study.protocol.blocking_reason` needs to decide whether the participant may leave;
- `on_leave` / `on_enter`: what leaving or entering the phase changes (a unit formed, a team complete, ...);
- `refresh`: what a poll of the page does before it is described (the waiting room matches there).

Everything runs inside the flow's lock and one transaction (`PhaseContext.db`); the flow commits. Matching, units and
games go through `PhaseContext.units` (`server.study_units`).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

from pydantic import BaseModel
from sqlalchemy.orm import Session

from server import crud
from server import crud_study as q
from server.errors import Conflict, Invalid
from server.models import Assignment, GameStatus, Participant, ParticipantStatus, StudyRun, Team, TeamStatus
from server.study_units import Units
from server.study_views import (
    ConsentText,
    GameLength,
    Instrument,
    ItemOut,
    PracticeCount,
    Question,
    ScaleOut,
    StudyGame,
    Waiting,
)
from study.instruments import INSTRUMENTS, AnswerError, score_answers
from study.protocol import Phase, PhaseKind, Progress, QuestionConfig, StudyConfig


@dataclass(frozen=True)
class PhaseContext:
    """A participant at their current phase, inside the flow's lock and transaction."""

    units: Units
    db: Session
    run: StudyRun
    config: StudyConfig
    participant: Participant
    phase: Phase


class ConsentView(BaseModel):
    consent: ConsentText


class InstructionsView(BaseModel):
    instructions: str
    length: GameLength


class QuestionsView(BaseModel):
    """Demographics or final questions, with the answers given so far (by question id)."""

    questions: list[Question]
    answers: dict[str, Any]


class QuestionnaireView(BaseModel):
    questionnaire: Instrument
    answers: dict[str, Any]


class PracticeView(BaseModel):
    """How many practice games were played, and the last one (left out before the first)."""

    practice: PracticeCount
    game: StudyGame | None = None


class WaitingView(BaseModel):
    waiting: Waiting


class GameView(BaseModel):
    game: StudyGame


class CompleteView(BaseModel):
    """Nothing of its own: a completed participant's view is the completion (`ParticipantView.completion`)."""


class PhaseHandler:
    """The default of every hook: nothing to show, no answers, nothing to do on leaving or entering."""

    kind: ClassVar[PhaseKind]
    view_model: ClassVar[type[BaseModel]]

    def view(self, ctx: PhaseContext) -> BaseModel:
        return self.view_model()

    def accept(self, ctx: PhaseContext, item_id: str, value: Any) -> None:
        raise Conflict(f"the current phase {ctx.phase.name} takes no answers")

    def progress(self, ctx: PhaseContext, consent_version: str | None) -> Progress:
        return Progress()

    def refresh(self, ctx: PhaseContext) -> None:
        """Before the page is described on a poll or reload."""

    def on_leave(self, ctx: PhaseContext) -> None:
        """After the completion rules let the participant go (the `completed` event is stored)."""

    def on_enter(self, ctx: PhaseContext) -> None:
        """After the participant's phase index moved here (the `entered` event is stored)."""


class ConsentHandler(PhaseHandler):
    kind = "consent"
    view_model = ConsentView

    def view(self, ctx: PhaseContext) -> ConsentView:
        return ConsentView(consent=ConsentText(text=ctx.config.consent_text.strip(),
                                               version=ctx.config.consent_version))

    def progress(self, ctx: PhaseContext, consent_version: str | None) -> Progress:
        """Consent is the version the page showed, sent with "next"; a stale page's version is refused."""
        current = ctx.config.consent_version
        if consent_version is not None and consent_version != current:
            raise Invalid(f"consent version {consent_version!r} is not the current {current!r}")
        return Progress(has_consented=consent_version == current)

    def on_leave(self, ctx: PhaseContext) -> None:
        ctx.participant.consent_version = ctx.config.consent_version


class InstructionsHandler(PhaseHandler):
    kind = "instructions"
    view_model = InstructionsView

    def view(self, ctx: PhaseContext) -> InstructionsView:
        config = ctx.config
        condition = config.conditions[ctx.participant.condition]
        return InstructionsView(instructions=config.instructions.strip(), length=GameLength(
            n_games=len(condition.partners) * len(condition.layouts), horizon=config.horizon,
            practice_horizon=config.practice_horizon, min_practice_games=config.min_practice_games))


class QuestionsHandler(PhaseHandler):
    """Demographics and final questions: only what the config lists is asked, each answer checked when given."""

    view_model = QuestionsView

    def questions(self, config: StudyConfig) -> tuple[QuestionConfig, ...]:
        raise NotImplementedError

    def view(self, ctx: PhaseContext) -> QuestionsView:
        return QuestionsView(questions=[_question(question) for question in self.questions(ctx.config)],
                             answers=_answers(ctx))

    def accept(self, ctx: PhaseContext, item_id: str, value: Any) -> None:
        question = next((x for x in self.questions(ctx.config) if x.id == item_id), None)
        if question is None:
            raise Invalid(f"{self.kind}: unknown question {item_id!r}")
        q.put_answer(db=ctx.db, participant=ctx.participant, phase_index=ctx.participant.phase_index, block=None,
                     partner_label=None, instrument_id=self.kind, instrument_version=ctx.config.version,
                     item_id=item_id, wording=question.label, raw=_check_question(question, value), scored=None)

    def progress(self, ctx: PhaseContext, consent_version: str | None) -> Progress:
        answers = _answers(ctx)
        return Progress(missing_answers=tuple(x.id for x in self.questions(ctx.config)
                                              if x.is_required and answers.get(x.id) in (None, "")))


class DemographicsHandler(QuestionsHandler):
    kind = "demographics"

    def questions(self, config: StudyConfig) -> tuple[QuestionConfig, ...]:
        return config.demographics


class FinalHandler(QuestionsHandler):
    kind = "final"

    def questions(self, config: StudyConfig) -> tuple[QuestionConfig, ...]:
        return config.final_questions


class QuestionnaireHandler(PhaseHandler):
    """An instrument (after a block, about its partner, or at the end); every item is required."""

    kind = "questionnaire"
    view_model = QuestionnaireView

    def view(self, ctx: PhaseContext) -> QuestionnaireView:
        instrument = INSTRUMENTS[ctx.phase.instrument or ""]
        partner = _partner_shown(ctx) or "your partner"
        scale = instrument.scale
        return QuestionnaireView(answers=_answers(ctx), questionnaire=Instrument(
            id=instrument.id, version=instrument.version, title=instrument.title,
            instructions=instrument.instructions.format(partner=partner),
            scale=ScaleOut(kind=scale.kind, minimum=scale.minimum, maximum=scale.maximum, step=scale.step,
                           labels=list(scale.labels)),
            items=[ItemOut(id=item.id, text=instrument.wording(item, partner), left=item.left, right=item.right)
                   for item in instrument.items],
            citation=instrument.citation))

    def accept(self, ctx: PhaseContext, item_id: str, value: Any) -> None:
        """Score one answer at once (so a reload loses nothing); a value off the scale is refused, naming it."""
        instrument = INSTRUMENTS[ctx.phase.instrument or ""]
        try:
            scored = score_answers(instrument, {item_id: value}, is_partial=True)[0]
        except AnswerError as error:
            raise Invalid(str(error)) from None
        item = next(i for i in instrument.items if i.id == item_id)
        partner = _partner_shown(ctx) or "your partner"
        participant, block = ctx.participant, ctx.phase.block
        team = ctx.db.get(Team, participant.team_id) if participant.team_id else None
        label = team.partner_order[block] if team and block is not None else None
        q.put_answer(db=ctx.db, participant=participant, phase_index=participant.phase_index, block=block,
                     partner_label=label, instrument_id=instrument.id, instrument_version=instrument.version,
                     item_id=item_id, wording=instrument.wording(item, partner), raw=scored.raw, scored=scored.scored)

    def progress(self, ctx: PhaseContext, consent_version: str | None) -> Progress:
        answers = _answers(ctx)
        items = INSTRUMENTS[ctx.phase.instrument or ""].items
        return Progress(missing_answers=tuple(item.id for item in items if item.id not in answers))


class PracticeHandler(PhaseHandler):
    """Unlimited practice with the practice partner; in 1h1a, leaving it forms the participant's unit."""

    kind = "practice"
    view_model = PracticeView

    def view(self, ctx: PhaseContext) -> PracticeView:
        played = q.practice_of(db=ctx.db, participant_id=ctx.participant.id)
        count = PracticeCount(n_played=len(played), n_finished=_finished(ctx, played),
                              n_required=ctx.config.min_practice_games)
        if not played:
            return PracticeView(practice=count)
        return PracticeView(practice=count, game=ctx.units.game_view(ctx.db, ctx.run, played[-1], human_seat=0))

    def progress(self, ctx: PhaseContext, consent_version: str | None) -> Progress:
        finished = _finished(ctx, q.practice_of(db=ctx.db, participant_id=ctx.participant.id))
        return Progress(practice_left=max(0, ctx.config.min_practice_games - finished))

    def start(self, ctx: PhaseContext) -> None:
        """Start another practice game, alternating the practice layouts; none while the last one still runs."""
        participant, config = ctx.participant, ctx.config
        layouts = config.conditions[participant.condition].practice_layouts
        played = q.practice_of(db=ctx.db, participant_id=participant.id)
        last = crud.get_game(db=ctx.db, game_id=played[-1].game_id) if played and played[-1].game_id else None
        if last is not None and last.status == GameStatus.RUNNING:
            return  # a second click while one runs starts no other game
        layout = layouts[len(played) % len(layouts)]
        assignment = Assignment(study_run_id=ctx.run.id, participant_id=participant.id, block=None,
                                position=len(played), layout=layout, partner_label="practice",
                                shown_name="practice partner", agent_spec=config.practice_partner, ai_seat=1)
        ctx.db.add(assignment)
        ctx.db.flush()
        ctx.units.create_game(ctx.db, ctx.run, assignment, human_seats=[0], horizon=config.practice_horizon)
        q.add_phase_event(db=ctx.db, participant=participant, phase=ctx.phase.name, kind="practice_game",
                          detail=f"game {assignment.game_id} on {layout}")

    def on_leave(self, ctx: PhaseContext) -> None:
        if ctx.config.conditions[ctx.participant.condition].n_humans == 1:
            ctx.units.form_team(ctx.db, ctx.run, ctx.participant.condition, [ctx.participant])


class WaitingHandler(PhaseHandler):
    """The 2h1a waiting room: every poll matches; the participant may go on once in a unit."""

    kind = "waiting"
    view_model = WaitingView

    def view(self, ctx: PhaseContext) -> WaitingView:
        assert ctx.participant.waiting_since is not None
        waited = (crud.now() - crud.aware(ctx.participant.waiting_since)).total_seconds()
        return WaitingView(waiting=Waiting(waited_s=round(waited, 1), limit_s=ctx.config.waiting_s,
                                           is_matched=ctx.participant.team_id is not None))

    def progress(self, ctx: PhaseContext, consent_version: str | None) -> Progress:
        return Progress(is_matched=ctx.participant.team_id is not None)

    def refresh(self, ctx: PhaseContext) -> None:
        ctx.units.match(ctx.db, ctx.run, ctx.participant)

    def on_enter(self, ctx: PhaseContext) -> None:
        ctx.participant.waiting_since = crud.now()


class GameHandler(PhaseHandler):
    """A block game: the unit's game of this block and kitchen, created on first request."""

    kind = "game"
    view_model = GameView

    def view(self, ctx: PhaseContext) -> GameView:
        assignment = ctx.units.assignment(ctx.db, ctx.run, ctx.participant, ctx.phase)
        seat = ctx.units.human_seat(ctx.participant, assignment)
        return GameView(game=ctx.units.game_view(ctx.db, ctx.run, assignment, human_seat=seat))

    def progress(self, ctx: PhaseContext, consent_version: str | None) -> Progress:
        assignment = ctx.units.assignment(ctx.db, ctx.run, ctx.participant, ctx.phase)
        game = crud.get_game(db=ctx.db, game_id=assignment.game_id) if assignment.game_id else None
        return Progress(is_game_finished=game is not None and game.status == GameStatus.FINISHED)

    def on_leave(self, ctx: PhaseContext) -> None:
        """Leaving the last game of the last block completes the unit (its slot stays held)."""
        condition, phase = ctx.config.conditions[ctx.participant.condition], ctx.phase
        if phase.block == len(condition.partners) - 1 and phase.game == len(condition.layouts) - 1 and \
                ctx.participant.team_id is not None:
            team = ctx.db.get(Team, ctx.participant.team_id)
            assert team is not None
            team.status = TeamStatus.COMPLETE


class CompleteHandler(PhaseHandler):
    """The end: entering it completes the participation with the complete code; it cannot be left."""

    kind = "complete"
    view_model = CompleteView

    def on_enter(self, ctx: PhaseContext) -> None:
        if ctx.participant.status == ParticipantStatus.ACTIVE:
            ctx.participant.status = ParticipantStatus.COMPLETE
            codes = ctx.config.completion_codes
            ctx.participant.completion_code = codes.issue(codes.complete)


PRACTICE = PracticeHandler()
"""The practice phase's handler, which also starts practice games (`POST .../practice`)."""
HANDLERS: dict[str, PhaseHandler] = {handler.kind: handler for handler in (
    ConsentHandler(), DemographicsHandler(), InstructionsHandler(), PRACTICE, WaitingHandler(), GameHandler(),
    QuestionnaireHandler(), FinalHandler(), CompleteHandler())}
"""The handler of each phase kind (`study.protocol.PhaseKind`)."""


def _finished(ctx: PhaseContext, played: Sequence[Assignment]) -> int:
    """How many of these practice games were played to their end."""
    games = q.games_by_id(db=ctx.db, game_ids=[a.game_id for a in played if a.game_id])
    return sum(1 for game in games.values() if game.status == GameStatus.FINISHED)


def _answers(ctx: PhaseContext) -> dict[str, Any]:
    return q.answers_at(db=ctx.db, participant_id=ctx.participant.id, phase_index=ctx.participant.phase_index)


def _partner_shown(ctx: PhaseContext) -> str | None:
    """The name the participant knows the block's partner by (None outside a block or before a unit)."""
    if ctx.phase.block is None or ctx.participant.team_id is None:
        return None
    team = ctx.db.get(Team, ctx.participant.team_id)
    assert team is not None
    return team.shown_names[team.partner_order[ctx.phase.block]]


def _question(question: QuestionConfig) -> Question:
    return Question(id=question.id, label=question.label, kind=question.kind, options=list(question.options),
                    is_required=question.is_required, minimum=question.minimum, maximum=question.maximum)


MAX_TEXT = 2000
"""The most characters a free-text answer may hold (the page's text boxes take no more)."""
_CONTROL = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f\x7f]")
"""Control characters a typed answer never holds (tab, line feed and carriage return are kept)."""


def _check_question(question: QuestionConfig, value: Any) -> Any:
    """The stored value of a demographics or final answer, or `Invalid` saying what is wrong by the question's text."""
    if value in (None, "") and not question.is_required:
        return ""
    label = question.label
    if question.kind == "number":
        if not isinstance(value, int) or isinstance(value, bool):
            raise Invalid(f"{label}: please give a whole number")
        low, high = question.minimum, question.maximum
        if (low is not None and value < low) or (high is not None and value > high):
            wanted = (f"from {low} to {high}" if low is not None and high is not None
                      else f"of at least {low}" if low is not None else f"of at most {high}")
            raise Invalid(f"{label}: please give a number {wanted}")
        return value
    if question.kind == "choice":
        if value not in question.options:
            raise Invalid(f"{label}: please choose one of {', '.join(question.options)}")
        return value
    if not isinstance(value, str):
        raise Invalid(f"{label}: please answer in words")
    if len(value) > MAX_TEXT:
        raise Invalid(f"{label}: please shorten your answer to at most {MAX_TEXT} characters (it has {len(value)})")
    if _CONTROL.search(value):
        raise Invalid(f"{label}: the answer holds a control character, which cannot be stored")
    return value
