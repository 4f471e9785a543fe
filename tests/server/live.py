"""A real server process on a free port, for tests that need uvicorn, kill -9 or a browser."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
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
               "IBTS_GRACE_S": "0.5", **self.env}
        self.process = subprocess.Popen([sys.executable, "-m", "server", "--port", str(self.port)], env=env,
                                        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            try:
                if httpx.get(f"{self.url}/healthz", timeout=1).status_code == 200:
                    return self
            except httpx.HTTPError:
                time.sleep(0.1)
        raise RuntimeError("the server did not start")

    def kill(self, sig: int = signal.SIGKILL) -> None:
        assert self.process is not None
        self.process.send_signal(sig)
        self.process.wait(timeout=20)

    def api(self, method: str, path: str, **kwargs) -> httpx.Response:
        return httpx.request(method, f"{self.url}{path}", headers={"Authorization": f"Bearer {SECRET}"}, timeout=10,
                             **kwargs)
