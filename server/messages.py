"""The wire protocol: JSON text frames with a `type` field. This module is its single source of truth.

`web/js/net.js` mirrors these shapes as JSDoc typedefs; a round-trip test keeps them honest. Documented
for people in `docs/protocol.md`.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError

PROTOCOL_VERSION = 1
MAX_FRAME_BYTES = 4096
"""Larger client frames are refused with `error {code: "frame_too_large"}`."""


class _Message(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


# Client -> server.
class Hello(_Message):
    type: Literal["hello"] = "hello"
    seat_token: str = Field(min_length=1, max_length=128)
    protocol_version: int


class Action(_Message):
    type: Literal["action"] = "action"
    t: int = Field(ge=0)
    action: int = Field(ge=0, le=5)
    """0..5 in the reference order NORTH, SOUTH, EAST, WEST, STAY, INTERACT."""


class Ping(_Message):
    type: Literal["ping"] = "ping"


ClientMessage = Annotated[Hello | Action | Ping, Field(discriminator="type")]


# Server -> client.
class LayoutInfo(_Message):
    name: str
    grid: list[str]


class Welcome(_Message):
    type: Literal["welcome"] = "welcome"
    game_id: int
    seat: int
    n_seats: int
    layout: LayoutInfo
    horizon: int
    seat_kinds: list[Literal["human", "agent"]]
    """Who sits where, so the client can label its own chef and the AI."""
    heartbeat_s: float
    """Send `ping` at least this often [s]: a socket silent for three times as long is closed as dead."""


class State(_Message):
    type: Literal["state"] = "state"
    t: int
    snapshot: dict[str, Any]
    score: int
    """Points shown to participants: the delivery reward per soup delivered so far (no shaping rewards)."""
    deliveries: int
    waiting_for: list[int]
    """Seats whose action for step t is still missing; empty in the final state (t = horizon)."""


class Ack(_Message):
    """The action for step t is taken, not yet stored.

    It is stored with its step, once every seat has acted: `state {t+1}` says the step is stored. Until then a
    server that restarts has lost it and asks for it again (`state {t}` waiting for the seat).
    """

    type: Literal["ack"] = "ack"
    t: int


class GameOver(_Message):
    type: Literal["game_over"] = "game_over"
    score: int
    """The same points as `state.score` in the final state."""
    deliveries: int


class Paused(_Message):
    type: Literal["paused"] = "paused"
    reason: str
    waiting_for: list[int]


class Resumed(_Message):
    type: Literal["resumed"] = "resumed"


class Superseded(_Message):
    type: Literal["superseded"] = "superseded"


class Pong(_Message):
    type: Literal["pong"] = "pong"


ErrorCode = Literal[
    "malformed", "unknown_type", "frame_too_large", "bad_version", "bad_token", "bad_hello", "not_joined",
    "hello_timeout", "step_not_open", "duplicate_action", "game_over", "rate_limited", "paused",
]


class Error(_Message):
    type: Literal["error"] = "error"
    code: ErrorCode
    message: str


ServerMessage = Annotated[
    Welcome | State | Ack | GameOver | Paused | Resumed | Superseded | Pong | Error, Field(discriminator="type")
]

_CLIENT = TypeAdapter(ClientMessage)
_SERVER = TypeAdapter(ServerMessage)
_CLIENT_TYPES = {"hello", "action", "ping"}


def parse_client(frame: str | bytes) -> Hello | Action | Ping | Error:
    """Parse one client frame, or return the `Error` to send back (never raises)."""
    if len(frame) > MAX_FRAME_BYTES:
        return Error(code="frame_too_large", message=f"frames are limited to {MAX_FRAME_BYTES} bytes")
    try:
        return _CLIENT.validate_json(frame)
    except ValidationError as error:
        first = error.errors()[0]
        if first["type"] == "union_tag_invalid" or first["type"] == "union_tag_not_found":
            return Error(code="unknown_type", message=f"unknown message type; expected one of {sorted(_CLIENT_TYPES)}")
        where = ".".join(str(part) for part in first["loc"][1:]) or "frame"
        return Error(code="malformed", message=f"{where}: {first['msg']}")


def parse_server(frame: str | bytes) -> Welcome | State | Ack | GameOver | Paused | Resumed | Superseded | Pong | Error:
    """Parse a server frame (bot clients and tests)."""
    return _SERVER.validate_json(frame)
