"""The training loop every trainer shares: resume, entropy schedule, metrics, checkpoints and `done.json`.

A trainer describes one update as an `Algorithm` (play a rollout, compute rewards, run PPO) and hands
it to `train_loop` with its `Population` and generator. The loop owns the run directory:
* `checkpoint.pt`: the population (actors, critics, optimizer, value_norm), `generator`, `counters`
  (update, env_steps, wall_time, and what the algorithm adds) and the algorithm's own entries, written
  atomically every `checkpoint_every` updates and after the last; a run whose directory holds one
  continues from it, and `metrics.csv` drops the rows logged after it;
* `metrics.csv`: one row per update: update, env_steps, score, deliveries, the algorithm's columns,
  env_steps_per_s, share_<phase> of the update's time, wall_time, then the algorithm's late columns;
* `done.json`, written when the budget is spent.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch
from tqdm import tqdm

from training.algorithms.ppo import Population, PPOSettings, entropy_coef
from training.tracking import MetricsLog

CHECKPOINT_FILE = "checkpoint.pt"
ACTORS_ONLY = "actors_only"
"""The key that marks a finished run's checkpoint cut down to its actors (`training.experiments.archive`): not
resumable."""


@dataclass
class Iteration:
    """What one update of an algorithm reports to the loop."""

    scores: list[float]
    """Team scores of the episodes that finished in the update's rollout."""
    deliveries: list[float]
    columns: dict[str, float]
    """metrics.csv columns after score and deliveries (schedules, losses, shaping)."""
    seconds: dict[str, float] = field(default_factory=dict)
    """Time per phase of the update [s], logged as share_<phase> of the update's wall time."""
    late_columns: dict[str, float] = field(default_factory=dict)
    """metrics.csv columns after wall_time."""
    counters: dict[str, float] = field(default_factory=dict)
    """Entries the checkpoint's counters carry across a resume."""


class Algorithm(Protocol):
    """One trainer's update, and the state beyond its population that a checkpoint keeps."""

    def begin_run(self) -> None:
        """A fresh run (no checkpoint): write config.json and whatever else comes first."""

    def iterate(self, env_steps: int, entropy: float) -> Iteration:
        """Play one rollout and update the population: `env_steps` per team so far, entropy coefficient `entropy`."""

    def after_update(self, update_index: int, row: dict[str, float], is_last: bool) -> None:
        """Called after the row of update `update_index` (1-based) was logged, before any checkpoint."""

    def state_dict(self) -> dict[str, Any]:
        """Checkpoint entries beyond the population's, the generator and the counters."""

    def load_state_dict(self, payload: dict[str, Any]) -> None:
        """Continue from a checkpoint's payload (the population and generator are restored already)."""


@dataclass(frozen=True)
class LoopPlan:
    """What the loop needs to know of a run beyond the PPO settings."""

    run_dir: Path
    updates: int
    env_steps_per_update: int
    """Env-steps per team (or learner) and update: the unit of the `env_steps` counter."""
    teams: int = 1
    """Teams trained side by side: env_steps_per_s counts the env-steps of all of them."""
    desc: str = ""
    """Progress bar label."""


def _mean(values: list[float]) -> float:
    return float(np.mean(values)) if values else float("nan")


def save_checkpoint(path: Path, payload: dict[str, Any]) -> None:
    """Write `payload` to `path` atomically: a kill mid-save leaves the previous checkpoint."""
    tmp = path.with_suffix(".tmp")
    torch.save(payload, tmp)
    tmp.replace(path)


def train_loop(settings: PPOSettings, plan: LoopPlan, pop: Population, generator: torch.Generator,
               algorithm: Algorithm) -> list[dict[str, float]]:
    """Run (or resume) updates until `plan.updates`; returns the metrics rows of the updates run now."""
    checkpoint = plan.run_dir / CHECKPOINT_FILE
    counters: dict[str, float] = {"update": 0, "env_steps": 0, "wall_time": 0.0}
    resuming = checkpoint.exists()
    if resuming:
        payload = torch.load(checkpoint, weights_only=False)
        if payload.get(ACTORS_ONLY):
            raise ValueError(f"{checkpoint} holds only a finished run's actors (unpacked from an archive, "
                             "training.experiments.archive), so the run cannot go on; move the run directory away to "
                             "train anew")
        pop.load_state_dict(payload)
        generator.set_state(payload["generator"])
        algorithm.load_state_dict(payload)
        counters = payload["counters"]
    else:
        algorithm.begin_run()
    log = MetricsLog(plan.run_dir / "metrics.csv", keep_updates=int(counters["update"]) if resuming else None)
    metrics: list[dict[str, float]] = []
    bar = tqdm(total=plan.updates, initial=int(counters["update"]), disable=not settings.progress, desc=plan.desc,
               unit="upd")
    while counters["update"] < plan.updates:
        began = time.perf_counter()
        entropy = entropy_coef(settings, int(counters["update"]), plan.updates)
        result = algorithm.iterate(int(counters["env_steps"]), entropy)
        counters.update(result.counters)
        elapsed = time.perf_counter() - began
        counters["update"] += 1
        counters["env_steps"] += plan.env_steps_per_update
        counters["wall_time"] += elapsed
        row = {"update": int(counters["update"]), "env_steps": int(counters["env_steps"]),
               "score": _mean(result.scores), "deliveries": _mean(result.deliveries), **result.columns,
               "env_steps_per_s": plan.env_steps_per_update * plan.teams / elapsed,
               **{f"share_{phase}": seconds / elapsed for phase, seconds in result.seconds.items()},
               "wall_time": counters["wall_time"], **result.late_columns}
        log.append(row)
        metrics.append(row)
        bar.update(1)
        bar.set_postfix(score=f"{row['score']:.1f}", sps=f"{row['env_steps_per_s']:.0f}")
        is_last = counters["update"] >= plan.updates
        algorithm.after_update(int(counters["update"]), row, is_last)
        if is_last or int(counters["update"]) % settings.checkpoint_every == 0:
            save_checkpoint(checkpoint, {**pop.state_dict(), "generator": generator.get_state(),
                                         **algorithm.state_dict(), "counters": counters})
    bar.close()
    # self-play runs wrote "updates", best responses "update": both stay, for readers of either
    done = {"update": counters["update"], "updates": counters["update"], "env_steps": counters["env_steps"],
            "wall_time": counters["wall_time"]}
    (plan.run_dir / "done.json").write_text(json.dumps(done) + "\n")
    return metrics
