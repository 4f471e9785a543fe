"""Experimenter REST behind the admin secret: login (session cookie), runs, links, monitor, controls, data.

Thin over `study_admin` (database work, in a worker thread), `room_actions` (the live rooms) and `spectator`. Every
action that changes something is written to the `admin_action` audit log. Wrong secrets are rate limited per client
address (`deps.LoginLimiter`: 5 a minute, then 429 with Retry-After).
"""

from __future__ import annotations

import asyncio
import html
import secrets
import time
from pathlib import Path
from typing import Any

from fastapi import APIRouter, HTTPException, Request, Response
from fastapi.responses import HTMLResponse

from server import room_actions, spectator, study_admin
from server.deps import (
    ADMIN_COOKIE,
    Admin,
    AppSettings,
    Flow,
    Rooms,
    admin_cookie,
    admin_sessions,
    check_login_rate,
    client_address,
    cookie_session,
    login_limiter,
)
from server.release import ReleaseOptions
from server.schemas import (
    AdminSession,
    Codes,
    CreatedRun,
    LiveGame,
    Login,
    Monitor,
    NewCodes,
    NewRun,
    Note,
    Ok,
    Paused,
    Pilot,
    Reason,
    Replaced,
    Replay,
    RunGame,
    RunRow,
    SeatChoice,
    ShippedConfig,
    SummaryRow,
    TeamEnded,
)
from study.protocol import agent_problem, load_config

router = APIRouter()
CONFIGS = Path(__file__).parents[2] / "study" / "configs"
ZIP: dict[int | str, dict[str, Any]] = {200: {"content": {"application/zip": {}}, "description": "A zip archive."}}
"""The OpenAPI description of a route that answers with a zip file."""
CSV: dict[int | str, dict[str, Any]] = {200: {"content": {"text/csv": {}}, "description": "A CSV table."}}
"""The OpenAPI description of a route that answers with a CSV table."""


@router.post("/api/admin/login")
async def login(body: Login, request: Request, response: Response, flow: Flow, settings: AppSettings) -> Ok:
    if settings.admin_secret is None:
        raise HTTPException(503, "the admin page is disabled: set IBTS_ADMIN_SECRET")
    check_login_rate(request)
    if not secrets.compare_digest(body.secret.encode(), settings.admin_secret.encode()):
        address, limiter = client_address(request), login_limiter(request)
        limiter.refuse(address)
        await asyncio.to_thread(study_admin.audit, flow, None, "login_refused", address, {})
        if limiter.retry_after(address) > 0:  # this try starts a lockout: logged once, not per refused try
            await asyncio.to_thread(study_admin.audit, flow, None, "login_limited", address,
                                    {"tries": limiter.tries, "window_s": limiter.window_s})
        raise HTTPException(401, "wrong admin secret")
    expires = int(time.time() + settings.admin_session_s)
    # Secure behind TLS (the request's scheme, https also behind a proxy that says so: docs/deployment.md)
    session = admin_sessions(request).open(expires)
    response.set_cookie(ADMIN_COOKIE, admin_cookie(settings.admin_secret, expires, session), max_age=int(
        settings.admin_session_s), httponly=True, samesite="strict", path="/", secure=request.url.scheme == "https")
    await asyncio.to_thread(study_admin.audit, flow, None, "login", "", {})
    return Ok(ok=True)


@router.post("/api/admin/logout")
def logout(request: Request, response: Response, settings: AppSettings) -> Ok:
    """End the session: the cookie (and any copy of it) is no longer accepted."""
    if settings.admin_secret is not None:
        session = cookie_session(settings.admin_secret, request.cookies.get(ADMIN_COOKIE))
        if session is not None:
            admin_sessions(request).close(session)
    response.delete_cookie(ADMIN_COOKIE, path="/")
    return Ok(ok=True)


@router.get("/api/admin/session", dependencies=[Admin])
def session() -> AdminSession:
    return AdminSession(is_admin=True)


@router.get("/api/admin/configs", dependencies=[Admin])
def configs() -> list[ShippedConfig]:
    """The shipped study configs, to start a run from."""
    return [ShippedConfig(name=path.name, toml=path.read_text()) for path in sorted(CONFIGS.glob("*.toml"))]


@router.get("/api/admin/runs", dependencies=[Admin])
def runs(flow: Flow) -> list[RunRow]:
    return study_admin.runs(flow)


@router.post("/api/admin/runs", dependencies=[Admin])
async def create_run(body: NewRun, flow: Flow) -> CreatedRun:
    """Validate a TOML config (every agent must load for its layout and seat) and open a run of it."""
    config = await asyncio.to_thread(load_config, body.config_toml, agent_check=agent_problem)
    return CreatedRun(run_id=await asyncio.to_thread(flow.enrollment.create_run, config))


