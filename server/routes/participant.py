"""Participant REST: thin handlers over `StudyFlow` (the protocol lives in `study/`).

Views drop the fields of other phase kinds (`response_model_exclude_unset`), so each phase sends only its own.
"""

from __future__ import annotations

import asyncio

from fastapi import APIRouter, Request, Response
from pydantic import BaseModel, Field, StrictInt, StrictStr

from server import room_actions
from server.deps import AppSettings, Flow, Rooms, throttle
from server.study_views import Enrolled, OpenStudy, ParticipantView, StatusOut, Stored

router = APIRouter(prefix="/api/study")


class Answer(BaseModel):
    phase_index: int = Field(ge=0)
    item_id: str = Field(min_length=1, max_length=64)
    value: StrictInt | StrictStr | None
    """A number, a choice or a text as it was given: `true` is not 1, and "3" is not 3."""


class Advance(BaseModel):
    phase_index: int = Field(ge=0)
    consent_version: str | None = None


class Enroll(BaseModel):
    condition: str | None = None
    external_id: str | None = Field(default=None, max_length=128)


@router.get("/p/{code}", response_model=ParticipantView, response_model_exclude_unset=True)
async def view(code: str, flow: Flow, rooms: Rooms, pid: str | None = None) -> ParticipantView:
    """The current phase; `pid` is a recruitment panel's id, stored apart from the code. Counts as a heartbeat."""
    out = await asyncio.to_thread(flow.view, code, external_id=pid)
    await room_actions.hold_ended_games(rooms, flow)  # matching may have swept abandoned units
    return out


@router.post("/p/{code}/heartbeat")
async def heartbeat(code: str, flow: Flow) -> StatusOut:
    """Mark the participant online; the reply's status lets the page notice an experimenter ending the team."""
    return StatusOut(status=await asyncio.to_thread(flow.heartbeat, code))


@router.post("/p/{code}/answer")
async def answer(code: str, body: Answer, flow: Flow) -> Stored:
    return await asyncio.to_thread(flow.answer, code, body.phase_index, body.item_id, body.value)


@router.post("/p/{code}/advance", response_model=ParticipantView, response_model_exclude_unset=True)
async def advance(code: str, body: Advance, flow: Flow, rooms: Rooms) -> ParticipantView:
    """Leave the phase `phase_index`; a repeated request for a phase already left changes nothing."""
    out = await asyncio.to_thread(flow.advance, code, body.phase_index, consent_version=body.consent_version)
    await room_actions.hold_ended_games(rooms, flow)  # forming a unit may have swept abandoned ones
    return out


@router.post("/p/{code}/practice", response_model=ParticipantView, response_model_exclude_unset=True)
async def practice(code: str, flow: Flow) -> ParticipantView:
    """Start a practice game, or describe the one still running (a double click starts one game)."""
    return await asyncio.to_thread(flow.practice, code)


@router.post("/p/{code}/withdraw", response_model=ParticipantView, response_model_exclude_unset=True)
async def withdraw(code: str, flow: Flow, rooms: Rooms) -> ParticipantView:
    """Withdraw; a game the participant was playing pauses at once (the dropout rule, without the grace period)."""
    return await room_actions.withdraw(rooms, flow, code)


ENROLLED_COOKIE = "ibts_enrolled_{run_id}"
"""The cookie that holds the code a browser was given in a run: its proof when its panel id enrolls again."""
ENROLLED_MAX_AGE_S = 30 * 24 * 3600


@router.post("/runs/{run_id}/enroll")
async def enroll(run_id: int, body: Enroll, request: Request, response: Response, flow: Flow,
                 rooms: Rooms, settings: AppSettings) -> Enrolled:
    """A new participant code, or for a panel id seen before its own code, in the browser that was given it.

    Otherwise a 409 says why not: to that browser, why its participation cannot go on; to any other, nothing
    about anyone.
    """
    name = ENROLLED_COOKIE.format(run_id=run_id)
    # IBTS_ENROLL_PER_MIN a minute per address, IBTS_ENROLL_TOTAL_PER_MIN from all
    throttle(request, "enroll", settings.enroll_per_min, "enrollments", settings.enroll_total_per_min)
    code = await asyncio.to_thread(flow.enrollment.enroll, run_id, body.condition, body.external_id,
                                   request.cookies.get(name))
    response.set_cookie(name, code, max_age=ENROLLED_MAX_AGE_S, httponly=True, samesite="lax", path="/api/study",
                        secure=request.url.scheme == "https")
    await room_actions.hold_ended_games(rooms, flow)
    return Enrolled(code=code)


@router.get("/open")
def open_studies(flow: Flow) -> list[OpenStudy]:
    """Runs anyone may join (open enrollment), for the home page."""
    return flow.enrollment.open_runs()
