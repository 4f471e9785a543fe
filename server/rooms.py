"""Live games by id.

A game not in memory (after a restart) is rebuilt from the database by replaying its logged actions
through the engine, and every replayed state is checked against the stored snapshot.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from datetime import datetime, timedelta
from typing import Any

import numpy as np
from sqlalchemy.orm import Session, sessionmaker

from agents.match import agent_seed
from agents.policy import Agent, History
from agents.specs import load_agent
from overcooked.dynamics import step
from overcooked.layouts import parse_layout
from overcooked.rules import RulesConfig
from overcooked.snapshot import to_snapshot
from overcooked.state import reset
from overcooked.trace import first_difference
from server import crud
from server.game_loop import GameRoom, RoomConfig, StepRecord
from server.inference import Inference
from server.writer import Writer


class ReplayMismatch(RuntimeError):
    """A stored game whose logged actions do not reproduce its stored states."""


def _when(monotonic_value: float, anchor: tuple[float, datetime]) -> datetime:
    """Wall-clock time of a `time.monotonic()` reading, given one (monotonic, wall) pair."""
    return anchor[1] + timedelta(seconds=monotonic_value - anchor[0])


@dataclass
class RoomRegistry:
    """The process's live games (game state lives in this one process; see docs/deployment.md, "One process")."""

    sessions: sessionmaker[Session]
    config: RoomConfig
    grace_for: Callable[[Session, int], float | None] | None = None
    """A game's own grace period (a study config's dropout rule), or None for `config.grace_s`."""
    rooms: dict[int, GameRoom] = field(default_factory=dict)
    inference: Inference | None = None
    """Where the rooms' agents act (worker threads, batched); None acts inline on the event loop."""
    _lock: asyncio.Lock = field(default_factory=asyncio.Lock)
    writer: Writer | None = None
    """The database writer (group commit); made from `sessions` when not given."""

    def __post_init__(self) -> None:
        if self.writer is None:
            self.writer = Writer(self.sessions)

    async def get(self, game_id: int) -> GameRoom:
        """The live room of a game, rebuilding it from the database if needed."""
        async with self._lock:
            if game_id not in self.rooms:
                room = await asyncio.to_thread(self.rebuild, game_id)
                self.rooms[game_id] = room
                await room.start()
            return self.rooms[game_id]

    def rebuild(self, game_id: int) -> GameRoom:
        """A room for a stored game, replayed from its logged actions (checked against its snapshots)."""
        with self.sessions() as db:
            game = crud.get_game(db=db, game_id=game_id)
            if game is None:
                raise KeyError(f"no game {game_id}")
            steps = crud.steps_of(db=db, game_id=game_id)
            layout = parse_layout(game.grid, name=game.layout)
            rules = RulesConfig(**game.rules)
            agents: dict[int, Agent] = {}
            for seat in game.seats:
                if seat.kind == "agent":
                    agent = load_agent(seat.agent_spec or "")
                    agent.reset(layout=layout, seat=seat.seat, n_agents=layout.n_agents,
                                seed=agent_seed(game.seed, seat.seat), rules=rules)
                    agents[seat.seat] = agent
            state = reset(layout, 1)
            history = History(snapshots=[to_snapshot(layout, state, rules)])
            for record in steps:
                for agent in agents.values():  # agents with memory see the same history again
                    agent.act(history)
                state, _ = step(layout, state, np.array([record.actions]), rules)
                snapshot = to_snapshot(layout, state, rules)
                found = first_difference(record.snapshot, snapshot)
                if found:
                    raise ReplayMismatch(f"game {game_id}, step {record.t}: {found[0]}: stored {found[1]}, "
                                         f"replayed {found[2]}")
                history.append(record.actions, snapshot)
            last = steps[-1] if steps else None
            seat_kinds = [seat.kind for seat in game.seats]
            grace_s = self.grace_for(db, game_id) if self.grace_for is not None else None
        config = self.config if grace_s is None else replace(self.config, grace_s=grace_s)
        anchor = (time.monotonic(), crud.now())
        return GameRoom(game_id=game_id, layout=layout, rules=rules, seat_kinds=seat_kinds, agents=agents,
                        commit=lambda record: self._commit(record, anchor, rules.horizon), config=config,
                        log=lambda kind, seat, detail: self._log(game_id, kind, seat, detail), state=state,
                        score=last.score if last else 0, deliveries=last.deliveries if last else 0,
                        history=history, act=self.inference.act if self.inference is not None else None)

    async def _commit(self, record: StepRecord, anchor: tuple[float, datetime], horizon: int) -> None:
        # Off the event loop, on the one writer thread, in a group commit with the other games' steps.
        assert self.writer is not None
        await self.writer.write(lambda db: crud.add_step(
            db=db, game_id=record.game_id, t=record.t, actions=record.actions, sources=list(record.sources),
            latency_ms=record.latency_ms, sparse=record.sparse, shaped=record.shaped, score=record.score,
            deliveries=record.deliveries, snapshot=record.snapshot, opened_at=_when(record.opened_at, anchor),
            closed_at=_when(record.closed_at, anchor), finished=record.t + 1 >= horizon))

    async def _log(self, game_id: int, kind: str, seat: int | None, detail: str) -> None:
        room = self.rooms.get(game_id)
        t = room.t if room else -1
        assert self.writer is not None
        await self.writer.write(lambda db: crud.add_event(db=db, game_id=game_id, t=t, kind=kind, seat=seat,
                                                          detail=detail))

    async def evict_idle(self, idle_s: float) -> list[int]:
        """Drop the rooms no one has been connected to for `idle_s` (`GameRoom.is_idle`); return their game ids.

        Nothing is lost: a room is its stored game replayed, so the next `get` rebuilds it where it stopped.
        """
        async with self._lock:
            now = time.monotonic()
            idle = [game_id for game_id, room in self.rooms.items() if room.is_idle(idle_s, now)]
            for game_id in idle:
                self.rooms.pop(game_id).close()
            return idle

    async def drain(self) -> None:
        """Shut down: every room commits what is closing and tells its clients (SIGTERM)."""
        for room in list(self.rooms.values()):
            await room.drain()
        if self.inference is not None:
            self.inference.close()
        if self.writer is not None:
            await asyncio.to_thread(self.writer.close)


def describe(room: GameRoom) -> dict[str, Any]:
    """A live game for the monitor: progress, and each seat's liveness (seconds since its socket's last frame)."""
    now = time.monotonic()
    seats = [{"seat": seat, "kind": kind, "connected": seat in room.clients, "absent": seat in room.absent,
              "last_seen_s": round(now - room.last_seen[seat], 1) if seat in room.last_seen else None}
             for seat, kind in enumerate(room.seat_kinds)]
    return {"game_id": room.game_id, "t": room.t, "score": room.score, "points": room.points,
            "deliveries": room.deliveries, "is_over": room.is_over, "paused": room.paused, "phase": room.phase.value,
            "waiting_for": room.people_awaited(), "agents_waiting": room.agents_awaited(),
            "step_open_s": room.step_open_s(), "seats": seats}
