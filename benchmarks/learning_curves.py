"""Learning curves of training runs side by side: does a faster batch shape learn as well per env-step?

    python -m benchmarks.learning_curves --run "32x400 seed 0=RUN_A" --run "128x100 seed 0=RUN_B" \
        --out results/training/batch_shape_forced_coordination

Each run is a `training.algorithms.mappo` run directory (metrics.csv). Its score is the mean team score of the
episodes that finished in an update; updates in which none finished (rollouts shorter than the horizon)
are skipped. Writes OUT.png (score against env-steps, smoothed over `--window` points) and OUT.json
(for each run: the final score, the mean over the last `--tail` env-steps, the env-steps to first reach
`--target`, and the mean env-steps/s).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from pathlib import Path

import numpy as np


def read_curve(run: Path) -> tuple[np.ndarray, np.ndarray, float]:
    """(env_steps, score) of the updates whose score is a number, and the mean env-steps/s of the run."""
    with (run / "metrics.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    points = [(float(r["env_steps"]), float(r["score"])) for r in rows if not math.isnan(float(r["score"]))]
    steps, scores = (np.array(values) for values in zip(*points, strict=True))
    return steps, scores, float(np.mean([float(r["env_steps_per_s"]) for r in rows[1:]]))


def summarise(steps: np.ndarray, scores: np.ndarray, rate: float, tail: float, target: float) -> dict[str, float]:
    reached = np.flatnonzero(scores >= target)
    last = scores[steps >= steps[-1] - tail]
    return {"env_steps": float(steps[-1]), "final_score": float(scores[-1]), "tail_mean_score": float(last.mean()),
            "env_steps_to_target": float(steps[reached[0]]) if len(reached) else float("nan"),
            "env_steps_per_s": rate}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", action="append", required=True, help="LABEL=RUN_DIR (repeat)")
    parser.add_argument("--out", type=Path, required=True, help="OUT.png and OUT.json are written")
    parser.add_argument("--window", type=int, default=5, help="points of the moving average in the figure")
    parser.add_argument("--tail", type=float, default=500_000, help="env-steps at the end that tail_mean averages")
    parser.add_argument("--target", type=float, default=400.0, help="the score whose first crossing is reported")
    parser.add_argument("--title", default="")
    args = parser.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    summary = {}
    for item in args.run:
        label, sep, path = item.partition("=")
        if not sep:
            parser.error(f"--run {item!r}: expected LABEL=RUN_DIR")
        steps, scores, rate = read_curve(Path(path))
        summary[label] = {"run": path, **summarise(steps, scores, rate, args.tail, args.target)}
        window = min(args.window, len(scores))
        smooth = np.convolve(scores, np.ones(window) / window, mode="valid")
        ax.plot(steps[window - 1:], smooth, label=f"{label} ({rate / 1000:.1f}k env-steps/s)")
    ax.set(xlabel="env-steps per team", ylabel="team score per episode", title=args.title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out.with_suffix(".png"), dpi=110)
    args.out.with_suffix(".json").write_text(json.dumps(summary, indent=1) + "\n")
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
