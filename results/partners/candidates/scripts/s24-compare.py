"""Session 24: by-seat scores of several recipes over seeds, from their `training.evaluation.fair_eval` results.

    python results/partners/candidates/scripts/s24-compare.py --out OUT.md --title "..." \
        mep=DIR/mep-seed*/evaluation.json "mep-randstart=DIR/.../seed*/mep-randstart/evaluation.json" ...

Each NAME=GLOB is one recipe, one evaluation file per seed. Every cell is the mean over seeds of each seed's mean
score at that seat, ± the standard error over seeds (scipy.stats.sem), for three groups of partners at every other
seat: the greedy cook; the three personas (their mean); the replicate's two held-out SP teams (their mean).
"""

from __future__ import annotations

import argparse
import glob
import json
import sys
from pathlib import Path

import numpy as np
from scipy.stats import sem

GROUPS = {"greedy": ["greedy"], "personas": ["persona:agreeable", "persona:extraverted", "persona:neurotic"],
          "SP held-out": ["sp-heldout-3", "sp-heldout-4"]}


def seat_means(path: str) -> dict[str, dict[str, float]]:
    partners = json.loads(Path(path).read_text())["partners"]
    seats = sorted(partners["greedy"]["scores_by_seat"], key=int)
    return {group: {seat: float(np.mean([np.mean(partners[p]["scores_by_seat"][seat]) for p in names]))
                    for seat in seats} for group, names in GROUPS.items()}


def cell(values: list[float]) -> str:
    return f"{np.mean(values):.0f}" if len(values) < 2 else f"{np.mean(values):.0f} ± {sem(values):.0f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("recipes", nargs="+", help="NAME=GLOB of evaluation.json files, one per seed")
    parser.add_argument("--out", required=True)
    parser.add_argument("--title", default="")
    args = parser.parse_args()
    rows, seats = [], None
    for item in args.recipes:
        name, _, pattern = item.partition("=")
        files = sorted(glob.glob(pattern))
        if not name or not files:
            raise SystemExit(f"{item!r}: expected NAME=GLOB matching at least one evaluation.json")
        means = [seat_means(f) for f in files]
        seats = seats or list(means[0]["greedy"])
        rows.append((name, len(files), {g: {s: [m[g][s] for m in means] for s in seats} for g in GROUPS}))
    header = "| recipe | seeds | " + " | ".join(f"{g}, seat {s}" for g in GROUPS for s in seats) + " |"
    lines = [f"**{args.title}**" if args.title else "", "", header, "|" + "---|" * (2 + len(GROUPS) * len(seats))]
    for name, n, groups in rows:
        lines.append(f"| {name} | {n} | " + " | ".join(cell(groups[g][s]) for g in GROUPS for s in seats) + " |")
    lines += ["", "Mean over seeds of each seed's mean score at the seat (5 games per partner and seat, from each "
              "evaluation's own first game seed), ± the standard error over seeds; personas: the mean of agreeable, "
              "extraverted and neurotic; SP held-out: the mean of the replicate's teams 3 and 4.", ""]
    Path(args.out).write_text("\n".join(lines))
    sys.stdout.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
