"""Request and response bodies of the REST API (pydantic), apart from the ORM tables in `models.py`.

Each response model is exactly the JSON the route sent before it had one (the pages, the bots and the release rely
on it); `tests/server/test_schemas.py` checks that every REST route names one. The participant's views are in
`study_views.py`.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, Field

from server.models import GameStatus, ParticipantStatus, RunStatus, TeamStatus


class Health(BaseModel):
    version: str
    git_commit: str
    database: str
    """"ok", or "error: <what the database said>"."""


class CreateGame(BaseModel):
    layout: str
    seats: list[str] = Field(min_length=1, max_length=9)
    """"human" or "agent:<spec>" per seat."""
    horizon: int | None = Field(default=None, ge=1, le=10_000)
    seed: int = Field(default=0, ge=0, le=2**31 - 1)
    """The agents' seed (each seat's is derived from it)."""


class DemoGame(BaseModel):
    layout: str


class CreatedGame(BaseModel):
    game_id: int
    seat_tokens: list[str | None]
    """A token per human seat, None for an agent's."""


class DemoLayout(BaseModel):
    name: str
    n_agents: int
    description: str


class GameRow(BaseModel):
    """A game in the list of every game."""

    game_id: int
    layout: str
    status: GameStatus
    score: int
    deliveries: int
    seats: list[str]
    """Per seat: "human", or the agent's spec."""
    created_at: str


class StepOut(BaseModel):
    t: int
    actions: list[int]
    sources: list[str]
    rewards: dict[str, list[int]]
    score: int


class EventOut(BaseModel):
    t: int
    kind: str
    seat: int | None
    detail: str
    at: str


class Trajectory(BaseModel):
    game_id: int
    layout: str
    score: int
    deliveries: int
    status: GameStatus
    steps: list[StepOut]
    events: list[EventOut]


class LayoutOut(BaseModel):
    name: str
    grid: list[str]


class SeatLiveness(BaseModel):
    """A seat of a live game (`server.rooms.describe`)."""

    seat: int
    kind: str
    connected: bool
    absent: bool
    last_seen_s: float | None
    """Seconds since the last frame from the seat's socket; None before the first."""


class LiveGame(BaseModel):
    """The spectator's view: the game as it is now."""

    game_id: int
    layout: LayoutOut
    seat_kinds: list[str]
    horizon: int
    t: int
    score: int
    points: int
    snapshot: dict[str, Any]
    waiting_for: list[int]
    agents_waiting: list[int] = []
    """Agent seats still computing their action for the open step (an LLM partner takes seconds)."""
    step_open_s: float | None = None
    """How long the open step has been open [s]."""
    paused: bool
    status: GameStatus
    seats: list[SeatLiveness]


class Frame(BaseModel):
    """The state before step `t`, and the joint action of step `t - 1` that led to it (None for the first)."""

    t: int
    snapshot: dict[str, Any]
    score: int
    points: int
    actions: list[int] | None
    sources: list[str] | None


class SeatMeasures(BaseModel):
    """What one seat did in a game (`overcooked.measures`; docs/measures.md defines each)."""

    seat: int
    chain: int
    """Soup-chain sub-tasks: onions taken and potted, dishes taken, soups plated and served."""
    share: float | None
    """Its part of the team's chain (None while the team did none)."""
    served: int
    hand_offs_given: int
    hand_offs_received: int
    idle: float
    """Share of steps it neither moved, turned nor changed anything."""
    noop_interacts: int


class Replay(BaseModel):
    game_id: int
    layout: LayoutOut
    seat_kinds: list[str]
    agents: list[str | None]
    horizon: int
    status: GameStatus
    score: int
    frames: list[Frame]
    events: list[EventOut]
    measures: list[SeatMeasures] = []
    """What each seat did over the stored steps."""


class Login(BaseModel):
    secret: str = Field(max_length=512)


class NewRun(BaseModel):
    config_toml: str = Field(min_length=1, max_length=200_000)


