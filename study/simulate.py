"""A simulated study, end to end: `python -m study.simulate --config FILE --units N [--horizon H] --out DIR`.

Starts the real server on loopback with a fresh SQLite database under DIR, opens the config's study with
open enrollment and N units per condition, and lets bot participants (`study.bots.Bot`) walk the whole
protocol over HTTP and websockets: consent to completion code, one practice game, 2h1a teams matched in
the waiting room, every block game played by `--agent` (greedy by default, with `--epsilon` random keys),
every questionnaire answered by the bots' seeded response model. Bots enroll through the open-enrollment
link with the panel id `bot-<n>`, which the release must never contain. Then the three commands a
researcher runs on a real study, each as its own process:

    python -m server release --run R --out DIR/release      # the dataset, from the database
    python -m study.release verify DIR/release              # checked from its files alone
    python -m study.analysis DIR/release --out DIR/report   # the paper's statistics and figures

With `study/configs/paper.toml` and 10 units this is the paper's design: 90 games per condition of 400
steps. `DIR/simulate.json` records the wall time of every stage.
"""

from __future__ import annotations

import asyncio
import json
import os
import secrets
import socket
import subprocess
import sys
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx
import tomli_w
import tyro

from study.bots import Bot

PAPER_CONFIG = Path(__file__).parent / "configs" / "paper.toml"


@dataclass(frozen=True)
class SimulateConfig:
    """A simulated study."""

    out: Path
    """Folder for the database, the release and the report (created; must not hold a database already)."""
    config: Path = PAPER_CONFIG
    """The study config (TOML) to simulate."""
    units: int = 10
    """Units per condition [participants in 1h1a, teams in 2h1a]."""
    horizon: int | None = None
    """Steps per game; None keeps the config's (paper: 400). Practice games are never longer than this."""
    agent: str = "greedy"
    """The bots' in-game policy (an agent spec; `{layout}` is replaced by the game's layout, e.g.
    `agents/zoo/{layout}/hproxy` for the human proxies)."""
    fallback_agent: str = "greedy"
    """Played where `agent` names `{layout}` and the game's layout has no such policy (no human proxy for 3 agents)."""
    epsilon: float = 0.1
    """Chance of a random key per step, so bots are not perfect copies of the agent."""
    seed: int = 0
    """Seeds the bots' moves and answers."""
    timeout_s: float = 4 * 3600.0
    """Give up when the bots have not finished after this long [s]."""


def study_config(config: SimulateConfig) -> str:
    """The config's TOML with open enrollment, `units` per condition and the horizon of the simulation."""
    data = tomllib.loads(config.config.read_text())
    data["is_open_enrollment"] = True
    data["version"] = f"{data.get('version', 'study')}-simulated"
    if config.horizon is not None:
        data["horizon"] = config.horizon
    data["practice_horizon"] = min(data.get("practice_horizon", data["horizon"]), data["horizon"])
    for condition in data["conditions"].values():
        condition["target_n"] = config.units
    return tomli_w.dumps(data)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _run(command: list[str], env: dict[str, str]) -> float:
    """Run one stage as its own process; its wall time [s]. A failing stage stops the simulation, naming it."""
    began = time.perf_counter()
    result = subprocess.run(command, env=env)
    if result.returncode != 0:
        raise SystemExit(f"stage failed (exit {result.returncode}): {' '.join(command)}")
    return time.perf_counter() - began


async def _play(base_url: str, secret: str, config: SimulateConfig, conditions: dict[str, Any]) -> dict[str, int]:
    async with httpx.AsyncClient(base_url=base_url, timeout=30) as client:
        runs = (await client.get("/api/admin/runs", headers={"Authorization": f"Bearer {secret}"})).json()
        run_id = int(runs[0]["id"])
        bots: list[Bot] = []
        for name, condition in conditions.items():
            for _ in range(config.units * int(condition["n_humans"])):
                n = len(bots)
                reply = await client.post(f"/api/study/runs/{run_id}/enroll",
                                          json={"condition": name, "external_id": f"bot-{n}"})
                reply.raise_for_status()
                bots.append(Bot(base_url=base_url, code=reply.json()["code"], seed=config.seed * 10_000 + n,
                                agent_spec=config.agent, fallback_spec=config.fallback_agent,
                                epsilon=config.epsilon))
    views = await asyncio.gather(*(bot.run(timeout_s=config.timeout_s) for bot in bots))
    statuses: dict[str, int] = {}
    for view in views:
        statuses[view["status"]] = statuses.get(view["status"], 0) + 1
    return {"run_id": run_id, "bots": len(bots), **{f"status_{k}": v for k, v in sorted(statuses.items())}}


def simulate(config: SimulateConfig) -> dict[str, Any]:
    """Run the simulated study and its release, verification and analysis; what happened, with wall times."""
    config.out.mkdir(parents=True, exist_ok=True)
    database = config.out / "study.sqlite3"
    if database.exists():
        raise SystemExit(f"{database} exists: simulate into an empty folder")
    text = study_config(config)
    (config.out / "config.toml").write_text(text)
    secret, port = secrets.token_urlsafe(16), _free_port()
    env = {**os.environ, "IBTS_DATABASE_URL": f"sqlite:///{database}", "IBTS_ADMIN_SECRET": secret,
           "IBTS_STUDY_CONFIG": str(config.out / "config.toml"), "IBTS_RATE_PER_S": "1000",
           # every bot comes from this one address
           "IBTS_ENROLL_PER_MIN": "100000", "IBTS_DEMO_PER_MIN": "100000",
           "IBTS_ENROLL_TOTAL_PER_MIN": "100000", "IBTS_DEMO_TOTAL_PER_MIN": "100000"}
    log = (config.out / "server.log").open("wb")
    server = subprocess.Popen([sys.executable, "-m", "server", "--port", str(port)], env=env, stdout=log,
                              stderr=subprocess.STDOUT)
    base_url = f"http://127.0.0.1:{port}"
    began = time.perf_counter()
    try:
        deadline = time.monotonic() + 120
        while True:
            try:
                if httpx.get(f"{base_url}/healthz", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            if server.poll() is not None or time.monotonic() > deadline:
                raise SystemExit(f"the server did not start; see {config.out / 'server.log'}")
            time.sleep(0.2)
        played = asyncio.run(_play(base_url, secret, config, tomllib.loads(text)["conditions"]))
    finally:
        server.terminate()
        server.wait(timeout=60)
        log.close()
    result: dict[str, Any] = {**played, "units_per_condition": config.units, "agent": config.agent,
                              "play_s": round(time.perf_counter() - began, 1)}
    release, report = config.out / "release", config.out / "report"
    result["release_s"] = round(_run([sys.executable, "-m", "server", "release", "--run", str(played["run_id"]),
                                      "--out", str(release)], env), 1)
    result["verify_s"] = round(_run([sys.executable, "-m", "study.release", "verify", str(release)], env), 1)
    result["analysis_s"] = round(_run([sys.executable, "-m", "study.analysis", str(release), "--out", str(report)],
                                      env), 1)
    result |= {"release": str(release), "report": str(report)}
    (config.out / "simulate.json").write_text(json.dumps(result, indent=2) + "\n")
    return result


def main() -> None:
    result = simulate(tyro.cli(SimulateConfig, description=__doc__.splitlines()[0]))
    sys.stdout.write(json.dumps(result) + "\n")


if __name__ == "__main__":
    main()
