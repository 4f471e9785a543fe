"""Session 25: one method's rows of several partner checks side by side, with each row's total shortfall.

    python results/partners/candidates/scripts/s25-check-table.py --layout asymmetric_advantages --method MEP \
        "shipped=results/partners/study_partners.json" "noise 0.3=results/partners/candidates/s25-aa-mep-noise30.json"

Each NAME=FILE is one `training.evaluation.partner_check` result (`--replace` puts the candidate under the method's
label). A cell is greedy / personas / hproxy, each the mean score over the check's games; the last column of a seat
is the sum over the three goals of how far the row falls short of each (a goal met counts 0), in units of its goal:
the distance to meeting all three.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

GOALS = {"greedy": 0.95, "personas": 0.95, "hproxy": 1.0}


def rows(path: str, layout: str, method: str) -> dict[int, dict[str, tuple[float, float]]]:
    """Per seat, per column: -> (the partner's mean score, the greedy cook's in that seat)."""
    out: dict[int, dict[str, tuple[float, float]]] = {}
    for row in json.loads(Path(path).read_text())["rows"]:
        if row["layout"] == layout and row["label"] == method:
            out[row["seat"]] = {
                column: (float(np.mean([np.mean(v) for v in row["scores"][column].values()])),
                         float(np.mean([np.mean(v) for v in row["reference"][column].values()])))
                for column in GOALS if row["scores"].get(column)}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checks", nargs="+", help="NAME=FILE of partner_check results")
    parser.add_argument("--layout", required=True)
    parser.add_argument("--method", required=True, help="the row label, MEP, GAMMA or IBTS")
    args = parser.parse_args()
    table = {name: rows(path, args.layout, args.method) for name, path in (c.split("=", 1) for c in args.checks)}
    seats = sorted({seat for by_seat in table.values() for seat in by_seat})
    columns = [c for c in GOALS if any(c in table[n].get(s, {}) for n in table for s in seats)]
    head = " / ".join(columns)
    out = [f"| {args.layout}, {args.method} | " + " | ".join(f"seat {s}: {head} | shortfall" for s in seats) + " |",
           "|---|" + "---|---|" * len(seats)]
    for name, by_seat in table.items():
        cells = []
        for seat in seats:
            got = by_seat.get(seat, {})
            scores = " / ".join(f"**{got[c][0]:.0f}**" if got[c][0] >= GOALS[c] * got[c][1] else f"{got[c][0]:.0f}"
                                for c in columns)
            short = sum(max(0.0, GOALS[c] - got[c][0] / got[c][1]) for c in columns)
            cells += [scores, f"{short:.2f}"]
        out.append(f"| {name} | " + " | ".join(cells) + " |")
    sys.stdout.write("\n".join(out) + "\n")


if __name__ == "__main__":
    main()
