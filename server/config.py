"""Server settings: one `Settings`, read from the environment (IBTS_*) and passed to `create_app` explicitly."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from agents.specs import SpecPolicy


class Settings(BaseSettings):
    """Everything the server reads from outside. Nothing else reads the environment."""

    model_config = SettingsConfigDict(env_prefix="IBTS_", frozen=True)

    database_url: str = f"sqlite:///{Path('data') / 'ibts.sqlite3'}"
    """SQLAlchemy URL: SQLite by default (WAL mode), PostgreSQL with postgresql+psycopg://..."""
    admin_secret: str | None = None
    """Bearer secret of the admin API; without one the admin routes refuse every request."""
    grace_s: float = 20.0
    """Wait for a disconnected human before pausing the game [s]."""
    deadline_s: float | None = None
    """Optional per-step deadline for humans [s]; off by default, as in the paper."""
    min_step_period_s: float = 0.0
    """Optional minimum time between steps [s]."""
    horizon: int = Field(default=400, ge=1)
    """Default steps per game."""
    heartbeat_s: float = Field(default=5.0, gt=0)
    """Clients ping at least this often; a socket silent for three intervals is closed as dead [s]."""
    agent_workers: int = Field(default=2, ge=1)
    """Threads that run the agents' inference, off the event loop (one batched call per network at a time)."""
    agent_batch_window_s: float = Field(default=0.0, ge=0)
    """Extra wait before an idle network's first call, to batch more games [s]; 0 batches only what queued."""
    sweep_interval_s: float = Field(default=60.0, gt=0)
    """How often open runs' abandoned units are looked for (the study config's `abandon_after_s`) [s]."""
    hello_timeout_s: float = 10.0
    """A websocket must send `hello` within this time [s]."""
    study_config: Path | None = None
    """A study config (TOML) opened at start: a run for it is created unless one with the same hash is open."""
    admin_session_s: float = 8 * 3600.0
    """How long an admin login lasts [s]."""
    rate_per_s: float = 30.0
    """Frames per second a client may send on average before being throttled."""
    max_body_bytes: int = Field(default=1_048_576, ge=1024)
    """The largest HTTP request body taken; larger ones get 413 [bytes]."""
    demo_per_min: int = Field(default=20, ge=1)
    """Practice games (`POST /api/demo`) one address may create per minute; more get 429."""
    demo_total_per_min: int = Field(default=120, ge=1)
    """Practice games all addresses together may create per minute; more get 429."""
    enroll_per_min: int = Field(default=20, ge=1)
    """Open-enrollment participants one address may create per minute; more get 429."""
    enroll_total_per_min: int = Field(default=120, ge=1)
    """Open-enrollment participants all addresses together may create per minute; more get 429."""
    max_rooms: int = Field(default=500, ge=1)
    """Live games held in memory at most; a new practice game is refused with 503 beyond it."""
    room_idle_s: float = Field(default=900.0, gt=0)
    """A live game no one has been connected to for this long leaves memory; it is rebuilt when someone joins [s]."""
    agent_modules: str = ""
    """Comma-separated modules whose classes an agent spec `package.module:ClassName` may name; empty: none. A
    plug-in runs code in the server, so list only modules you wrote or trust."""
    agent_roots: str = "agents/zoo"
    """Comma-separated folders that policy-directory agent specs must lie below."""

    def spec_policy(self) -> SpecPolicy:
        """The `agents.specs.SpecPolicy` of these settings."""
        return SpecPolicy(modules=frozenset(m.strip() for m in self.agent_modules.split(",") if m.strip()),
                          roots=tuple(Path(r.strip()) for r in self.agent_roots.split(",") if r.strip()))
