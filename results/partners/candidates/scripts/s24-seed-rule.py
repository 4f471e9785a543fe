"""Session 24: does a validation score (partners the check never uses) rank best-response seeds as the check does?

    python results/partners/candidates/scripts/s24-seed-rule.py --layout pipeline --out OUT.md \
        MEP:0=VALIDATION.json:CHECK.json MEP:1=... GAMMA:0=...

Each item is one (method, seed): its `training.evaluation.fair_eval` result with the validation partners (random,
the zoo's held-out SP teams, FCP, HSP), and its `training.evaluation.partner_check` result (`--replace`, the
layout only). Validation: the mean score over those partners and every seat. Check: per seat, the score with
greedy and with the personas as a fraction of the greedy cook's in the same seat, and their mean over the seats.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from scipy.stats import spearmanr


def validation(path: str) -> float:
    partners = json.loads(Path(path).read_text())["partners"]
    return float(np.mean([np.mean(scores) for p in partners.values() for scores in p["scores_by_seat"].values()]))


def check(path: str, label: str, layout: str) -> dict[int, dict[str, float]]:
    rows = [r for r in json.loads(Path(path).read_text())["rows"] if r["label"] == label and r["layout"] == layout]
    out = {}
    for row in rows:
        out[row["seat"]] = {kind: float(np.mean([np.mean(v) for v in row["scores"][kind].values()]) /
                                        np.mean([np.mean(v) for v in row["reference"][kind].values()]))
                            for kind in ("greedy", "personas")}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("items", nargs="+", help="LABEL:SEED=VALIDATION_JSON:CHECK_JSON")
    parser.add_argument("--layout", required=True)
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    table: dict[str, list[tuple[str, float, dict[int, dict[str, float]]]]] = {}
    for item in args.items:
        key, _, files = item.partition("=")
        label, _, seed = key.partition(":")
        valid, _, checked = files.partition(":")
        table.setdefault(label, []).append((seed, validation(valid), check(checked, label, args.layout)))
    seats = sorted(next(iter(table.values()))[0][2])
    head = "| method | seed | validation | " + " | ".join(f"seat {s}: greedy / personas" for s in seats) + \
        " | check, mean |"
    lines = [head, "|" + "---|" * (4 + len(seats))]
    verdicts = []
    for label, seeds in table.items():
        means = []
        for seed, valid, checked in seeds:
            mean = float(np.mean([v for s in seats for v in checked[s].values()]))
            means.append(mean)
            cells = " | ".join(f"{checked[s]['greedy']:.2f} / {checked[s]['personas']:.2f}" for s in seats)
            lines.append(f"| {label} | {seed} | {valid:.1f} | {cells} | {mean:.3f} |")
        picked = seeds[int(np.argmax([v for _, v, _ in seeds]))][0]
        best = seeds[int(np.argmax(means))][0]
        rho = spearmanr([v for _, v, _ in seeds], means).statistic if len(seeds) > 2 else float("nan")
        verdicts.append(f"* {label}: validation picks seed {picked}; the check's best is seed {best}; "
                        f"Spearman's rho over the {len(seeds)} seeds {rho:.2f}.")
    lines += ["", *verdicts, ""]
    Path(args.out).write_text("\n".join(lines))
    sys.stdout.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
