r"""Compare populations by their teams' self-play scores: `python -m training.evaluation.ablation --run NAME=DIR ...`.

    python -m training.evaluation.ablation --run MAPPO=runs/sp/pipeline_3 --run MAPPO+IS=runs/ablation_is/pipeline_3

Every team of each run's final population plays `episodes` self-play games (sampled actions, fixed
seeds); a team is one seed of the method. Prints a markdown table (mean ± standard error over teams,
and each team's mean) and, with `--out`, writes the numbers as JSON.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
import tyro

from agents.networks import StackedMLP
from overcooked.layouts import get_layout
from training.algorithms.predictor import team_rollouts


@dataclass(frozen=True)
class AblationConfig:
    """Self-play scores of every team of some population runs."""

    run: tyro.conf.UseAppendAction[list[str]] = field(default_factory=list)
    """NAME=RUN_DIR of a training.algorithms.mappo run; repeat the flag."""
    episodes: int = 20
    """Self-play episodes per team."""
    seed: int = 0
    out: str = ""
    """Optional JSON output path."""


def team_scores(run: Path, episodes: int, seed: int) -> tuple[str, list[float]]:
    """(layout, mean self-play score of each team) of a population run's final weights."""
    info = json.loads((run / "config.json").read_text())
    layout = get_layout(info["config"]["layout"])
    actors = StackedMLP.from_state_dict(torch.load(run / "checkpoint.pt", weights_only=False)["actors"])
    _, scores = team_rollouts(actors, layout.name, actors.members // layout.n_agents, episodes, seed)
    return layout.name, scores.mean(axis=1).tolist()


def main(config: AblationConfig) -> int:
    results: dict[str, dict] = {}
    for item in config.run:
        name, sep, directory = item.partition("=")
        if not sep or not (Path(directory) / "checkpoint.pt").exists():
            sys.stderr.write(f"error: --run {item!r}: expected NAME=RUN_DIR of a run with checkpoint.pt\n")
            return 2
        layout, scores = team_scores(Path(directory), config.episodes, config.seed)
        results[name] = {"run": directory, "layout": layout, "team_scores": scores, "mean": float(np.mean(scores)),
                         "stderr": float(np.std(scores, ddof=1) / np.sqrt(len(scores))) if len(scores) > 1 else 0.0}
    lines = ["| method | teams | self-play mean ± s.e. | per team |", "|---|---|---|---|"]
    lines += [f"| {name} | {len(r['team_scores'])} | {r['mean']:.1f} ± {r['stderr']:.1f} | "
              f"{', '.join(f'{s:.0f}' for s in r['team_scores'])} |" for name, r in results.items()]
    sys.stdout.write("\n".join(lines) + "\n")
    if config.out:
        Path(config.out).write_text(json.dumps(results, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(tyro.cli(AblationConfig)))
