"""Learning curves: `python -m training.evaluation.plot RUN... [--out curves.png] [--table curves.md]`.

The PNG draws score and deliveries per env-step; `--table` also writes the runs' metrics every `--every`
updates as one markdown table (`--column` picks the metrics.csv columns, e.g. `steer_reward`), with
`--label` naming each run in both (default: its path).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from training.tracking import read_metrics  # noqa: E402


def plot(runs: list[Path], out: Path, labels: list[str] | None = None) -> Path:
    """Draw score and deliveries against env-steps for each run's metrics.csv into one PNG (legend: `labels`)."""
    fig, (score_ax, deliveries_ax) = plt.subplots(1, 2, figsize=(11, 4))
    for run, label in zip(runs, labels or [str(run) for run in runs], strict=True):
        rows = read_metrics(run / "metrics.csv")
        steps = [r["env_steps"] for r in rows]
        score_ax.plot(steps, [r["score"] for r in rows], label=label)
        deliveries_ax.plot(steps, [r["deliveries"] for r in rows], label=label)
    score_ax.set(xlabel="env-steps per team", ylabel="team score per episode", title="score")
    deliveries_ax.set(xlabel="env-steps per team", ylabel="soups per episode", title="deliveries")
    deliveries_ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def table(runs: list[Path], labels: list[str], columns: list[str], every: int) -> str:
    """A markdown table: one row per `every`-th update (and the last), per run its `columns` joined by " / ".

    A run without a row for an update shows "–"; a column a run's metrics.csv lacks raises `KeyError`.
    """
    metrics = {label: {int(r["update"]): r for r in read_metrics(run / "metrics.csv")} for run, label in zip(
        runs, labels, strict=True)}
    updates = sorted({u for rows in metrics.values() for u in rows if u % every == 0 or u == max(rows)})
    lines = ["| update | env-steps | " + " | ".join(f"{label}: {' / '.join(columns)}" for label in labels) + " |",
             "|---" * (len(labels) + 2) + "|"]
    for update in updates:
        row = next(rows[update] for rows in metrics.values() if update in rows)
        cells = []
        for label in labels:
            found = metrics[label].get(update)
            cells.append("–" if found is None else " / ".join(f"{found[c]:.3g}" for c in columns))
        lines.append(f"| {update} | {int(row['env_steps']):,} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("runs", nargs="+", type=Path, help="run directories holding metrics.csv")
    parser.add_argument("--out", type=Path, default=Path("curves.png"))
    parser.add_argument("--table", type=Path, help="also write the metrics as a markdown table here")
    parser.add_argument("--every", type=int, default=10, help="the table's rows: every N-th update, and the last")
    parser.add_argument("--column", action="append", help="metrics.csv columns of the table (default: score)")
    parser.add_argument("--label", action="append", help="a name per run for the table (default: its folder)")
    args = parser.parse_args(argv)
    labels = args.label or [str(run) for run in args.runs]
    if len(labels) != len(args.runs) or args.every < 1:
        print(f"error: {len(args.runs)} runs but {len(labels)} --label(s), or --every {args.every} < 1",
              file=sys.stderr)
        return 2
    missing = [run for run in args.runs if not (run / "metrics.csv").exists()]
    if missing:
        print(f"error: no metrics.csv in {', '.join(map(str, missing))}", file=sys.stderr)
        return 2
    if args.table:
        try:
            text = table(args.runs, labels, args.column or ["score"], args.every)
        except KeyError as error:
            print(f"error: a run's metrics.csv has no column {error}", file=sys.stderr)
            return 2
        args.table.write_text(text)
        print(args.table)
    print(plot(args.runs, args.out, labels))
    return 0


if __name__ == "__main__":
    sys.exit(main())
