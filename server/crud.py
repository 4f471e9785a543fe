"""Queries: keyword-only functions taking the session (no model classmethods, no legacy Query)."""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from datetime import UTC, datetime
from typing import Any

from sqlalchemy import select, update
from sqlalchemy.orm import Session

from server.models import Game, GameEvent, GameStatus, Seat, Step


def token_hash(token: str) -> str:
    return hashlib.sha256(token.encode()).hexdigest()


def now() -> datetime:
    return datetime.now(UTC)


def aware(moment: Any) -> Any:
    """SQLite hands back naive datetimes (stored as UTC); make them comparable with `now()`."""
    return moment.replace(tzinfo=UTC) if moment is not None and moment.tzinfo is None else moment


def create_game(*, db: Session, layout: str, grid: list[str], rules: dict[str, Any], seed: int,
                protocol_version: int, server_commit: str, seats: list[dict[str, Any]]) -> Game:
    """Insert a game and its seats (each: kind, token_sha256 or agent_spec + agent_sha256)."""
    game = Game(layout=layout, grid=grid, rules=rules, seed=seed, protocol_version=protocol_version,
                server_commit=server_commit, status=GameStatus.RUNNING, created_at=now())
    game.seats = [Seat(seat=i, **seat) for i, seat in enumerate(seats)]
    db.add(game)
    db.commit()
    return game


def add_step(*, db: Session, game_id: int, t: int, actions: list[int], sources: list[str],
             latency_ms: list[float | None], sparse: list[int], shaped: list[int], score: int, deliveries: int,
             snapshot: dict[str, Any], opened_at: datetime, closed_at: datetime, finished: bool) -> None:
    """Add one step and the game's running totals to the session's transaction (the caller commits)."""
    db.add(Step(game_id=game_id, t=t, actions=actions, sources=sources, latency_ms=latency_ms, sparse=sparse,
                shaped=shaped, score=score, deliveries=deliveries, snapshot=snapshot, opened_at=opened_at,
                closed_at=closed_at))
    totals: dict[str, Any] = {"score": score, "deliveries": deliveries}
    if finished:
        totals |= {"status": GameStatus.FINISHED, "finished_at": closed_at}
    db.execute(update(Game).where(Game.id == game_id).values(**totals))


def list_games(*, db: Session) -> Sequence[Game]:
    return db.scalars(select(Game).order_by(Game.id)).all()


def get_game(*, db: Session, game_id: int) -> Game | None:
    return db.get(Game, game_id)


def steps_of(*, db: Session, game_id: int) -> Sequence[Step]:
    return db.scalars(select(Step).where(Step.game_id == game_id).order_by(Step.t)).all()


def actions_of(*, db: Session, game_ids: Sequence[int]) -> dict[int, list[list[int]]]:
    """The joint actions of each game's committed steps, in step order (one query)."""
    found: dict[int, list[list[int]]] = {game_id: [] for game_id in game_ids}
    if game_ids:
        rows = db.execute(select(Step.game_id, Step.actions).where(Step.game_id.in_(list(game_ids)))
                          .order_by(Step.game_id, Step.t))
        for game_id, actions in rows:
            found[game_id].append(actions)
    return found


def seat_by_token(*, db: Session, token: str) -> Seat | None:
    return db.scalars(select(Seat).where(Seat.token_sha256 == token_hash(token))).first()


def add_event(*, db: Session, game_id: int, t: int, kind: str, seat: int | None, detail: str) -> None:
    """Add one game event to the session's transaction (the caller commits)."""
    db.add(GameEvent(game_id=game_id, t=t, kind=kind, seat=seat, detail=detail, at=now()))


def events_of(*, db: Session, game_id: int) -> Sequence[GameEvent]:
    return db.scalars(select(GameEvent).where(GameEvent.game_id == game_id).order_by(GameEvent.id)).all()
