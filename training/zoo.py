"""Build a layout's zoo entries end to end: `python -m training.zoo --layout forced_coordination`.

Steps, each skipped when its run already finished (so an interrupted build resumes):
1. self-play population, 5 teams (`runs/sp/<layout>`); teams 0-2 form the FCP pool, 3-4 stay held out;
2. MEP population, 5 teams with the population-entropy bonus (`runs/mep_pool/<layout>`);
3. FCP and MEP best responses (`runs/fcp/<layout>`, `runs/mep/<layout>`);
4. GAMMA: the partner VAE on the MEP pool (`runs/gamma_vae/<layout>`) and a best response to its decoded
   partners, half of the slots MEP pool teams (`runs/gamma/<layout>`, same budget and slots as MEP's);
5. export to `agents/zoo/<layout>/{sp, sp-heldout-3, sp-heldout-4, fcp, mep, gamma}` with evaluation and cards.
The same recipes, with one thread per job as the shipped runs had them, are data in `experiments/study.toml`,
which `python -m training.sweep` runs as Ray tasks (docs/experiments.md).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import tyro

from training import best_response, gamma, mappo
from training.export import ExportConfig, export
from training.export import Method as ExportMethod


@dataclass(frozen=True)
class ZooConfig:
    """Train and export every method for one layout with the study preset."""

    layout: str = "forced_coordination"
    env_steps: int = 5_000_000
    """Budget per team and per best response [env-steps]."""
    threads: int = 2
    episodes: int = 5
    """Evaluation episodes per partner and seat in each card."""
    zoo: str = "agents/zoo"
    gamma_pool_mix: float = 0.5
    """Fraction of the GAMMA best response's slots that play MEP pool teams (0.5 beat 0 on FC, PL, AA)."""


def build(config: ZooConfig) -> list[Path]:
    layout = config.layout
    study = dataclasses.replace(mappo.PRESETS["study"][1], layout=layout, teams=5, total_env_steps=config.env_steps,
                                threads=config.threads, progress=False)
    runs = {"sp": Path(f"runs/sp/{layout}"), "mep_pool": Path(f"runs/mep_pool/{layout}"),
            "fcp": Path(f"runs/fcp/{layout}"), "mep": Path(f"runs/mep/{layout}"),
            "gamma_vae": Path(f"runs/gamma_vae/{layout}"), "gamma": Path(f"runs/gamma/{layout}")}
    if not (runs["sp"] / "done.json").exists():
        mappo.train(dataclasses.replace(study, run_dir=str(runs["sp"])))
    if not (runs["mep_pool"] / "done.json").exists():
        mappo.train(dataclasses.replace(study, run_dir=str(runs["mep_pool"]), mep_lambda=0.01, seed=100))
    pools: list[tuple[best_response.Method, Path, int]] = [("fcp", runs["sp"], 3), ("mep", runs["mep_pool"], 5)]
    for method, pool, teams in pools:
        if not (runs[method] / "done.json").exists():
            best_response.train(best_response.BestResponseConfig(
                pool_run=str(pool), method=method, pool_teams=teams, total_env_steps=config.env_steps,
                threads=config.threads, progress=False, run_dir=str(runs[method])))
    if not (runs["gamma_vae"] / gamma.VAE_FILE).exists():
        gamma.main(gamma.GammaConfig(pool_run=str(runs["mep_pool"]), out=str(runs["gamma_vae"]),
                                     threads=config.threads))
    if not (runs["gamma"] / "done.json").exists():
        best_response.train(best_response.BestResponseConfig(
            pool_run=str(runs["mep_pool"]), method="gamma", gamma_vae=str(runs["gamma_vae"]), pool_teams=5,
            gamma_pool_mix=config.gamma_pool_mix,
            total_env_steps=config.env_steps, threads=config.threads, progress=False, run_dir=str(runs["gamma"])))
    command = f"python -m training.zoo --layout {layout} --env-steps {config.env_steps}"
    out = Path(config.zoo) / layout
    exports: list[tuple[str, Path, ExportMethod, int]] = [
        ("sp", runs["sp"], "sp", 0), ("sp-heldout-3", runs["sp"], "sp", 3), ("sp-heldout-4", runs["sp"], "sp", 4),
        ("fcp", runs["fcp"], "fcp", 0), ("mep", runs["mep"], "mep", 0), ("gamma", runs["gamma"], "gamma", 0)]
    return [export(ExportConfig(run=str(run), out=str(out / name), method=method, team=team,
                                episodes=config.episodes, command=command))
            for name, run, method, team in exports]


if __name__ == "__main__":
    build(tyro.cli(ZooConfig))
