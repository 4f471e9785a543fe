"""Score against budget: `python -m training.evaluation.budget_report --point 1=EVAL --point 2=EVAL ... --out PREFIX`.

Each point is one policy's `training.evaluation.fair_eval` result (`evaluation.json`) and the multiple of the base
budget it trained for (`experiments/budget.sh` trains them on one pool and seed). Writes `<PREFIX>.md`, a table with the
mean over every partner, the mean with each partner, and the score with greedy cooks at each of the policy's
seats beside the all-greedy team's in the same games, and `<PREFIX>.png`, the greedy seats and the mean against
the multiple.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import tyro  # noqa: E402

from overcooked.layouts import get_layout  # noqa: E402
from training.evaluate import evaluate  # noqa: E402

GREEDY = "greedy"


@dataclass(frozen=True)
class BudgetReportConfig:
    """Tabulate and plot one policy's held-out scores at several budgets."""

    point: tyro.conf.UseAppendAction[list[str]]
    """MULTIPLE=EVALUATION_JSON: a budget multiple (1 for the base) and its fair_eval result; repeat the flag."""
    out: str
    """Writes <out>.md and <out>.png."""
    title: str = ""


def load_points(points: list[str]) -> list[tuple[float, dict[str, Any]]]:
    """[(multiple, evaluation)] in multiple order; every evaluation must be of one layout, config and partners."""
    loaded = []
    for item in points:
        multiple, sep, path = item.partition("=")
        try:
            value = float(multiple)
        except ValueError:
            value = -1.0
        if not sep or value <= 0 or not Path(path).is_file():
            raise ValueError(f"--point {item!r}: expected MULTIPLE=EVALUATION_JSON, a positive number and a file")
        loaded.append((value, json.loads(Path(path).read_text())))
    loaded.sort(key=lambda point: point[0])
    first = loaded[0][1]
    for value, evaluation in loaded:
        same = (evaluation["layout"], evaluation["config"]["episodes"], evaluation["config"].get("seed"),
                list(evaluation["partners"]))
        if same != (first["layout"], first["config"]["episodes"], first["config"].get("seed"), list(first["partners"])):
            raise ValueError(f"--point {value:g}: its evaluation differs from the first in layout, episodes, seed "
                             "or partners, so its scores are not comparable")
    return loaded


def report(config: BudgetReportConfig) -> tuple[str, Any]:
    """The markdown table and the figure."""
    points = load_points(config.point)
    first = points[0][1]
    layout = get_layout(first["layout"])
    episodes, seed = int(first["config"]["episodes"]), int(first["config"].get("seed", 0))
    reference = evaluate(layout.name, [GREEDY] * layout.n_agents, episodes, seed).score_mean
    partners = list(first["partners"])
    seats = range(layout.n_agents)
    head = ["budget ×", "mean", *partners, *(f"greedy, seat {s}" for s in seats)]
    lines = [f"| {' | '.join(head)} |", "|---" * len(head) + "|"]
    greedy_by_seat = []
    for multiple, evaluation in points:
        means = [evaluation["partners"][p]["mean"] for p in partners]
        by_seat = [float(np.mean(evaluation["partners"][GREEDY]["scores_by_seat"][str(s)])) for s in seats]
        greedy_by_seat.append(by_seat)
        cells = [f"{multiple:g}", f"{np.mean(means):.1f}", *(f"{m:.1f}" for m in means),
                 *(f"**{v:.0f}**" if v >= reference else f"{v:.0f}" for v in by_seat)]
        lines.append(f"| {' | '.join(cells)} |")
    text = (f"{config.title}\n\n" if config.title else "") + "\n".join(lines) + (
        f"\n\nMean score over {episodes} games per partner and seat (seeds {seed}–{seed + episodes - 1}); the greedy "
        f"columns are the policy at that seat with greedy cooks elsewhere, bold where they reach the all-greedy "
        f"team's {reference:.0f} in the same games.\n")
    fig, ax = plt.subplots(figsize=(6, 4))
    multiples = [m for m, _ in points]
    for s in seats:
        ax.plot(multiples, [row[s] for row in greedy_by_seat], marker="o", label=f"greedy elsewhere, seat {s}")
    ax.plot(multiples, [np.mean([e["partners"][p]["mean"] for p in partners]) for _, e in points], marker="s",
            color="black", label="mean over partners")
    ax.axhline(reference, color="grey", linestyle="--", label="all-greedy team")
    ax.set(xscale="log", xlabel="budget (× the base)", ylabel="score per episode", title=config.title or layout.name)
    ax.set_xticks(multiples, [f"{m:g}×" for m in multiples])
    ax.legend(fontsize=7)
    fig.tight_layout()
    return text, fig


def main(config: BudgetReportConfig) -> int:
    try:
        text, fig = report(config)
    except (ValueError, KeyError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    out = Path(config.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".md").write_text(f"<!-- made by: python -m training.evaluation.budget_report "
                                      f"{' '.join(sys.argv[1:])} -->\n\n"
                                      + text)
    fig.savefig(out.with_suffix(".png"), dpi=110)
    plt.close(fig)
    print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main(tyro.cli(BudgetReportConfig)))
