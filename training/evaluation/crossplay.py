"""Cross-play heatmap: `python -m training.evaluation.crossplay --layout L --spec A --spec B ... --out crossplay.png`.

Cell (i, j) is the mean team score of spec i at seat 0 with spec j in every other seat, averaged with
the swapped seating (j at seat 0, i elsewhere) so the matrix does not depend on who sits where.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib
import numpy as np
import tyro

from training.evaluate import evaluate

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


@dataclass(frozen=True)
class CrossplayConfig:
    """Play every pair of agents and draw the score matrix."""

    layout: str
    spec: tyro.conf.UseAppendAction[list[str]] = field(default_factory=list)
    """Agent specs to pair (repeat the flag)."""
    label: tyro.conf.UseAppendAction[list[str]] = field(default_factory=list)
    """Short names for the specs, in the same order (defaults to the specs)."""
    episodes: int = 4
    out: str = "crossplay.png"


def crossplay(layout: str, specs: list[str], n_agents: int, episodes: int) -> np.ndarray:
    """(S, S) mean team scores over both seatings."""
    scores = np.zeros((len(specs), len(specs)))
    for i, first in enumerate(specs):
        for j, other in enumerate(specs):
            a = evaluate(layout, [first] + [other] * (n_agents - 1), episodes).score_mean
            b = evaluate(layout, [other] + [first] * (n_agents - 1), episodes).score_mean
            scores[i, j] = (a + b) / 2
    return scores


def draw(scores: np.ndarray, labels: list[str], title: str, out: Path) -> Path:
    fig, ax = plt.subplots(figsize=(1.2 * len(labels) + 2, 1.0 * len(labels) + 1.5))
    image = ax.imshow(scores, cmap="viridis")
    ax.set_xticks(range(len(labels)), labels, rotation=45, ha="right")
    ax.set_yticks(range(len(labels)), labels)
    for (i, j), value in np.ndenumerate(scores):
        ax.text(j, i, f"{value:.0f}", ha="center", va="center", color="w" if value < scores.max() / 2 else "k")
    ax.set_title(title)
    fig.colorbar(image, ax=ax, label="team score")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main(config: CrossplayConfig) -> int:
    from overcooked.layouts import get_layout

    labels = config.label or config.spec
    if len(labels) != len(config.spec):
        print("error: give one --label per --spec", file=sys.stderr)
        return 2
    scores = crossplay(config.layout, config.spec, get_layout(config.layout).n_agents, config.episodes)
    draw(scores, labels, f"cross-play on {config.layout}", Path(config.out))
    print(json.dumps({"layout": config.layout, "labels": labels, "scores": scores.round(1).tolist()}))
    return 0


if __name__ == "__main__":
    sys.exit(main(tyro.cli(CrossplayConfig)))
