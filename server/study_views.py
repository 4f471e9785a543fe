"""What the participant page is sent: the view of the current phase, and the small replies of the study REST.

A view is the participant's common part (code, study, status, phase, teammates) plus the part of its phase kind;
a key of another kind is left out of the JSON, not sent as null (the routes drop unset fields).
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel

from server.models import ParticipantStatus
from study.protocol import PhaseKind


class PhaseOut(BaseModel):
    index: int
    total: int
    kind: PhaseKind
    name: str
    block: int | None
    game: int | None
    n_blocks: int
    n_games: int


class Completion(BaseModel):
    code: str | None
    url: str | None
    status: ParticipantStatus


class ConsentText(BaseModel):
    text: str
    version: str


class Question(BaseModel):
    """A demographics or final question (`study.protocol.QuestionConfig`)."""

    id: str
    label: str
    kind: str
    options: list[str]
    is_required: bool
    minimum: int | None
    maximum: int | None


class ScaleOut(BaseModel):
    kind: str
    minimum: int
    maximum: int
    step: int
    labels: list[str]


class ItemOut(BaseModel):
    id: str
    text: str
    """The wording shown, partner name filled in."""
    left: str
    right: str


class Instrument(BaseModel):
    id: str
    version: str
    title: str
    instructions: str
    scale: ScaleOut
    items: list[ItemOut]
    citation: str


class PracticeCount(BaseModel):
    n_played: int
    n_finished: int = 0
    """Practice games played to their end."""
    n_required: int = 0
    """Practice games to finish before the study may start (the config's `min_practice_games`)."""


class StudyGame(BaseModel):
    """A game of the participant's: its seat token, and what the page shows of it."""

    game_id: int
    token: str
    layout: str
    partner: str
    horizon: int
    is_finished: bool
    deliveries: int
    score: int
    """The points participants see: deliveries x the delivery reward."""


class Waiting(BaseModel):
    waited_s: float
    limit_s: float
    is_matched: bool


class Teammate(BaseModel):
    phase: str
    status: ParticipantStatus
    is_online: bool


class GameLength(BaseModel):
    """How long the study's games are, for the instructions."""

    n_games: int
    """Block games in the study (partners x kitchens)."""
    horizon: int
    """Steps per block game."""
    practice_horizon: int
    min_practice_games: int


class ParticipantView(BaseModel):
    """Everything the participant page needs for the current phase; only the current kind's fields are sent."""

    code: str
    study: str
    condition: str
    n_humans: int
    status: ParticipantStatus
    phase: PhaseOut
    completion: Completion | None = None
    consent: ConsentText | None = None
    instructions: str | None = None
    length: GameLength | None = None
    questions: list[Question] | None = None
    questionnaire: Instrument | None = None
    answers: dict[str, Any] | None = None
    practice: PracticeCount | None = None
    waiting: Waiting | None = None
    game: StudyGame | None = None
    teammates: list[Teammate] | None = None


class StatusOut(BaseModel):
    status: ParticipantStatus


class Stored(BaseModel):
    stored: str
    """The item id of the answer stored."""


class Enrolled(BaseModel):
    code: str


class OpenStudy(BaseModel):
    run_id: int
    name: str
    version: str
    conditions: list[str]
