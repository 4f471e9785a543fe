"""The FastAPI application: its lifespan (warm-up, the abandoned-unit sweep), routers and error mapping.

The routes are in `server/routes/` (games and `/ws`, participant, admin, pages), thin over the services below them
(`games`, `study_flow`, `study_admin`, `spectator`, `room_actions`); study errors become HTTP statuses here only.
"""

from __future__ import annotations

import asyncio
import json
import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path

import numpy as np
from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse
from fastapi.staticfiles import StaticFiles

from agents.specs import AgentSpecError, load_agent, restrict
from overcooked.enums import Action
from overcooked.rules import RulesConfig
from server import room_actions
from server.config import Settings
from server.db import make_engine, make_sessions
from server.deps import LoginLimiter
from server.errors import Conflict, Forbidden, Invalid, NotFound, StudyError
from server.game_loop import RoomConfig
from server.inference import Inference
from server.limits import BodyLimit, SecurityHeaders
from server.release import sweep_partial_releases
from server.rooms import RoomRegistry
from server.routes import admin, games, pages, participant
from server.study_flow import StudyFlow
from server.version import VERSION
from study.protocol import ConfigError, agent_problem, load_config

log = logging.getLogger(__name__)


ZOO = Path(__file__).parents[1] / "agents" / "zoo"


def warm_up() -> list[str]:
    """Load every shipped policy once and run it for two steps, so the first game does not pay for it.

    Not a game: the agents play under the default rules, the horizon the shipped policies were trained at, so
    warming up warns about nothing (`agents.policy.HorizonWarning`).
    """
    from agents.policy import History
    from overcooked.dynamics import step
    from overcooked.layouts import get_layout
    from overcooked.snapshot import to_snapshot
    from overcooked.state import reset

    warmed, rules = [], RulesConfig()
    for meta in sorted(ZOO.glob("*/*/meta.json")):
        spec = str(meta.parent)
        try:
            layout = get_layout(json.loads(meta.read_text())["layout"])
            agent, state = load_agent(spec), reset(layout, 1)
            agent.reset(layout=layout, seat=0, n_agents=layout.n_agents, seed=0, rules=rules)
            history = History(snapshots=[to_snapshot(layout, state, rules)])
            for _ in range(2):
                joint = [agent.act(history)] + [int(Action.STAY)] * (layout.n_agents - 1)
                state, _ = step(layout, state, np.array([joint]), rules)
                history.append(joint, to_snapshot(layout, state, rules))
            warmed.append(spec)
        except (AgentSpecError, ValueError, KeyError):
            continue  # a broken zoo entry is refused when a game asks for it, with its own message
    return warmed


@asynccontextmanager
async def lifespan(app: FastAPI) -> AsyncIterator[None]:
    for stray in await asyncio.to_thread(sweep_partial_releases):  # a server killed during "Download release"
        log.warning("removed the partial release %s", stray)
    app.state.warmed = await asyncio.to_thread(warm_up)
    settings: Settings = app.state.settings
    if settings.study_config is not None:  # e.g. `make serve`: the demo study is open at once
        config = await asyncio.to_thread(load_config, settings.study_config, agent_check=agent_problem)
        app.state.study_run_id = await asyncio.to_thread(app.state.study.enrollment.ensure_run, config)
    sweeper = asyncio.create_task(_sweep_abandoned(app, settings))
    yield
    sweeper.cancel()
    await app.state.rooms.drain()


async def _sweep_abandoned(app: FastAPI, settings: Settings) -> None:
    """Every `sweep_interval_s`: the backfill rule of every open run, and idle games out of memory.

    A silent unit frees its slot on time, and a game no one has been connected to for `room_idle_s` leaves memory.
    """
    flow: StudyFlow = app.state.study
    rooms: RoomRegistry = app.state.rooms
    while True:
        await asyncio.sleep(settings.sweep_interval_s)
        try:
            await asyncio.to_thread(flow.units.sweep_open_runs)
            await room_actions.hold_ended_games(rooms, flow)
            await rooms.evict_idle(settings.room_idle_s)
        except Exception:  # noqa: BLE001 - a failed sweep is retried at the next interval
            log.exception("the abandoned-unit sweep failed")


ERROR_STATUS: dict[type[StudyError], int] = {NotFound: 404, Conflict: 409, Invalid: 422, Forbidden: 403}
"""The HTTP status of each kind of study error; the one place they are mapped."""


async def study_error(request: Request, error: Exception) -> JSONResponse:
    """A refused request as `{"detail": <why>}`, its status by the kind of error (`ERROR_STATUS`)."""
    status = next((code for kind, code in ERROR_STATUS.items() if isinstance(error, kind)), 409)
    return JSONResponse({"detail": str(error)}, status_code=status)


async def config_error(request: Request, error: Exception) -> JSONResponse:
    """An invalid study config (422) with every problem named, for the admin page to list."""
    assert isinstance(error, ConfigError)
    return JSONResponse({"detail": {"message": "invalid study config", "problems": error.problems}}, status_code=422)


def create_app(settings: Settings) -> FastAPI:
    """Build the app for `settings` (tests pass their own)."""
    app = FastAPI(title="ibts play server", version=VERSION, lifespan=lifespan)
    restrict(settings.spec_policy())  # every agent spec this process loads from now on obeys it
    engine = make_engine(settings.database_url)
    sessions = make_sessions(engine)
    room_config = RoomConfig(deadline_s=settings.deadline_s, min_period_s=settings.min_step_period_s,
                             grace_s=settings.grace_s, heartbeat_s=settings.heartbeat_s)
    app.state.settings, app.state.engine, app.state.sessions = settings, engine, sessions
    app.state.login_limiter = LoginLimiter()
    app.state.study = StudyFlow(sessions)
    inference = Inference(workers=settings.agent_workers, window_s=settings.agent_batch_window_s)
    app.state.rooms = RoomRegistry(sessions=sessions, config=room_config, grace_for=app.state.study.grace_for,
                                   inference=inference)
    app.add_middleware(BodyLimit, max_bytes=settings.max_body_bytes)
    app.add_middleware(SecurityHeaders)
    app.add_exception_handler(StudyError, study_error)
    app.add_exception_handler(ConfigError, config_error)
    for router in (games.router, participant.router, admin.router, pages.router):
        app.include_router(router)
    app.mount("/static", StaticFiles(directory=pages.WEB), name="static")
    return app
