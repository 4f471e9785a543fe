"""Learning curves: `python -m training.plot RUN... [--out curves.png]` (score and deliveries per env-step)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from training.tracking import read_metrics  # noqa: E402


def plot(runs: list[Path], out: Path) -> Path:
    """Draw score and deliveries against env-steps for each run's metrics.csv into one PNG."""
    fig, (score_ax, deliveries_ax) = plt.subplots(1, 2, figsize=(11, 4))
    for run in runs:
        rows = read_metrics(run / "metrics.csv")
        steps = [r["env_steps"] for r in rows]
        score_ax.plot(steps, [r["score"] for r in rows], label=str(run))
        deliveries_ax.plot(steps, [r["deliveries"] for r in rows], label=str(run))
    score_ax.set(xlabel="env-steps per team", ylabel="team score per episode", title="score")
    deliveries_ax.set(xlabel="env-steps per team", ylabel="soups per episode", title="deliveries")
    deliveries_ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("runs", nargs="+", type=Path, help="run directories holding metrics.csv")
    parser.add_argument("--out", type=Path, default=Path("curves.png"))
    args = parser.parse_args(argv)
    missing = [run for run in args.runs if not (run / "metrics.csv").exists()]
    if missing:
        print(f"error: no metrics.csv in {', '.join(map(str, missing))}", file=sys.stderr)
        return 2
    print(plot(args.runs, args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
