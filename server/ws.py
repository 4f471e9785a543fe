"""One websocket's life: hello, attach to its seat, the receive loop, and detach, in one try/finally.

Every way a socket can end (a clean close, a reset, a drop during hello, a superseding tab, a client
that goes silent, a flood) passes through the same `finally`, which detaches the seat so that its
grace timer runs. Outgoing frames go through a `Connection`: a bounded queue drained by one writer
task, so a slow or dead client never blocks the game that broadcasts to it, and a send never raises.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time

from fastapi import WebSocket
from sqlalchemy.orm import Session, sessionmaker

from server import crud, messages
from server.config import Settings
from server.game_loop import GameRoom
from server.rooms import RoomRegistry

log = logging.getLogger(__name__)

QUEUE_LIMIT = 512
"""Frames a client may fall behind by before it is closed as too slow (a game sends a few per second)."""
SILENCE_FACTOR = 3
"""A socket that sends nothing for this many heartbeat intervals is closed as dead."""


class Connection:
    """The server's side of one socket: non-blocking sends in order, and a close that can be asked for twice."""

    def __init__(self, websocket: WebSocket) -> None:
        self.websocket = websocket
        self.queue: asyncio.Queue[messages._Message | None] = asyncio.Queue()
        self.is_closed = False
        self.closed = asyncio.Event()
        """Set once the writer stopped: the socket is closed, or the client went away."""
        self.writer = asyncio.create_task(self._write())

    async def send(self, message: messages._Message) -> None:
        """Queue a frame; never blocks on the network, never raises (a dead socket drops it)."""
        if self.is_closed:
            return
        if self.queue.qsize() >= QUEUE_LIMIT:
            log.warning("closing a client that fell %d frames behind", QUEUE_LIMIT)
            self.close()
            return
        self.queue.put_nowait(message)
        if isinstance(message, messages.Superseded):
            self.close()  # a newer tab holds the seat: this socket says so, then ends

    def close(self) -> None:
        """Send what is queued, then close the socket (idempotent)."""
        if not self.is_closed:
            self.is_closed = True
            self.queue.put_nowait(None)

    async def _write(self) -> None:
        try:
            while (message := await self.queue.get()) is not None:
                await self.websocket.send_text(message.model_dump_json())
        except Exception:  # noqa: BLE001 - whatever the transport raises, the client is gone; the receive loop sees it
            log.debug("a send failed: the client is gone", exc_info=True)
        finally:
            self.is_closed = True
            with contextlib.suppress(Exception):
                await self.websocket.close()
            self.closed.set()


class _Bucket:
    """Token bucket: `rate` frames per second on average, bursts of twice that."""

    def __init__(self, rate: float) -> None:
        self.rate, self.tokens, self.at = rate, 2 * rate, time.monotonic()

    def take(self) -> bool:
        now = time.monotonic()
        self.tokens = min(2 * self.rate, self.tokens + (now - self.at) * self.rate)
        self.at = now
        if self.tokens < 1:
            return False
        self.tokens -= 1
        return True


async def serve(websocket: WebSocket, rooms: RoomRegistry, sessions: sessionmaker[Session],
                settings: Settings) -> None:
    """Run one accepted socket to its end; whatever happens, its seat ends detached."""
    connection = Connection(websocket)
    seat: int | None = None
    room: GameRoom | None = None
    try:
        joined = await _join(connection, sessions, settings)
        if joined is None:
            return
        game_id, seat = joined
        try:
            room = await rooms.get(game_id)
        except Exception as error:  # a game that cannot be rebuilt: tell this client, keep the server up
            log.exception("game %s cannot be opened", game_id)
            await connection.send(messages.Error(code="not_joined",
                                                 message=f"game {game_id} cannot be opened: {error}"))
            return
        await room.attach(seat, connection.send)
        await _receive(connection, room, seat, settings)
    finally:
        if room is not None and seat is not None:
            await room.detach(seat, connection.send)
        connection.close()
        await connection.closed.wait()


async def _frame(connection: Connection, timeout: float) -> str | None:
    """The next text frame ("" for a binary one), or None when the client went away.

    Raises:
        TimeoutError: the client sent nothing for `timeout` seconds.
    """
    try:
        message = await asyncio.wait_for(connection.websocket.receive(), timeout)
    except RuntimeError:  # receive after the socket was closed
        return None
    if message["type"] == "websocket.disconnect":
        return None
    text = message.get("text")
    if text is None:  # a binary frame: answered like any malformed one
        return "" if message.get("bytes") is not None else None
    return str(text)


async def _join(connection: Connection, sessions: sessionmaker[Session], settings: Settings) -> tuple[int, int] | None:
    """Read `hello` and find the seat of its token; on failure queue the error and return None."""
    try:
        frame = await _frame(connection, settings.hello_timeout_s)
    except TimeoutError:  # a lost frame, not a broken client: not terminal, the client may connect again
        await connection.send(messages.Error(code="hello_timeout", message="no hello within the time limit"))
        return None
    if frame is None:
        return None  # gone before saying hello
    hello = messages.parse_client(frame)
    if isinstance(hello, messages.Error):  # the same frame would be refused again: terminal, unlike after joining
        await connection.send(messages.Error(code="bad_hello", message=f"the hello was refused: {hello.message}"))
        return None
    if not isinstance(hello, messages.Hello):
        await connection.send(messages.Error(code="not_joined", message="the first frame must be hello"))
        return None
    if hello.protocol_version != messages.PROTOCOL_VERSION:
        await connection.send(messages.Error(
            code="bad_version", message=f"protocol {hello.protocol_version}; this server speaks "
                                        f"{messages.PROTOCOL_VERSION}"))
        return None

    def lookup() -> tuple[int, int] | None:
        with sessions() as db:
            seat = crud.seat_by_token(db=db, token=hello.seat_token)
            return None if seat is None else (seat.game_id, seat.seat)

    found = await asyncio.to_thread(lookup)
    if found is None:
        await connection.send(messages.Error(code="bad_token",
                                             message="unknown seat token: this game link is not valid"))
    return found


async def _receive(connection: Connection, room: GameRoom, seat: int, settings: Settings) -> None:
    """The joined socket's frames until it ends: actions, pings, and refusals of everything else."""
    bucket, refused = _Bucket(settings.rate_per_s), 0
    silence = SILENCE_FACTOR * room.config.heartbeat_s
    while not connection.is_closed:
        try:
            frame = await _frame(connection, silence)
        except TimeoutError:
            await room.log("silent", seat, f"no frame for {silence:g} s: closed as dead")
            return
        if frame is None or connection.is_closed:
            return  # gone, or superseded / too slow while we waited
        room.seen(seat, connection.send)
        if not bucket.take():
            refused += 1
            await connection.send(messages.Error(code="rate_limited", message="too many frames; slow down"))
            if refused > 10 * settings.rate_per_s:
                return  # a flooding client is cut off; the game goes on
            continue
        message = messages.parse_client(frame)
        if isinstance(message, messages.Error):
            await connection.send(message)
        elif isinstance(message, messages.Action):
            result = await room.submit(seat, message.t, message.action, reply=connection.send)
            if isinstance(result, messages.Error):
                await connection.send(result)
        elif isinstance(message, messages.Ping):
            await connection.send(messages.Pong())
        else:
            await connection.send(messages.Error(code="malformed", message="already joined: hello is only sent once"))