@router.post("/api/admin/runs/{run_id}/codes", dependencies=[Admin])
async def make_codes(run_id: int, body: NewCodes, request: Request, flow: Flow) -> Codes:
    codes = await asyncio.to_thread(flow.enrollment.make_codes, run_id, body.condition, body.n, is_pilot=body.is_pilot)
    base = str(request.base_url).rstrip("/")
    return Codes(codes=codes, links=[f"{base}/study?code={code}" for code in codes])


SHEET_CSP = "default-src 'none'; style-src 'unsafe-inline'; script-src 'unsafe-hashes' " \
    "'sha256-MguIPR6qNR8D3B+eAlK+bIRTZe8t3wkOY4B/56Me9FU='; img-src data:; frame-ancestors 'none'; base-uri 'none'"
"""The link sheet's own policy: its inline style, and its one inline handler (`window.print()`) by hash."""


@router.get("/admin/runs/{run_id}/sheet", dependencies=[Admin], include_in_schema=False)
def sheet(run_id: int, request: Request, flow: Flow) -> HTMLResponse:
    """A printable sheet (A4 or Letter): a card per participant who has not started, with the QR code and the link."""
    import segno

    base = str(request.base_url).rstrip("/")
    name, people = study_admin.unstarted(flow, run_id)
    cards = []
    for p in people:
        link = f"{base}/study?code={p.code}"
        qr = segno.make(link, error="m").svg_inline(scale=4, title=f"QR code of the link for participant {p.code}")
        cards.append(f'<div class="card">{qr}<p class="code">{html.escape(p.code)}</p>'
                     f'<p>{html.escape(p.condition)}{" · pilot" if p.is_pilot else ""}</p>'
                     f'<p class="link">{html.escape(link)}</p></div>')
    title = html.escape(f"{name}: participant links")
    return HTMLResponse(f"""<!doctype html><html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ font-family: system-ui, sans-serif; margin: 1rem; color: #000; }}
.cards {{ display: grid; grid-template-columns: repeat(3, 1fr); gap: .4rem; }}
.card {{ border: 1px dashed #777; padding: .5rem; text-align: center; break-inside: avoid; page-break-inside: avoid; }}
.card p {{ margin: .2rem 0; }}
.code {{ font: 700 1.2rem ui-monospace, monospace; letter-spacing: .08em; }}
.link {{ font: .75rem ui-monospace, monospace; overflow-wrap: anywhere; }}
@page {{ margin: 12mm; }}
@media print {{ .no-print {{ display: none; }} body {{ margin: 0; }} }}
</style></head><body><h1>{title}</h1>
<p class="no-print">Cards for {len(cards)} participants who have not started. Cut along the dashed lines.
<button type="button" onclick="window.print()">Print</button></p>
<div class="cards">{''.join(cards)}</div></body></html>""", headers={"Content-Security-Policy": SHEET_CSP})


@router.get("/api/admin/runs/{run_id}/monitor", dependencies=[Admin])
async def monitor(run_id: int, flow: Flow, rooms: Rooms) -> Monitor:
    """The live monitor; it first applies the backfill rule, so an abandoned unit shows as such (and is logged)."""
    await asyncio.to_thread(flow.units.sweep, run_id)
    await room_actions.hold_ended_games(rooms, flow)
    return await asyncio.to_thread(study_admin.monitor, flow, run_id, dict(rooms.rooms))


@router.get("/api/admin/runs/{run_id}/games", dependencies=[Admin])
async def games(run_id: int, flow: Flow) -> list[RunGame]:
    """The run's games (finished, running, ended early), newest first, for the replay list."""
    return await asyncio.to_thread(study_admin.games_of_run, flow, run_id)


@router.get("/api/admin/runs/{run_id}/summary", dependencies=[Admin])
async def summary(run_id: int, flow: Flow, include_pilot: bool = False) -> list[SummaryRow]:
    return await asyncio.to_thread(study_admin.summary, flow, run_id, include_pilot=include_pilot)


@router.get("/api/admin/runs/{run_id}/export", dependencies=[Admin], response_class=Response, responses=ZIP)
async def export(run_id: int, flow: Flow, include_pilot: bool = False) -> Response:
    """The raw export: a zip of one CSV per table and the config."""
    data = await asyncio.to_thread(study_admin.export, flow, run_id, include_pilot=include_pilot)
    await asyncio.to_thread(study_admin.audit, flow, run_id, "export", "", {"include_pilot": include_pilot})
    return Response(data, media_type="application/zip",
                    headers={"Content-Disposition": f'attachment; filename="study-run-{run_id}.zip"'})


