"""Database tables (SQLAlchemy 2). Migrations in `migrations/` are generated from these and read by hand."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import JSON, DateTime, ForeignKey, Integer, MetaData, String, UniqueConstraint
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship

NAMING = {
    "ix": "ix_%(column_0_label)s",
    "uq": "uq_%(table_name)s_%(column_0_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}


class Base(DeclarativeBase):
    metadata = MetaData(naming_convention=NAMING)


class Game(Base):
    """One game, with everything needed to replay it: layout, rules, seats, seed, versions."""

    __tablename__ = "game"
    id: Mapped[int] = mapped_column(primary_key=True)
    layout: Mapped[str] = mapped_column(String(64))
    grid: Mapped[list[str]] = mapped_column(JSON)
    rules: Mapped[dict[str, Any]] = mapped_column(JSON)
    seed: Mapped[int] = mapped_column(Integer)
    protocol_version: Mapped[int] = mapped_column(Integer)
    server_commit: Mapped[str] = mapped_column(String(64))
    status: Mapped[str] = mapped_column(String(16), default="running")
    """running | finished."""
    score: Mapped[int] = mapped_column(Integer, default=0)
    deliveries: Mapped[int] = mapped_column(Integer, default=0)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))
    finished_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    seats: Mapped[list[Seat]] = relationship(back_populates="game", order_by="Seat.seat")


class Seat(Base):
    """A seat of a game: a human (by the sha256 of its token) or an agent (by spec and weights hash)."""

    __tablename__ = "seat"
    __table_args__ = (UniqueConstraint("game_id", "seat"),)
    id: Mapped[int] = mapped_column(primary_key=True)
    game_id: Mapped[int] = mapped_column(ForeignKey("game.id", ondelete="CASCADE"), index=True)
    seat: Mapped[int] = mapped_column(Integer)
    kind: Mapped[str] = mapped_column(String(8))
    """human | agent."""
    token_sha256: Mapped[str | None] = mapped_column(String(64), unique=True, nullable=True)
    agent_spec: Mapped[str | None] = mapped_column(String(512), nullable=True)
    agent_sha256: Mapped[str | None] = mapped_column(String(64), nullable=True)
    game: Mapped[Game] = relationship(back_populates="seats")


class Step(Base):
    """One committed step: joint action, who gave each action, rewards, score, the state after it."""

    __tablename__ = "step"
    __table_args__ = (UniqueConstraint("game_id", "t"),)
    id: Mapped[int] = mapped_column(primary_key=True)
    game_id: Mapped[int] = mapped_column(ForeignKey("game.id", ondelete="CASCADE"), index=True)
    t: Mapped[int] = mapped_column(Integer)
    actions: Mapped[list[int]] = mapped_column(JSON)
    sources: Mapped[list[str]] = mapped_column(JSON)
    latency_ms: Mapped[list[float | None]] = mapped_column(JSON)
    sparse: Mapped[list[int]] = mapped_column(JSON)
    shaped: Mapped[list[int]] = mapped_column(JSON)
    score: Mapped[int] = mapped_column(Integer)
    deliveries: Mapped[int] = mapped_column(Integer)
    snapshot: Mapped[dict[str, Any]] = mapped_column(JSON)
    opened_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))
    closed_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))


class GameEvent(Base):
    """Connection and pacing events of a game: connected, disconnected, paused, resumed, superseded."""

    __tablename__ = "game_event"
    id: Mapped[int] = mapped_column(primary_key=True)
    game_id: Mapped[int] = mapped_column(ForeignKey("game.id", ondelete="CASCADE"), index=True)
    t: Mapped[int] = mapped_column(Integer)
    """The step that was open when it happened."""
    kind: Mapped[str] = mapped_column(String(16))
    seat: Mapped[int | None] = mapped_column(Integer, nullable=True)
    detail: Mapped[str] = mapped_column(String(256), default="")
    at: Mapped[datetime] = mapped_column(DateTime(timezone=True))
