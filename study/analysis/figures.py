"""The report's figures (matplotlib, Agg backend): plots only, from the results of `hypotheses`.

`score_figure` follows the paper's human-study figure: mean task score per partner with SEM error bars and
Holm-corrected Wilcoxon markers (IBTS against each baseline), one panel per condition x layout.
`questionnaire_figure` follows its questionnaire figure: mean rating per subscale and partner, the human
teammate as reference in 2h1a, with NASA-TLX beside it. `teamwork_figure` (ours, exploratory) shows who did what:
each seat role's share of the soup chain and the hand-offs between roles, per partner.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend is chosen before pyplot is imported)

from study.analysis.hypotheses import Comparison, Summary, stars  # noqa: E402
from study.analysis.load import HUMAN, PARTNERS, RAW_TLX, TEAM_SUBSCALES, TLX_SUBSCALES, layout_label  # noqa: E402

COLOURS = {"MEP": "#4C72B0", "GAMMA": "#DD8452", "IBTS": "#55A868", HUMAN: "#8C8C8C"}
_CONDITION_TITLE = {"1h1a": "1 human + 1 AI", "2h1a": "2 humans + 1 AI"}


def _cell(summaries: Sequence[Summary], condition: str, family: str, partner: str) -> Summary | None:
    return next((s for s in summaries if (s.condition, s.family, s.partner) == (condition, family, partner)), None)


def score_figure(summaries: Sequence[Summary], comparisons: Sequence[Comparison],
                 layouts: dict[str, list[str]], path: Path, *, ylabel: str) -> Path:
    """Bars of mean score per partner with SEM bars and significance brackets; one panel per condition x layout."""
    panels = [(condition, layout) for condition, names in layouts.items() for layout in names]
    if not panels:
        panels = [("none", "none")]
    columns = max(len(names) for names in layouts.values()) if layouts else 1
    rows = max(len(layouts), 1)
    figure, axes = plt.subplots(rows, columns, figsize=(3.2 * columns, 3.0 * rows), squeeze=False)
    for axis in axes.flat:
        axis.set_visible(False)
    for row, (condition, names) in enumerate(layouts.items()):
        for column, layout in enumerate(names):
            _score_panel(axes[row][column], summaries, comparisons, condition, layout)
            if column == 0:
                axes[row][column].set_ylabel(f"{_CONDITION_TITLE.get(condition, condition)}\n{ylabel}")
    if not layouts:
        axes[0][0].set_visible(True)
        axes[0][0].text(0.5, 0.5, "no analysable games", ha="center", va="center")
        axes[0][0].set_axis_off()
    figure.tight_layout()
    figure.savefig(path, dpi=150)
    plt.close(figure)
    return path


def _score_panel(axis: plt.Axes, summaries: Sequence[Summary], comparisons: Sequence[Comparison],
                 condition: str, layout: str) -> None:
    axis.set_visible(True)
    tops = []
    for x, partner in enumerate(PARTNERS):
        cell = _cell(summaries, condition, layout, partner)
        if cell is None or cell.mean is None:
            axis.text(x, 0, "n/a", ha="center", va="bottom", fontsize=8)
            tops.append(0.0)
            continue
        axis.bar(x, cell.mean, yerr=cell.sem or 0.0, color=COLOURS[partner], capsize=4, width=0.7)
        tops.append(cell.mean + (cell.sem or 0.0))
    height = max(max(tops), 1.0)
    level = height * 1.06
    here = [c for c in comparisons if (c.condition, c.family) == (condition, layout)]
    # narrow brackets low, wide ones above them
    for comparison in sorted(here, key=lambda c: abs(PARTNERS.index(c.a) - PARTNERS.index(c.b))):
        marker = stars(comparison.p_holm)
        if not marker:
            continue
        left, right = sorted(PARTNERS.index(p) for p in (comparison.a, comparison.b))
        axis.plot([left, left, right, right], [level, level * 1.02, level * 1.02, level], color="black", lw=0.8)
        axis.text((left + right) / 2, level * 1.025, marker, ha="center", va="bottom")
        level *= 1.12
    axis.set_ylim(0, max(level, height * 1.15))
    axis.set_xticks(range(len(PARTNERS)), PARTNERS)
    n = max((s.n for s in summaries if (s.condition, s.family) == (condition, layout)), default=0)
    axis.set_title(f"{layout_label(layout)} (n = {n})", fontsize=10)
    axis.spines[["top", "right"]].set_visible(False)


def questionnaire_figure(summaries: Sequence[Summary], conditions: Sequence[str], path: Path) -> Path:
    """Mean rating per subscale and partner (team effectiveness, 1-5) and NASA-TLX (0-100), per condition."""
    rows = max(len(conditions), 1)
    figure, axes = plt.subplots(rows, 2, figsize=(11, 3.2 * rows), squeeze=False,
                                gridspec_kw={"width_ratios": [4, 7]})
    for row, condition in enumerate(conditions):
        title = _CONDITION_TITLE.get(condition, condition)
        _grouped_bars(axes[row][0], summaries, condition, "team_effectiveness", TEAM_SUBSCALES, (1, 5))
        axes[row][0].set_title(f"{title}: team effectiveness", fontsize=10)
        _grouped_bars(axes[row][1], summaries, condition, "nasa_tlx", (RAW_TLX, *TLX_SUBSCALES), (0, 100))
        axes[row][1].set_title(f"{title}: NASA-TLX (higher = more workload)", fontsize=10)
    if not conditions:
        for axis in axes.flat:
            axis.text(0.5, 0.5, "no questionnaire answers", ha="center", va="center")
            axis.set_axis_off()
    handles = [plt.Rectangle((0, 0), 1, 1, color=colour) for colour in COLOURS.values()]
    figure.legend(handles, list(COLOURS), loc="upper center", ncol=len(COLOURS), frameon=False)
    figure.tight_layout(rect=(0, 0, 1, 0.93))
    figure.savefig(path, dpi=150)
    plt.close(figure)
    return path


def _grouped_bars(axis: plt.Axes, summaries: Sequence[Summary], condition: str, instrument: str,
                  subscales: Sequence[str], limits: tuple[int, int]) -> None:
    partners = [p for p in (*PARTNERS, HUMAN)
                if any(s.condition == condition and s.partner == p and s.family.startswith(f"{instrument}:")
                       for s in summaries)]
    width = 0.8 / max(len(partners), 1)
    for index, partner in enumerate(partners):
        for x, subscale in enumerate(subscales):
            cell = _cell(summaries, condition, f"{instrument}:{subscale}", partner)
            if cell is None or cell.mean is None:
                continue
            offset = (index - (len(partners) - 1) / 2) * width
            axis.bar(x + offset, cell.mean - limits[0], bottom=limits[0], yerr=cell.sem or 0.0, width=width,
                     color=COLOURS[partner], capsize=2)
    if not partners:
        axis.text(0.5, 0.5, "no answers", ha="center", va="center", transform=axis.transAxes)
    axis.set_xticks(range(len(subscales)), [s.replace("_", " ") for s in subscales], fontsize=8)
    axis.set_ylim(limits[0], limits[1] + 0.05 * (limits[1] - limits[0]))
    axis.spines[["top", "right"]].set_visible(False)


def teamwork_figure(work: dict[str, dict[str, dict[str, Any]]], path: Path) -> Path:
    """Who did what, per condition: each seat role's share of the soup chain by partner, and hand-offs.

    The bars are the shares; per partner, a matrix of the mean hand-offs in a game from each role (rows) to each
    (columns), where the release has them.
    """
    conditions = sorted(work)
    columns = 1 + len(PARTNERS)
    figure, axes = plt.subplots(len(conditions), columns, figsize=(3.0 * columns, 2.8 * len(conditions)),
                                squeeze=False)
    for row, condition in enumerate(conditions):
        bars = axes[row][0]
        partners = [p for p in PARTNERS if p in work[condition]]
        roles = max((work[condition][p]["roles"] for p in partners), key=len)
        width = 0.8 / max(len(partners), 1)
        for k, partner in enumerate(partners):
            entry = work[condition][partner]
            shares = [entry["share"][entry["roles"].index(r)] if r in entry["roles"] else None for r in roles]
            bars.bar([i + k * width for i in range(len(roles))], [s or 0.0 for s in shares], width,
                     color=COLOURS[partner], label=partner)
        bars.set_xticks([i + width * (len(partners) - 1) / 2 for i in range(len(roles))], roles)
        bars.set_ylim(0, 1)
        bars.set_ylabel(f"{_CONDITION_TITLE.get(condition, condition)}\nshare of the chain")
        bars.legend(fontsize=7)
        for column, partner in enumerate(PARTNERS, start=1):
            axis = axes[row][column]
            found = work[condition].get(partner)
            if found is None or "hand_offs" not in found:
                axis.set_axis_off()
                continue
            entry = found
            image = axis.imshow(entry["hand_offs"], cmap="Greens", vmin=0)
            axis.set_xticks(range(len(entry["roles"])), entry["roles"])
            axis.set_yticks(range(len(entry["roles"])), entry["roles"])
            axis.set_title(f"{partner}: hand-offs, giver → taker", fontsize=8)
            top = max((v for values in entry["hand_offs"] for v in values), default=0.0)
            for i, values in enumerate(entry["hand_offs"]):
                for j, value in enumerate(values):
                    axis.text(j, i, f"{value:.1f}", ha="center", va="center", fontsize=7,
                              color="white" if top and value > top / 2 else "black")
            figure.colorbar(image, ax=axis, fraction=0.046)
    figure.tight_layout()
    figure.savefig(path, dpi=150)
    plt.close(figure)
    return path
