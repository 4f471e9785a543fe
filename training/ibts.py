"""All of IBTS for one layout, end to end: `python -m training.ibts --layout pipeline`.

Steps, each skipped when its output already exists (so an interrupted build resumes where it stopped;
the bundle is rebuilt only when a teacher finished after it):
1. the team pool: 5 teams, influence shaping (lambda_inf 5) and the diversity term (lambda_div 0.01)
   (`runs/ibts_pool/<layout>`, `training.mappo`);
2. the trajectory predictor and quality scores S(m) (`runs/predictor/<layout>`, `training.predictor`);
3. one steering teacher per seat against the pool (`runs/teacher/<layout>/seat<i>`,
   `training.best_response --predictor`);
4. the shared student and the bundle `agents/zoo/<layout>/ibts` (`training.distill`).

`--stage` stops after a step (pool, predictor, teachers), so two layouts can share the 2 cores.

Presets: the PPO settings of `training.mappo`'s preset serve the pool and the teachers.
* `smoke`: seconds, for tests (tiny budgets, 16-unit networks, 2 predictor epochs);
* `study`: what runs on 2 CPU cores — pool 5M env-steps per team with 2 agents (3M with more), 3M per
  teacher, full predictor training;
* `paper`: Table 3 (lr 1e-4, 6 epochs, clip 0.15, ...), 30M env-steps per pool team, 50M per teacher,
  ~64 games per update. Teacher rollouts are 1200 steps (three whole episodes) instead of 1024, so that
  the steering reward never loses credit at a rollout boundary.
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
from training.ppo import PPOSettings


@dataclass(frozen=True)
class IbtsConfig:
    """Train and export IBTS for one layout with the study preset."""

    layout: str = "pipeline"
    preset: Literal["smoke", "study", "paper"] = "study"
    pool_env_steps: int = 0
    """Budget per pool team [env-steps]; 0: the preset's (study: 5M with 2 agents, 3M with more)."""
    teacher_env_steps: int = 0
    """Budget per seat teacher [env-steps]; 0: the preset's (study 3M, paper 50M)."""
    influence_lambda: float = 5.0
    influence_baseline: Literal["classifier", "marginal"] = "classifier"
    """What q_{i->j} is compared with in r_inf (training.mappo --influence-baseline; docs/ibts.md)."""
    reward_sharing: Literal["agent", "team"] = "agent"
    """Who earns an agent's intrinsic pool rewards (training.mappo --reward-sharing; docs/ibts.md)."""
    shaping_after_score: float = 0.0
    """A pool team's influence and diversity rewards start once its episodes average this score
    (training.mappo; 0: from the start, the paper; docs/ibts.md, PL-3)."""
    mep_lambda: float = 0.01
    mep_start: int = -1
    """Env-steps per pool team before the diversity term starts; -1: the preset's (paper 5M, after its
    first round-robin cycle; otherwise 0)."""
    seed: int = 200
    threads: int = 1
    stage: Literal["pool", "predictor", "teachers", "all"] = "all"
    """Stop after this step."""
    runs: str = "runs"
    zoo: str = "agents/zoo"
    episodes: int = 5
    """Evaluation episodes per partner and seat in the card."""


def _budgets(config: IbtsConfig, n_agents: int) -> tuple[int, int]:
    """(pool env-steps per team, teacher env-steps) of the preset, unless given."""
    pool, teacher = {"smoke": (800, 800), "study": (5_000_000 if n_agents == 2 else 3_000_000, 3_000_000),
                     "paper": (30_000_000, 50_000_000)}[config.preset]
    return config.pool_env_steps or pool, config.teacher_env_steps or teacher


def _newer_than(output: Path, inputs: list[Path]) -> bool:
    """Whether `output` exists and was written after every one of `inputs`."""
    return output.exists() and all(output.stat().st_mtime_ns > path.stat().st_mtime_ns for path in inputs)


def build(config: IbtsConfig) -> Path | None:
    layout = get_layout(config.layout)
    runs = Path(config.runs)
    pool, pred = runs / "ibts_pool" / layout.name, runs / "predictor" / layout.name
    pool_steps, teacher_steps = _budgets(config, layout.n_agents)
    preset = mappo.PRESETS[config.preset][1]
    smoke = config.preset == "smoke"
    if not (pool / "done.json").exists():
        mappo.train(dataclasses.replace(preset, layout=layout.name, teams=5 if not smoke else 3,
                                        total_env_steps=pool_steps, mep_lambda=config.mep_lambda,
                                        mep_start=config.mep_start if config.mep_start >= 0 else
                                        {"paper": 5_000_000}.get(config.preset, 0),
                                        influence_lambda=config.influence_lambda,
                                        influence_baseline=config.influence_baseline,
                                        reward_sharing=config.reward_sharing,
                                        shaping_after_score=config.shaping_after_score, seed=config.seed,
                                        threads=config.threads, progress=False, run_dir=str(pool)))
    if config.stage == "pool":
        return None
    if not (pred / "predictor.json").exists():
        predictor.main(predictor.PredictorConfig(pool_run=str(pool), out=str(pred), threads=config.threads,
                                                 **({"episodes": 3, "max_epochs": 2} if smoke else {})))
    if config.stage == "predictor":
        return None
    ppo = {f.name: getattr(preset, f.name) for f in dataclasses.fields(PPOSettings)}
    teams = 3 if smoke else 5
    games_per_slot = {"smoke": 2, "study": 8, "paper": 13}[config.preset]  # study: as the MEP best responses
    rollout = 1200 if config.preset == "paper" else preset.rollout_steps
    teachers = [runs / "teacher" / layout.name / f"seat{seat}" for seat in range(layout.n_agents)]
    for seat, run in enumerate(teachers):
        if not (run / "done.json").exists():
            best_response.train(best_response.BestResponseConfig(**{
                **ppo, "pool_run": str(pool), "method": "mep", "pool_teams": teams, "seat": seat,
                "predictor": str(pred), "games_per_slot": games_per_slot, "rollout_steps": rollout,
                "total_env_steps": teacher_steps, "seed": config.seed + 1 + seat, "threads": config.threads,
                "progress": False, "run_dir": str(run)}))
    if config.stage == "teachers":
        return None
    bundle = Path(config.zoo) / layout.name / "ibts"
    if _newer_than(bundle / "meta.json", [run / "done.json" for run in teachers]):
        return bundle  # distilled from these very teachers already
    command = "python -m training.ibts " + shlex.join(sys.argv[1:])
    return distill.distill(distill.DistillConfig(
        teacher=[str(t) for t in teachers], out=str(bundle), threads=config.threads,
        eval_episodes=config.episodes, command=command,
        **({"episodes": 1, "epochs": 3, "hidden": 16} if smoke else {})))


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
