"""A real server process on a free port, for tests that need uvicorn, kill -9 or a browser."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

SECRET = "live-secret"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class LiveServer:
    def __init__(self, database: Path | str, port: int | None = None, env: dict[str, str] | None = None) -> None:
        self.database, self.port, self.env = database, port or free_port(), env or {}
        self.process: subprocess.Popen | None = None

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def start(self) -> LiveServer:
        url = self.database if isinstance(self.database, str) else f"sqlite:///{self.database}"
        env = {**os.environ, "IBTS_DATABASE_URL": url, "IBTS_ADMIN_SECRET": SECRET,
               "IBTS_GRACE_S": "0.5", "IBTS_ENROLL_PER_MIN": "10000", "IBTS_DEMO_PER_MIN": "10000",
               "IBTS_ENROLL_TOTAL_PER_MIN": "10000", "IBTS_DEMO_TOTAL_PER_MIN": "10000",
               **self.env}  # every test participant comes from 127.0.0.1
        self.log = tempfile.TemporaryFile()  # the server's output, shown when it fails to start
        self.process = subprocess.Popen([sys.executable, "-m", "server", "--port", str(self.port)], env=env,
                                        stdout=self.log, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + 90  # a loaded 2-core CI machine can take half a minute to import torch
        while time.monotonic() < deadline and self.process.poll() is None:
            try:
                if httpx.get(f"{self.url}/healthz", timeout=1).status_code == 200:
                    return self
            except httpx.HTTPError:
                time.sleep(0.1)
        self.log.seek(0)
        tail = self.log.read().decode(errors="replace")[-3000:]
        state = "exited" if self.process.poll() is not None else "did not answer /healthz in 90 s"
        raise RuntimeError(f"the server {state}; its output:\n{tail}")

    def kill(self, sig: int = signal.SIGKILL) -> None:
        assert self.process is not None
        self.process.send_signal(sig)
        self.process.wait(timeout=20)

    def api(self, method: str, path: str, **kwargs) -> httpx.Response:
        return httpx.request(method, f"{self.url}{path}", headers={"Authorization": f"Bearer {SECRET}"}, timeout=10,
                             **kwargs)
