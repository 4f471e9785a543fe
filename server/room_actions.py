"""What the study does to live rooms: pause games the backfill rule ended, a withdrawn seat, experimenter controls.

The study flow and `study_admin` change the database (in a worker thread); these functions then act on the rooms
in the event loop, for the participant and admin routes and the server's periodic sweep.
"""

from __future__ import annotations

import asyncio
from typing import Any

from server import crud_study, study_admin
from server.errors import NotFound
from server.game_loop import GameRoom
from server.rooms import RoomRegistry
from server.study_flow import StudyFlow
from server.study_views import ParticipantView

ABANDONED = "the session ended after a long time without activity"
"""The pause reason of a game whose unit the backfill rule abandoned."""


async def hold_ended_games(rooms: RoomRegistry, flow: StudyFlow) -> None:
    """Pause the live rooms of games the backfill rule ended (their unit was abandoned)."""
    for game_id in flow.units.take_games_to_hold():
        if game_id in rooms.rooms:
            await rooms.rooms[game_id].hold(ABANDONED)


async def withdraw(rooms: RoomRegistry, flow: StudyFlow, code: str) -> ParticipantView:
    """Withdraw a participant; a game they were playing pauses at once (the dropout rule, without the grace)."""
    seats = await asyncio.to_thread(flow.running_seats, code)
    view = await asyncio.to_thread(flow.withdraw, code)
    for game_id, seat in seats:
        if game_id in rooms.rooms:
            await rooms.rooms[game_id].seat_left(seat, "your teammate left the study")
    return view


async def audited_room(rooms: RoomRegistry, flow: StudyFlow, game_id: int, action: str,
                       detail: dict[str, Any]) -> GameRoom:
    """The live room of a game (rebuilt if needed), the experimenter's `action` on it written to the audit log."""
    try:
        room = await rooms.get(game_id)
    except KeyError:
        raise NotFound(f"no game {game_id}") from None
    await asyncio.to_thread(study_admin.audit, flow, _run_of_game(flow, game_id), action, f"game {game_id}", detail)
    return room


def _run_of_game(flow: StudyFlow, game_id: int) -> int | None:
    with flow.sessions() as db:
        assignment = crud_study.assignment_of_game(db=db, game_id=game_id)
        return assignment.study_run_id if assignment else None


async def replace_seat(rooms: RoomRegistry, flow: StudyFlow, game_id: int, seat: int) -> str:
    """Put the config's replacement agent in a dropped human seat (this game and the team's later games)."""
    room = await rooms.get(game_id)
    spec, agent, _ = await asyncio.to_thread(study_admin.replacement, flow, game_id, seat)
    await room.replace(seat, agent, spec)
    return spec


async def end_team(rooms: RoomRegistry, flow: StudyFlow, team_id: int, reason: str) -> list[int]:
    """End a team early and pause its running games; returns those games."""
    games = await asyncio.to_thread(study_admin.end_team, flow, team_id, reason)
    for game_id in games:
        if game_id in rooms.rooms:
            await rooms.rooms[game_id].hold(f"the experimenter ended the team: {reason}")
    return games
