"""All of IBTS for one layout, end to end: `python -m training.ibts --layout pipeline`.

Steps, each skipped when its output already exists (so an interrupted build resumes where it stopped):
1. the team pool: 5 teams, influence shaping (lambda_inf 5) and the diversity term (lambda_div 0.01)
   (`runs/ibts_pool/<layout>`, `training.mappo`);
2. the trajectory predictor and quality scores S(m) (`runs/predictor/<layout>`, `training.predictor`);
3. one steering teacher per seat against the pool (`runs/teacher/<layout>/seat<i>`,
   `training.best_response --predictor`);
4. the shared student and the bundle `agents/zoo/<layout>/ibts` (`training.distill`).

`--stage` stops after a step (pool, predictor, teachers), so two layouts can share the 2 cores.
"""

from __future__ import annotations

import dataclasses
import shlex
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import tyro

from overcooked.layouts import get_layout
from training import best_response, distill, mappo, predictor


@dataclass(frozen=True)
class IbtsConfig:
    """Train and export IBTS for one layout with the study preset."""

    layout: str = "pipeline"
    pool_env_steps: int = 0
    """Budget per pool team [env-steps]; 0: 5M with 2 agents, 3M with more (the SP/MEP pools' budgets)."""
    teacher_env_steps: int = 3_000_000
    """Budget per seat teacher [env-steps]."""
    influence_lambda: float = 5.0
    mep_lambda: float = 0.01
    seed: int = 200
    threads: int = 1
    stage: Literal["pool", "predictor", "teachers", "all"] = "all"
    """Stop after this step."""
    runs: str = "runs"
    zoo: str = "agents/zoo"
    episodes: int = 5
    """Evaluation episodes per partner and seat in the card."""


def build(config: IbtsConfig) -> Path | None:
    layout = get_layout(config.layout)
    runs = Path(config.runs)
    pool, pred = runs / "ibts_pool" / layout.name, runs / "predictor" / layout.name
    steps = config.pool_env_steps or (5_000_000 if layout.n_agents == 2 else 3_000_000)
    if not (pool / "done.json").exists():
        mappo.train(dataclasses.replace(mappo.PRESETS["study"][1], layout=layout.name, teams=5, total_env_steps=steps,
                                        mep_lambda=config.mep_lambda, influence_lambda=config.influence_lambda,
                                        seed=config.seed, threads=config.threads, progress=False, run_dir=str(pool)))
    if config.stage == "pool":
        return None
    if not (pred / "predictor.json").exists():
        predictor.main(predictor.PredictorConfig(pool_run=str(pool), out=str(pred), threads=config.threads))
    if config.stage == "predictor":
        return None
    teachers = [runs / "teacher" / layout.name / f"seat{seat}" for seat in range(layout.n_agents)]
    for seat, run in enumerate(teachers):
        if not (run / "done.json").exists():
            best_response.train(best_response.BestResponseConfig(
                pool_run=str(pool), method="mep", pool_teams=5, seat=seat, predictor=str(pred),
                total_env_steps=config.teacher_env_steps, seed=config.seed + 1 + seat, threads=config.threads,
                progress=False, run_dir=str(run)))
    if config.stage == "teachers":
        return None
    command = "python -m training.ibts " + shlex.join(sys.argv[1:])
    return distill.distill(distill.DistillConfig(teacher=[str(t) for t in teachers],
                                                 out=str(Path(config.zoo) / layout.name / "ibts"),
                                                 threads=config.threads, eval_episodes=config.episodes,
                                                 command=command))


def main(config: IbtsConfig) -> int:
    try:
        get_layout(config.layout)
    except KeyError as error:
        sys.stderr.write(f"error: {error.args[0]}\n")
        return 2
    build(config)
    return 0


if __name__ == "__main__":
    sys.exit(main(tyro.cli(IbtsConfig)))
