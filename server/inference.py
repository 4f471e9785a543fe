"""Agent inference off the event loop, micro-batched per network.

Every game that opens a step asks `Inference.act` for its agents' actions. Requests wait in one
queue; a dispatcher hands each group of agents that share a network (`agents.policy.batch_key`) to a
worker thread as one batched call (`agents.policy.act_many`), so the games waiting at the same moment
cost one forward pass per policy. While a group's call runs, new requests for it queue up and go
together in its next call: batches grow with load and add no wait when the server is idle (an
optional `window_s` waits a little longer to batch more). Agents with no batch key (scripted, plug-in
agents) run one per call on threads of their own, so a slow one holds one of those and never a network's
worker or another game. Remote agents (`is_remote`: an LLM behind a network call, about 2 s a step) batch
among themselves but on threads of their own too, so their wait never holds a network's worker. Torch
releases the GIL inside its kernels, so the event loop keeps serving sockets while a batch runs.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Hashable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

from agents.policy import Agent, History, act_many, batch_key

log = logging.getLogger(__name__)


@dataclass
class _Request:
    agent: Agent
    history: History
    future: asyncio.Future[int]


@dataclass
class InferenceStats:
    """What the batcher did (for the benchmark and the monitor)."""

    calls: int = 0
    requests: int = 0
    busy_s: float = 0.0
    largest_batch: int = 0

    def to_dict(self) -> dict[str, float]:
        return {"calls": self.calls, "requests": self.requests, "busy_s": round(self.busy_s, 3),
                "largest_batch": self.largest_batch,
                "mean_batch": round(self.requests / self.calls, 2) if self.calls else 0.0}


@dataclass
class Inference:
    """A pool of worker threads acting for every game's agents; one batched call per network at a time."""

    workers: int = 2
    """Threads for batched network calls."""
    solo_workers: int = 8
    """Threads for agents that act one at a time (scripted and plug-in agents)."""
    remote_workers: int = 4
    """Threads for remote agents' batched calls (`is_remote`: they wait on a network, not on a core)."""
    window_s: float = 0.0
    """Extra wait after the first request of an idle group, to batch more games [s]."""
    stats: InferenceStats = field(default_factory=InferenceStats)
    _pending: dict[Hashable, list[_Request]] = field(default_factory=dict)
    _busy: set[Hashable] = field(default_factory=set)
    _executor: ThreadPoolExecutor | None = None
    _solo_executor: ThreadPoolExecutor | None = None
    _remote_executor: ThreadPoolExecutor | None = None
    _solo: int = 0

    async def act(self, agent: Agent, history: History) -> int:
        """The agent's action for its game's current state (raises what the agent raised)."""
        loop = asyncio.get_running_loop()
        if self._executor is None or self._solo_executor is None or self._remote_executor is None:
            self._executor = ThreadPoolExecutor(self.workers, thread_name_prefix="agents")
            self._solo_executor = ThreadPoolExecutor(self.solo_workers, thread_name_prefix="agents-solo")
            self._remote_executor = ThreadPoolExecutor(self.remote_workers, thread_name_prefix="agents-remote")
        shared = batch_key(agent)
        is_solo = shared is None  # one call each: a slow scripted or plug-in agent delays only its own game
        if is_solo:
            self._solo += 1
        key: Hashable = ("solo", self._solo) if is_solo else ("shared", shared)
        request = _Request(agent, history, loop.create_future())
        self._pending.setdefault(key, []).append(request)
        if key not in self._busy:
            self._busy.add(key)
            executor = self._solo_executor if is_solo else \
                self._remote_executor if getattr(agent, "is_remote", False) else self._executor
            asyncio.create_task(self._drain(key, executor))
        return await request.future

    async def _drain(self, key: Hashable, executor: ThreadPoolExecutor) -> None:
        """Run the group's queued requests on `executor`, call after call, until none is left."""
        loop = asyncio.get_running_loop()
        try:
            if self.window_s > 0:
                await asyncio.sleep(self.window_s)
            while batch := self._pending.pop(key, []):
                began = time.perf_counter()
                try:
                    actions = await loop.run_in_executor(executor, act_many, [r.agent for r in batch],
                                                         [r.history for r in batch])
                except Exception as error:  # noqa: BLE001 - every waiting game hears of it; the server goes on
                    log.exception("agent inference failed for %d request(s)", len(batch))
                    for request in batch:
                        if not request.future.done():
                            request.future.set_exception(error)
                    continue
                finally:
                    self.stats.busy_s += time.perf_counter() - began
                self.stats.calls += 1
                self.stats.requests += len(batch)
                self.stats.largest_batch = max(self.stats.largest_batch, len(batch))
                for request, action in zip(batch, actions, strict=True):
                    if not request.future.done():  # a game that closed meanwhile cancelled its wait
                        request.future.set_result(action)
        finally:
            self._busy.discard(key)

    def close(self) -> None:
        """Stop the workers (server shutdown); calls in flight finish."""
        for executor in (self._executor, self._solo_executor, self._remote_executor):
            if executor is not None:
                executor.shutdown(wait=False, cancel_futures=True)
        self._executor = self._solo_executor = self._remote_executor = None