class NewCodes(BaseModel):
    condition: str
    n: int = Field(ge=1, le=500)
    is_pilot: bool = False


class Reason(BaseModel):
    reason: str = Field(min_length=1, max_length=512)


class Note(BaseModel):
    text: str = Field(min_length=1, max_length=2000)


class Pilot(BaseModel):
    is_pilot: bool


class SeatChoice(BaseModel):
    seat: int = Field(ge=0, le=8)


class Ok(BaseModel):
    ok: bool


class AdminSession(BaseModel):
    is_admin: bool


class ShippedConfig(BaseModel):
    name: str
    toml: str


class RunRow(BaseModel):
    id: int
    name: str
    version: str
    sha256: str
    status: RunStatus
    created_at: str
    conditions: list[str]


class CreatedRun(BaseModel):
    run_id: int


class Codes(BaseModel):
    codes: list[str]
    links: list[str]


class Paused(BaseModel):
    paused: bool


class Replaced(BaseModel):
    seat: int
    agent: str


class TeamEnded(BaseModel):
    games_ended: list[int]


class GameLine(BaseModel):
    """A game as the monitor shows it; without a live room (`live` false), `t` is its stored steps, the lists empty."""

    game_id: int
    layout: str
    partner: str
    status: GameStatus
    score: int
    points: int
    t: int
    live: bool = True
    waiting_for: list[int]
    paused: bool
    pause_reason: str = ""
    """Why a paused game waits, as its players are told (a hold, an absent person, a store refusing writes)."""
    connected: list[int]
    seat_kinds: list[str]
    seats: list[SeatLiveness]
    agents_waiting: list[int] = []
    """Agent seats still computing their action for the open step (an LLM partner takes seconds)."""
    step_open_s: float | None = None
    """How long the open step has been open [s]."""


class MonitorParticipant(BaseModel):
    id: int
    code: str
    external_id: str | None
    condition: str
    team_id: int | None
    phase: str
    phase_index: int
    n_phases: int
    status: ParticipantStatus
    is_pilot: bool
    excluded: str | None
    """The exclusion's reason."""
    is_online: bool
    last_seen_at: str | None
    game: GameLine | None


class MonitorTeam(BaseModel):
    id: int
    condition: str
    slot: int
    order: list[str]
    shown_names: dict[str, str]
    status: TeamStatus
    replaced_seats: dict[str, str]
    games_done: int
    n_games: int
    game: GameLine | None


class ConditionCount(BaseModel):
    n_humans: int
    target_n: int
    units: int


class MonitorRun(BaseModel):
    id: int
    name: str
    version: str
    status: RunStatus
    conditions: dict[str, ConditionCount]
    is_open_enrollment: bool
    abandon_after_s: float | None


class NoteRow(BaseModel):
    target: str
    text: str
    at: str


class LogRow(BaseModel):
    action: str
    target: str
    at: str
    by: str
    reason: str


class Monitor(BaseModel):
    run: MonitorRun
    participants: list[MonitorParticipant]
    teams: list[MonitorTeam]
    notes: list[NoteRow]
    log: list[LogRow]
    """The newest audit rows first."""


class RunGame(BaseModel):
    """A game of a run in the replay list."""

    game_id: int
    status: GameStatus
    layout: str
    score: int
    deliveries: int
    points: int
    steps: int
    horizon: int
    kind: Literal["practice", "block"]
    block: int | None
    position: int
    partner: str
    team_id: int | None
    participants: list[str]
    created_at: str


class SummaryRow(BaseModel):
    condition: str
    layout: str
    partner: str
    games_done: int
    units: int
    mean_points: float
    sem_points: float | None
    mean_score: float
    ai_share: float | None = None
    """The AI seats' part of the team's soup-chain sub-tasks, mean over games (`overcooked.measures`; None: none)."""
    human_idle: float | None = None
    """The human seats' share of idle steps, mean over seats and games."""
    hand_offs: float = 0.0
    """Items put on a counter by one seat and taken by another, mean per game."""
