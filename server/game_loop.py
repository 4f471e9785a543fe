"""One game's lockstep loop, in plain asyncio (no FastAPI): the unit the server, the bots and the tests share.

Step t opens with a `state` message to every connected seat; agents act at once on that same pre-step
state. The step closes when every seat has given exactly one action for t - or, with a deadline, when
it expires (missing humans get STAY, logged `timeout_fill`; seats dropped past their grace period get
`absent_fill` when the room is told to play on instead of pausing). Then the engine steps, the step
is committed through `commit` (the database), and only then is step t+1 broadcast: a client never sees
a state that is not stored.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, Literal

import numpy as np

from agents.policy import Agent, History, rules_warning
from overcooked.dynamics import step
from overcooked.enums import Action
from overcooked.layouts import Layout
from overcooked.rewards import compute_rewards
from overcooked.rules import RulesConfig
from overcooked.snapshot import to_snapshot
from overcooked.state import State, reset
from server import messages

log = logging.getLogger(__name__)

Source = Literal["human", "agent", "agent_error", "timeout_fill", "absent_fill"]
Act = Callable[[Agent, History], Awaitable[int]]
"""Where agents act: `server.inference.Inference.act` (worker threads, batched) in the server."""
Send = Callable[[messages._Message], Awaitable[None]]
Log = Callable[[str, int | None, str], Awaitable[None]]
"""An event logger: (kind, seat, detail)."""
Sleep = Callable[[float], Awaitable[None]]
"""How the room's timers wait [s]: `asyncio.sleep` in the server; tests pass a fake clock's."""


@dataclass(frozen=True)
class StepRecord:
    """Everything logged about one closed step."""

    game_id: int
    t: int
    actions: list[int]
    sources: list[Source]
    latency_ms: list[float | None]
    """Per seat: time from the step opening to the action arriving (None for fills)."""
    sparse: list[int]
    shaped: list[int]
    deliveries: int
    score: int
    """Team score after this step (all sparse + shaped so far)."""
    snapshot: dict[str, Any]
    """The state after the step."""
    opened_at: float
    closed_at: float


@dataclass
class RoomConfig:
    """Pacing and dropout rules of a game."""

    deadline_s: float | None = None
    """Per-step deadline for humans; None (the paper's setting) waits for everyone."""
    min_period_s: float = 0.0
    """Minimum time between step openings [s]."""
    grace_s: float = 20.0
    """How long a disconnected human seat is waited for before the game pauses (or plays on) [s]."""
    on_absent: Literal["pause", "fill"] = "pause"
    """After the grace period: pause the game until the seat returns, or fill it with STAY."""
    heartbeat_s: float = 5.0
    """Clients ping at least this often; a socket silent for three intervals is closed as dead [s]."""
    store_retry_s: float = 1.0
    """After the store refused a step's write: the first wait before writing it again; it doubles up to 30 s [s]."""


STORE_DOWN = "the game's moves cannot be saved right now; it waits and tries again"
"""The pause reason participants and the monitor see while the store refuses a step's write."""


class RoomPhase(StrEnum):
    """What a game is doing. `GameRoom.phase` derives it from the room's facts, so it cannot drift from them.

    Where several hold, the first of these wins: over, the store refusing writes, the experimenter's hold, an
    absent person whose seat is not filled, and running. Every paused phase ends once its fact is gone: the store
    takes the write (`_retry_store`), the experimenter releases the game (`release`), the person comes back or an
    agent takes the seat (`attach`, `replace`); the room then says `resumed` (`_resume`).
    """

    RUNNING = "running"
    """Steps open and close as every seat acts."""
    WAITING = "waiting"
    """Paused: a human seat is absent past its grace period and the dropout rule waits for it."""
    HELD = "held"
    """Paused by the experimenter; only the experimenter resumes it."""
    STORE_DOWN = "store_down"
    """Paused: the store refused the open step's write, which is written again until it is taken."""
    OVER = "over"
    """The last step is stored."""


PAUSED = frozenset({RoomPhase.WAITING, RoomPhase.HELD, RoomPhase.STORE_DOWN})


@dataclass
class _Open:
    t: int
    opened_at: float
    actions: dict[int, tuple[int, Source, float | None]] = field(default_factory=dict)


class GameRoom:
    """A running game: engine state, seats, the open step, and the connected clients."""

    def __init__(self, *, game_id: int, layout: Layout, rules: RulesConfig, seat_kinds: list[str],
                 agents: dict[int, Agent], commit: Callable[[StepRecord], Awaitable[None]],
                 config: RoomConfig | None = None, state: State | None = None, score: int = 0,
                 history: History | None = None, deliveries: int = 0, log: Log | None = None,
                 act: Act | None = None, sleep: Sleep = asyncio.sleep) -> None:
        self.game_id, self.layout, self.rules = game_id, layout, rules
        self.seat_kinds, self.agents, self.commit = seat_kinds, agents, commit
        self.config = config or RoomConfig()
        self.state = state if state is not None else reset(layout, 1)
        self.score, self.deliveries = score, deliveries
        self.history = history or History(snapshots=[to_snapshot(layout, self.state, rules)])
        self.clients: dict[int, Send] = {}
        self.last_seen: dict[int, float] = {}
        """Per human seat: `time.monotonic()` of the last frame from its current connection."""
        self.absent: set[int] = set()
        """Human seats gone past their grace period (or whose participant left), until they come back."""
        self.absent_reason = ""
        """Why the last absent seat is missing, as its `paused` message said."""
        self.hold_reason: str | None = None
        """The experimenter's reason while they hold the game; None when they do not."""
        self.played_without: set[int] = set()
        """Absent seats the experimenter resumed the game without: they get STAY (`absent_fill`) until they return."""
        self.open: _Open | None = None
        self._lock = asyncio.Lock()
        self._timers: dict[str, asyncio.Task[None]] = {}
        self._last_open = 0.0
        self.finished = asyncio.Event()
        self._write_event = log or _no_log
        self.act = act
        """None: agents act inline, on the event loop (plain asyncio tests); else awaited off the loop."""
        self.sleep = sleep
        """Waits out the grace periods and step deadlines (the pacing of `min_period_s` sleeps for real)."""
        self._warned: set[int] = set()
        """ids of the agents whose rules warning (a horizon outside their training) has been logged."""
        self.store_error = ""
        """Why the store refused the open step's write ("" while it accepts them): the game is paused meanwhile."""
        self.idle_since: float | None = time.monotonic()
        """`time.monotonic()` since when no client has been connected (None while one is): see `is_idle`."""

    @property
    def t(self) -> int:
        return int(self.state.t[0])

    async def log(self, kind: str, seat: int | None, detail: str) -> None:
        """Store an event of the game; one the store refuses is logged here and dropped (the game goes on)."""
        try:
            await self._write_event(kind, seat, detail)
        except Exception:  # noqa: BLE001 - an event lost to a failing store must not stop the game's lifecycle
            log.warning("game %d: the store refused the event %s (seat %s): %s", self.game_id, kind, seat, detail,
                        exc_info=True)

    @property
    def is_over(self) -> bool:
        return self.t >= self.rules.horizon

    @property
    def points(self) -> int:
        """The score participants see: the delivery reward per soup (the shaped rewards stay in the data)."""
        return self.deliveries * self.rules.delivery_reward

    def humans(self) -> list[int]:
        return [seat for seat, kind in enumerate(self.seat_kinds) if kind == "human"]

    def waiting_for(self) -> list[int]:
        pending = self.open.actions if self.open else {}
        return [seat for seat in range(len(self.seat_kinds)) if seat not in pending]

    def welcome(self, seat: int) -> messages.Welcome:
        return messages.Welcome(
            game_id=self.game_id, seat=seat, n_seats=len(self.seat_kinds),
            layout=messages.LayoutInfo(name=self.layout.name, grid=list(self.layout.grid)),
            horizon=self.rules.horizon, seat_kinds=self.seat_kinds,  # type: ignore[arg-type]
            heartbeat_s=self.config.heartbeat_s,
        )

    def people_awaited(self) -> list[int]:
        """The human seats whose action for the open step is missing (none once the game is over).

        What participants and the monitor are shown: an agent's action arrives within milliseconds of the step
        opening (off the event loop), so nobody is ever told to wait for the AI.
        """
        return [] if self.is_over else [seat for seat in self.waiting_for() if self.seat_kinds[seat] == "human"]

    def agents_awaited(self) -> list[int]:
        """The agent seats whose action for the open step is still being computed (an LLM's takes seconds)."""
        return [] if self.is_over else [seat for seat in self.waiting_for() if self.seat_kinds[seat] != "human"]

    def step_open_s(self) -> float | None:
        """How long the open step has been open [s]; None between steps."""
        return None if self.open is None or self.is_over else round(time.monotonic() - self.open.opened_at, 2)

    def state_message(self) -> messages.State:
        return messages.State(t=self.t, snapshot=self.history.snapshots[-1], score=self.points,
                              deliveries=self.deliveries, waiting_for=self.people_awaited())

    def game_over(self) -> messages.GameOver:
        return messages.GameOver(score=self.points, deliveries=self.deliveries)

    @property
    def phase(self) -> RoomPhase:
        """What the game is doing now (`RoomPhase`, whose order decides where several facts hold)."""
        if self.is_over:
            return RoomPhase.OVER
        if self.store_error:
            return RoomPhase.STORE_DOWN
        if self.hold_reason is not None:
            return RoomPhase.HELD
        if self.missing():
            return RoomPhase.WAITING
        return RoomPhase.RUNNING

    @property
    def paused(self) -> bool:
        """Whether the game waits (`PAUSED`): no step closes, and actions are refused."""
        return self.phase in PAUSED

    @property
    def is_held(self) -> bool:
        """Paused by the experimenter: only the experimenter resumes it."""
        return self.hold_reason is not None

    def missing(self) -> list[int]:
        """The absent human seats the game waits for (one the experimenter released the game without plays STAY)."""
        return [seat for seat in sorted(self.absent) if self.seat_kinds[seat] == "human" and not self._is_filled(seat)]

    def pause_message(self) -> messages.Paused:
        """The `paused` message for the game as it stands: why it waits, and the absent people it waits for."""
        reasons = {RoomPhase.STORE_DOWN: STORE_DOWN, RoomPhase.HELD: self.hold_reason or ""}
        return messages.Paused(reason=reasons.get(self.phase, self.absent_reason),
                               waiting_for=[] if self.is_held else self.missing())

    def seen(self, seat: int, send: Send) -> None:
        """A frame arrived from `send`'s socket: the seat is alive (when that socket still holds it)."""
        if self.clients.get(seat) == send:
            self.last_seen[seat] = time.monotonic()

    async def start(self) -> None:
        """Open the current step (a new game's step 0, or the next step of a resumed game)."""
        async with self._lock:
            for seat, agent in self.agents.items():
                self._log_rules_warning(seat, agent)
            if self.is_over:
                self.finished.set()
                return
            await self._open_step()
            for seat in self.humans():  # a seat that never shows up pauses the game like one that left
                if seat not in self.clients and f"grace{seat}" not in self._timers:
                    self._timers[f"grace{seat}"] = asyncio.create_task(self._grace_expired(seat))

    async def attach(self, seat: int, send: Send) -> None:
        """Connect a client to a human seat; an older connection of the seat is superseded.

        `send` must not block on the network or raise (`server.ws.Connection.send`); whatever happens
        after this call, the caller must `detach(seat, send)` when its socket ends.
        """
        async with self._lock:
            old = self.clients.get(seat)
            self.clients[seat] = send
            self.last_seen[seat] = time.monotonic()
            self.idle_since = None
            self._cancel(f"grace{seat}")
            if old is not None and old != send:
                await _quietly(old, messages.Superseded())
                await self.log("superseded", seat, "a newer connection took the seat")
            await self.log("connected", seat, "")
            await _quietly(send, self.welcome(seat))
            await _quietly(send, self.state_message())
            if self.is_over:
                await _quietly(send, self.game_over())
                return
            was_paused = self.paused
            self.absent.discard(seat)
            self.played_without.discard(seat)  # if it leaves again, the dropout rule applies again
            if was_paused and not self.paused:
                await self._resume(seat, "the seat is back")
            elif self.paused:  # a reloaded page learns at once that the game waits (and for whom)
                await _quietly(send, self.pause_message())

    async def detach(self, seat: int, send: Send) -> None:
        """A client went away; after the grace period the seat is absent (pause or fill)."""
        async with self._lock:
            if self.clients.get(seat) != send:
                return  # a superseded connection closing changes nothing
            del self.clients[seat]
            if not self.clients:
                self.idle_since = time.monotonic()
            await self.log("disconnected", seat, "")
            if not self.is_over and self.seat_kinds[seat] == "human":
                self._cancel(f"grace{seat}")
                self._timers[f"grace{seat}"] = asyncio.create_task(self._grace_expired(seat))

    async def _grace_expired(self, seat: int) -> None:
        await self.sleep(self.config.grace_s)
        async with self._lock:
            if seat in self.clients or self.is_over or self.seat_kinds[seat] != "human":
                return
            await self._absent(seat, f"{seat_label(seat)} disconnected",
                               f"grace period of {self.config.grace_s} s ran out")

    def _is_filled(self, seat: int) -> bool:
        return self.config.on_absent == "fill" or seat in self.played_without

    async def seat_left(self, seat: int, reason: str) -> None:
        """The participant of a human seat left the study (withdrew): the dropout rule applies now, no grace."""
        async with self._lock:
            if self.is_over or self.seat_kinds[seat] != "human" or seat in self.absent:
                return
            self._cancel(f"grace{seat}")
            old = self.clients.pop(seat, None)
            if old is not None:
                await _quietly(old, messages.Superseded())
            await self._absent(seat, reason, "the participant left the study")

    async def _absent(self, seat: int, reason: str, detail: str) -> None:
        """Mark a seat absent and apply the dropout rule: pause, or fill with STAY (call with the lock held)."""
        self.absent.add(seat)
        if not self._is_filled(seat):
            self.absent_reason = reason
            await self._broadcast(self.pause_message())
            await self.log("paused", seat, detail)
        elif self.open and seat not in self.open.actions:
            self.open.actions[seat] = (int(Action.STAY), "absent_fill", None)
            await self._maybe_close()

    async def _resume(self, seat: int | None, detail: str) -> None:
        """Say that the game runs again, and re-send the open step (lock held, once nothing keeps it paused).

        An action refused while the game was paused must be sent again.
        """
        assert self.phase is RoomPhase.RUNNING, self.phase
        await self._broadcast(messages.Resumed())
        await self.log("resumed", seat, detail)
        if self.open is not None:
            await self._broadcast(self.state_message())

    async def submit(self, seat: int, t: int, action: int, reply: Send | None = None) -> messages.Ack | messages.Error:
        """Take one human action.

        An accepted action is acknowledged through `reply` before the step closes, so a client always
        sees `ack {t}` before `state {t+1}`; errors are only returned.
        """
        async with self._lock:
            if self.is_over:
                return messages.Error(code="game_over", message="the game is over")
            if self.paused:
                return messages.Error(code="paused", message="the game is paused")
            if self.open is None or t != self.open.t:
                open_t = self.open.t if self.open else None
                return messages.Error(code="step_not_open", message=f"step {t} is not open (open: {open_t})")
            if seat in self.open.actions:
                return messages.Error(code="duplicate_action", message=f"seat {seat} already acted at step {t}")
            latency = (time.monotonic() - self.open.opened_at) * 1000
            self.open.actions[seat] = (action, "human", latency)
            ack = messages.Ack(t=t)
            if reply is not None:
                await _quietly(reply, ack)
            await self._maybe_close()
            return ack

    async def hold(self, reason: str) -> None:
        """The experimenter pauses the game; it stays paused until `release`."""
        async with self._lock:
            self.hold_reason = reason
            await self._broadcast(self.pause_message())
            await self.log("paused", None, f"experimenter: {reason}")

    async def release(self) -> None:
        """The experimenter resumes the game; seats still absent are filled with STAY from now on.

        A store that still refuses writes keeps it paused: the step is written, and the game goes on, once it
        takes them again.
        """
        async with self._lock:
            if self.is_over:
                return
            self.hold_reason = None
            self.played_without |= self.absent
            if self.open:
                for seat in self.absent:
                    self.open.actions.setdefault(seat, (int(Action.STAY), "absent_fill", None))
            if self.store_error:  # released, but the refused step comes first: the retry resumes the game
                await self._broadcast(self.pause_message())
                return
            await self._resume(None, "experimenter; absent seats get STAY")
            await self._maybe_close()

    async def replace(self, seat: int, agent: Agent, spec: str) -> None:
        """Put an agent (already reset for this seat) in a human seat; the game resumes if nobody else is missing."""
        async with self._lock:
            was_paused = self.paused
            self.agents[seat], self.seat_kinds[seat] = agent, "agent"
            self._log_rules_warning(seat, agent)
            self.absent.discard(seat)
            self._cancel(f"grace{seat}")
            old = self.clients.pop(seat, None)
            if old is not None:
                await _quietly(old, messages.Superseded())
            await self.log("replaced", seat, f"experimenter: seat taken by agent {spec}")
            if self.open and seat not in self.open.actions:
                self.open.actions[seat] = await self._agent_action(seat, agent, self.open.opened_at)
            if was_paused and not self.paused:
                await self._resume(seat, "the seat is played by an agent")
            if not self.paused:
                await self._maybe_close()

    def _log_rules_warning(self, seat: int, agent: Agent) -> None:
        """Log once per game what the seat's agent warned about the game's rules when it was reset (never per step)."""
        note = rules_warning(agent)
        if note is not None and id(agent) not in self._warned:
            self._warned.add(id(agent))
            log.warning("game %d, seat %d: %s", self.game_id, seat, note)

    async def _open_step(self) -> None:
        wait = self._last_open + self.config.min_period_s - time.monotonic()
        if wait > 0:
            await asyncio.sleep(wait)
        self._last_open = time.monotonic()
        self.open = _Open(t=self.t, opened_at=self._last_open)
        if self.act is None:  # the AI acts on the same pre-step state as the humans
            for seat, agent in self.agents.items():
                self.open.actions[seat] = await self._agent_action(seat, agent, self._last_open)
        elif self.agents:  # ... off the loop, while the humans think; the step closes once every seat acted
            self._timers["agents"] = asyncio.create_task(self._agents_act(self.open.t))
        for seat in self.absent:
            if self._is_filled(seat):
                self.open.actions[seat] = (int(Action.STAY), "absent_fill", None)
        await self._broadcast(self.state_message())
        if self.config.deadline_s is not None:
            self._timers["deadline"] = asyncio.create_task(self._deadline(self.open.t))
        await self._maybe_close()

    async def _agent_action(self, seat: int, agent: Agent, opened_at: float) -> tuple[int, Source, float | None]:
        """One agent's action for the open step, its source and its latency [ms]; a failing agent stays put."""
        try:
            if self.act is None:
                action = int(agent.act(self.history))
            else:  # a copy: the step may close (a deadline) while a worker still reads the history
                history = History(snapshots=self.history.snapshots[:], actions=self.history.actions[:])
                action = await self.act(agent, history)
        except Exception as error:  # noqa: BLE001 - a broken agent must not stop the game: it plays STAY
            log.exception("game %s: the agent in seat %s failed", self.game_id, seat)
            await self.log("agent_error", seat, f"{type(error).__name__}: {error}"[:500])
            return int(Action.STAY), "agent_error", None
        return action, "agent", (time.monotonic() - opened_at) * 1000

    async def _agents_act(self, t: int) -> None:
        """Every agent's action for step t, computed concurrently, then recorded (and the step closed if complete)."""
        assert self.open is not None
        opened_at = self.open.opened_at
        seats = list(self.agents)
        chosen = await asyncio.gather(*(self._agent_action(seat, self.agents[seat], opened_at) for seat in seats))
        async with self._lock:
            if self.open is None or self.open.t != t:
                return  # the step was closed without them (a deadline) or the game was drained
            for seat, choice in zip(seats, chosen, strict=True):
                self.open.actions.setdefault(seat, choice)
            await self._maybe_close()

    async def _deadline(self, t: int) -> None:
        await self.sleep(self.config.deadline_s or 0)
        async with self._lock:
            if self.open is None or self.open.t != t or self.paused:
                return
            for seat in range(len(self.seat_kinds)):
                self.open.actions.setdefault(seat, (int(Action.STAY), "timeout_fill", None))
            await self._maybe_close()

    async def _maybe_close(self) -> None:
        """Close the open step once every seat has acted and the game is not paused (call with the lock held)."""
        if self.paused or self.open is None or len(self.open.actions) < len(self.seat_kinds):
            return
        await self._close()

    async def _close(self) -> bool:
        """Store the open step, then show its result and open the next (lock held); False if the store refused it.

        A refused write leaves the step open with every action it has (the acknowledged ones too), pauses the
        game for everyone (`STORE_DOWN`) and writes it again later (`_retry_store`): nothing acknowledged is
        lost while the server runs, and no state is shown that is not stored.
        """
        assert self.open is not None
        opened = self.open
        joint = [opened.actions[seat][0] for seat in range(len(self.seat_kinds))]
        state, events = step(self.layout, self.state, np.array([joint]), self.rules)
        rewards = compute_rewards(events, self.rules)
        score = self.score + int(rewards.team_total[0])
        deliveries = self.deliveries + int(events.soup_delivered.sum())
        snapshot = to_snapshot(self.layout, state, self.rules)
        record = StepRecord(
            game_id=self.game_id, t=opened.t, actions=joint,
            sources=[opened.actions[seat][1] for seat in range(len(joint))],
            latency_ms=[opened.actions[seat][2] for seat in range(len(joint))],
            sparse=rewards.sparse[0].tolist(), shaped=rewards.shaped[0].tolist(), deliveries=deliveries,
            score=score, snapshot=snapshot, opened_at=opened.opened_at, closed_at=time.monotonic(),
        )
        try:
            await self.commit(record)  # stored before anyone sees the next state
        except Exception as error:  # noqa: BLE001 - any refusal of the store pauses the game; it is retried
            await self._store_refused(error)
            return False
        self.open = None
        self._cancel("deadline")
        recovered, self.store_error = bool(self.store_error), ""
        self.state, self.score, self.deliveries = state, score, deliveries
        self.history.append(joint, snapshot)
        if recovered:
            log.warning("game %d: the store accepts writes again; step %d is stored", self.game_id, opened.t)
            await self.log("store_recovered", None, f"step {opened.t} stored after the store refused it")
        if self.is_over:
            self.close()
            await self._broadcast(self.state_message())  # the final kitchen, then the same numbers as the result
            await self._broadcast(self.game_over())
            self.finished.set()
            return True
        await self._open_step()
        if recovered:
            if not self.paused:
                await self._resume(None, "the store accepts writes again")
                await self._maybe_close()
            else:  # still paused, now for its other reason (a hold, an absent person)
                await self._broadcast(self.pause_message())
        return True

    async def _store_refused(self, error: Exception) -> None:
        """The open step's write failed: pause the game for everyone (once) and write it again later (lock held)."""
        first = not self.store_error
        self.store_error = f"{type(error).__name__}: {error}"[:300] or type(error).__name__
        if first:
            log.error("game %d: the store refused step %s: %s", self.game_id, self.open.t if self.open else None,
                      self.store_error)
            await self._broadcast(self.pause_message())
        if "store" not in self._timers:
            self._timers["store"] = asyncio.create_task(self._retry_store())

    async def _retry_store(self) -> None:
        """Write the refused step again after `store_retry_s`, doubling the wait up to 30 s, until it is stored."""
        wait = self.config.store_retry_s
        while True:
            await self.sleep(wait)
            async with self._lock:
                if not self.store_error or self.open is None:
                    self._timers.pop("store", None)
                    return
                if await self._close():
                    self._timers.pop("store", None)
                    return
            wait = min(wait * 2, 30.0)

    async def _broadcast(self, message: messages._Message) -> None:
        for send in list(self.clients.values()):
            await _quietly(send, message)

    def _cancel(self, name: str) -> None:
        task = self._timers.pop(name, None)
        if task is not None and task is not asyncio.current_task():
            task.cancel()

    async def drain(self) -> None:
        """Server shutdown: let a closing step finish its commit, stop the timers, tell every client."""
        async with self._lock:
            self.close()
            await self._broadcast(messages.Paused(reason="the server is restarting", waiting_for=[]))

    def is_idle(self, idle_s: float, now: float) -> bool:
        """No client for `idle_s` and nothing left to store: the room may leave memory (it is rebuilt on demand)."""
        return (not self.clients and self.idle_since is not None and now - self.idle_since >= idle_s
                and not self.store_error and not self._lock.locked())

    def close(self) -> None:
        """Stop every timer."""
        for name in list(self._timers):
            self._cancel(name)


def seat_label(seat: int) -> str:
    """A seat as participants know it: P1, P2, ..."""
    return f"P{seat + 1}"


async def _no_log(kind: str, seat: int | None, detail: str) -> None:
    return None


async def _quietly(send: Send, message: messages._Message) -> None:
    """Send, ignoring a client that vanished mid-send (its detach will follow)."""
    try:
        await send(message)
    except Exception:  # noqa: BLE001 - any failure of one client's socket must not stop the game
        log.debug("a send to a vanished client failed", exc_info=True)
