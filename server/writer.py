"""One database writer thread with group commit: every write that queued while the last commit ran goes in one.

The game loop awaits each step's write before it shows the next state (a client never sees a state that
is not stored). With dozens of games, steps close close together: one transaction per step would cost
a commit each, on the thread that every game waits for. Here the writer takes every queued job, runs
them in one session and commits once; each caller's await returns after that commit. If the group
fails, each job is retried alone, so one bad write fails only its own caller. One thread: concurrent
SQLite writers would wait on the database lock (the driver's busy handler sleeps).
"""

from __future__ import annotations

import asyncio
import queue
import threading
from collections.abc import Callable
from dataclasses import dataclass

from sqlalchemy.orm import Session, sessionmaker

Job = Callable[[Session], None]
"""Adds to (or changes in) a session; the writer commits."""


@dataclass
class _Queued:
    job: Job
    loop: asyncio.AbstractEventLoop
    future: asyncio.Future[None]


def _resolve(future: asyncio.Future[None], error: BaseException | None) -> None:
    if future.done():
        return
    if error is None:
        future.set_result(None)
    else:
        future.set_exception(error)


class Writer:
    """The process's database writer thread (started on the first write)."""

    def __init__(self, sessions: sessionmaker[Session], max_group: int = 256) -> None:
        self.sessions, self.max_group = sessions, max_group
        self._queue: queue.SimpleQueue[_Queued | None] = queue.SimpleQueue()
        self._thread: threading.Thread | None = None
        self.commits = 0
        self.jobs = 0
        self.refusal: str | None = None
        """What the store said when it last refused a write; None once a write succeeded after it (`/healthz`)."""

    async def write(self, job: Job) -> None:
        """Run `job` in the writer's next transaction; returns once it is committed (raises what it raised)."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="db-writer", daemon=True)
            self._thread.start()
        loop = asyncio.get_running_loop()
        future: asyncio.Future[None] = loop.create_future()
        self._queue.put(_Queued(job, loop, future))
        await future

    def close(self) -> None:
        """Finish what is queued, then stop the thread."""
        if self._thread is not None:
            self._queue.put(None)
            self._thread.join(timeout=30)
            self._thread = None

    def _run(self) -> None:
        while (first := self._queue.get()) is not None:
            group = [first]
            stop = False
            while len(group) < self.max_group:
                try:
                    item = self._queue.get_nowait()
                except queue.Empty:
                    break
                if item is None:
                    stop = True
                    break
                group.append(item)
            self._commit(group)
            if stop:
                return

    def _commit(self, group: list[_Queued]) -> None:
        try:
            with self.sessions() as db:
                for item in group:
                    item.job(db)
                db.commit()
        except Exception as error:  # noqa: BLE001 - retried one by one below, so each caller gets its own outcome
            if len(group) == 1:
                self.refusal = f"{type(error).__name__}: {error}"[:300]
                self._finish(group, error)
                return
            for item in group:
                self._commit([item])
            return
        self.commits += 1
        self.jobs += len(group)
        self.refusal = None
        self._finish(group, None)

    @staticmethod
    def _finish(group: list[_Queued], error: BaseException | None) -> None:
        for item in group:
            try:
                item.loop.call_soon_threadsafe(_resolve, item.future, error)
            except RuntimeError:  # the caller's loop is closed (shutdown): nobody waits any more
                pass

