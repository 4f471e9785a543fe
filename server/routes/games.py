"""Games outside a study: create and list them (admin), the public demo, the health check, and the `/ws` socket."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, Request, WebSocket
from sqlalchemy import text

from server import games, ws
from server.deps import Admin, AppSettings, DbSession, Rooms, throttle
from server.schemas import CreatedGame, CreateGame, DemoGame, DemoLayout, GameRow, Health, Trajectory
from server.version import VERSION, git_commit

router = APIRouter()


@router.get("/healthz")
def healthz(db: DbSession, rooms: Rooms) -> Health:
    """The database answers reads, and took the last write the games asked of it."""
    try:
        db.execute(text("SELECT 1"))
        database = "ok"
    except Exception as error:  # report, do not crash the health check
        database = f"error: {error}"
    refusal = rooms.writer.refusal if rooms.writer is not None else None
    if database == "ok" and refusal is not None:
        database = f"error: the last write was refused ({refusal})"
    return Health(version=VERSION, git_commit=git_commit(), database=database)


@router.post("/api/games", dependencies=[Admin])
def create_game(body: CreateGame, db: DbSession, settings: AppSettings) -> CreatedGame:
    """A game with a seat per spec: a token per human seat; unknown layouts and unloadable agents are refused."""
    return games.game_of_seats(db=db, layout_name=body.layout, seats=body.seats,
                               horizon=body.horizon or settings.horizon, seed=body.seed)


@router.get("/api/games", dependencies=[Admin])
def list_games(db: DbSession) -> list[GameRow]:
    return games.game_rows(db=db)


@router.get("/api/games/{game_id}/trajectory", dependencies=[Admin])
def trajectory(game_id: int, db: DbSession) -> Trajectory:
    return games.trajectory(db=db, game_id=game_id)


@router.get("/api/demo/layouts")
def demo_layouts() -> list[DemoLayout]:
    return games.demo_layouts()


@router.post("/api/demo")
def demo(body: DemoGame, request: Request, db: DbSession, settings: AppSettings, rooms: Rooms) -> CreatedGame:
    """A public practice game: humans in every seat but the last, the greedy agent in the last.

    At most `IBTS_DEMO_PER_MIN` a minute per address and `IBTS_DEMO_TOTAL_PER_MIN` from all, and none while
    `IBTS_MAX_ROOMS` games are live.
    """
    throttle(request, "demo", settings.demo_per_min, "practice games", settings.demo_total_per_min)
    if len(rooms.rooms) >= settings.max_rooms:
        raise HTTPException(503, "the server is full: try again in a few minutes", headers={"Retry-After": "60"})
    return games.demo_game(db=db, layout_name=body.layout, horizon=settings.horizon)


@router.websocket("/ws")
async def play(websocket: WebSocket, rooms: Rooms, settings: AppSettings) -> None:
    """One human seat's socket: the game protocol of docs/protocol.md."""
    await websocket.accept()
    await ws.serve(websocket, rooms, rooms.sessions, settings)
