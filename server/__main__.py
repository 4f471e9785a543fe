"""`python -m server [--host H --port P]` runs the server; `python -m server verify` replays every stored game.

`python -m server release --run N --out DIR [--include-pilot] [--include-excluded]` writes a study run's release.

Settings come from the environment (IBTS_DATABASE_URL, IBTS_ADMIN_SECRET, ...). Migrations are applied
at start-up (`alembic upgrade head`), so a new database is ready at once.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from alembic import command
from alembic.config import Config

from server.config import Settings


def migrate(settings: Settings) -> None:
    """Bring the database to the newest schema."""
    config = Config(str(Path(__file__).parents[1] / "alembic.ini"))
    config.set_main_option("script_location", str(Path(__file__).parents[1] / "migrations"))
    config.set_main_option("sqlalchemy.url", settings.database_url)
    config.attributes["configure_logger"] = False
    command.upgrade(config, "head")


def verify(settings: Settings) -> int:
    """Replay every stored game through the engine; exit 1 on any mismatch of state or score."""
    from server import crud
    from server.db import make_engine, make_sessions
    from server.game_loop import RoomConfig
    from server.rooms import ReplayMismatch, RoomRegistry

    sessions = make_sessions(make_engine(settings.database_url))
    registry = RoomRegistry(sessions=sessions, config=RoomConfig())
    with sessions() as db:
        games = [(g.id, g.score) for g in crud.list_games(db=db)]
    failed = 0
    for game_id, stored_score in games:
        try:
            room = registry.rebuild(game_id)
        except ReplayMismatch as error:
            print(f"MISMATCH {error}")
            failed += 1
            continue
        if room.score != stored_score:
            print(f"MISMATCH game {game_id}: stored score {stored_score}, replayed {room.score}")
            failed += 1
        else:
            print(f"ok game {game_id}: {room.t} steps, score {room.score}")
    print(f"{len(games) - failed}/{len(games)} games replay exactly")
    return 1 if failed else 0


def release(settings: Settings, run_id: int, out: Path, *, pilot: bool, excluded: bool) -> int:
    """Write the release of one study run (`server/release.py`); exit 1 when it cannot."""
    from server.db import make_engine, make_sessions
    from server.errors import StudyError
    from server.release import ReleaseOptions
    from server.release import release as write
    from study.release import ReleaseError

    sessions = make_sessions(make_engine(settings.database_url))
    try:
        with sessions() as db:
            root = write(db, run_id, out, ReleaseOptions(is_pilot_included=pilot, is_excluded_included=excluded))
    except (StudyError, ReleaseError) as error:
        print(f"release failed: {error}", file=sys.stderr)
        return 1
    print(f"release of run {run_id} written to {root}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m server", description=__doc__)
    parser.add_argument("command", nargs="?", choices=["serve", "verify", "migrate", "release"], default="serve")
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=8000)
    parser.add_argument("--run", type=int, help="release: the study run id")
    parser.add_argument("--out", type=Path, help="release: the new directory to write")
    parser.add_argument("--include-pilot", action="store_true", help="release: keep pilot participants")
    parser.add_argument("--include-excluded", action="store_true", help="release: keep excluded units")
    args = parser.parse_args(argv)
    settings = Settings()
    migrate(settings)
    if args.command == "verify":
        return verify(settings)
    if args.command == "release":
        if args.run is None or args.out is None:
            parser.error("release needs --run N and --out DIR")
        return release(settings, args.run, args.out, pilot=args.include_pilot, excluded=args.include_excluded)
    if args.command == "migrate":
        return 0
    serve(settings, args.host, args.port)
    return 0


def serve(settings: Settings, host: str, port: int) -> None:
    """Run uvicorn; on SIGTERM/SIGINT every game first tells its clients, then uvicorn closes the sockets."""
    import asyncio
    from types import FrameType

    import uvicorn

    from server.app import create_app
    from server.messages import MAX_FRAME_BYTES

    app = create_app(settings)
    # a websocket frame larger than a few of the protocol's own limit is cut off by uvicorn before it is buffered
    server = uvicorn.Server(uvicorn.Config(app, host=host, port=port, timeout_graceful_shutdown=5,
                                           ws_max_size=16 * MAX_FRAME_BYTES))
    stop = server.handle_exit

    def handle_exit(sig: int, frame: FrameType | None) -> None:
        loop = asyncio.get_event_loop()

        def drain() -> None:
            task = loop.create_task(app.state.rooms.drain())
            task.add_done_callback(lambda _: stop(sig, frame))

        loop.call_soon_threadsafe(drain)

    server.handle_exit = handle_exit  # type: ignore[method-assign]
    server.run()


if __name__ == "__main__":
    sys.exit(main())