@router.get("/api/admin/runs/{run_id}/completions", dependencies=[Admin], response_class=Response,
            responses=CSV)
async def completions(run_id: int, flow: Flow) -> Response:
    """Who finished with which code, and whose games fell short of the minimum play: the list to pay by."""
    data = await asyncio.to_thread(study_admin.completions, flow, run_id)
    await asyncio.to_thread(study_admin.audit, flow, run_id, "completions", "", {})
    return Response(data, media_type="text/csv",
                    headers={"Content-Disposition": f'attachment; filename="study-run-{run_id}-completions.csv"'})


@router.get("/api/admin/runs/{run_id}/release", dependencies=[Admin], response_class=Response, responses=ZIP)
async def download_release(run_id: int, flow: Flow, include_pilot: bool = False,
                           include_excluded: bool = False) -> Response:
    """The run's dataset release (docs/release.md) as a zip of its directory."""
    options = ReleaseOptions(is_pilot_included=include_pilot, is_excluded_included=include_excluded)
    data = await asyncio.to_thread(study_admin.release, flow, run_id, options)
    await asyncio.to_thread(study_admin.audit, flow, run_id, "release", "",
                            {"include_pilot": include_pilot, "include_excluded": include_excluded})
    return Response(data, media_type="application/zip",
                    headers={"Content-Disposition": f'attachment; filename="study-run-{run_id}-release.zip"'})


@router.post("/api/admin/games/{game_id}/pause", dependencies=[Admin])
async def pause(game_id: int, flow: Flow, rooms: Rooms) -> Paused:
    room = await room_actions.audited_room(rooms, flow, game_id, "pause_game", {})
    await room.hold("the experimenter paused the game")
    return Paused(paused=True)


@router.post("/api/admin/games/{game_id}/resume", dependencies=[Admin])
async def resume(game_id: int, flow: Flow, rooms: Rooms) -> Paused:
    room = await room_actions.audited_room(rooms, flow, game_id, "resume_game", {"absent_seats_get": "STAY"})
    await room.release()
    return Paused(paused=False)


@router.post("/api/admin/games/{game_id}/replace", dependencies=[Admin])
async def replace(game_id: int, body: SeatChoice, flow: Flow, rooms: Rooms) -> Replaced:
    """Put the config's replacement agent in a dropped human seat (this game and the team's later games)."""
    spec = await room_actions.replace_seat(rooms, flow, game_id, body.seat)
    return Replaced(seat=body.seat, agent=spec)


@router.post("/api/admin/teams/{team_id}/end", dependencies=[Admin])
async def end_team(team_id: int, body: Reason, flow: Flow, rooms: Rooms) -> TeamEnded:
    return TeamEnded(games_ended=await room_actions.end_team(rooms, flow, team_id, body.reason))


@router.post("/api/admin/participants/{participant_id}/exclude", dependencies=[Admin])
async def exclude(participant_id: int, body: Reason, flow: Flow) -> Ok:
    await asyncio.to_thread(flow.exclude, participant_id, body.reason)
    return Ok(ok=True)


@router.post("/api/admin/participants/{participant_id}/pilot", dependencies=[Admin])
async def pilot(participant_id: int, body: Pilot, flow: Flow) -> Ok:
    await asyncio.to_thread(study_admin.set_pilot, flow, participant_id, body.is_pilot)
    return Ok(ok=True)


@router.post("/api/admin/participants/{participant_id}/delete", dependencies=[Admin])
async def delete_data(participant_id: int, flow: Flow) -> Ok:
    await asyncio.to_thread(study_admin.delete_data, flow, participant_id)
    return Ok(ok=True)


@router.post("/api/admin/runs/{run_id}/notes", dependencies=[Admin])
async def note(run_id: int, body: Note, flow: Flow, target: str = "") -> Ok:
    await asyncio.to_thread(study_admin.audit, flow, run_id, "note", target[:64], {"text": body.text})
    return Ok(ok=True)


@router.get("/api/admin/games/{game_id}/live", dependencies=[Admin])
def live(game_id: int, flow: Flow, rooms: Rooms) -> LiveGame:
    """The spectator view: the game as it is now (the live room's, with seat liveness, else the last stored step)."""
    return spectator.live(flow, game_id, rooms.rooms.get(game_id))


@router.get("/api/admin/games/{game_id}/replay", dependencies=[Admin])
def replay(game_id: int, flow: Flow) -> Replay:
    """Every state of a game from the start, the joint action and its sources that led to each, and the events."""
    return spectator.replay(flow, game_id)
