"""The human proxy's teams beside real human teams, in teamwork measures (`training.evaluation.proxy_measures`).

For each layout with a human proxy (`agents/zoo/<layout>/hproxy`, cloned from overcooked-ai's human trials), it
plays the proxy with itself and every zoo method with the proxy at every seat, and measures the games as
`overcooked.human_data measures` measures the human-human trials (`overcooked.measures`, docs/measures.md). The
table puts the human teams' row (read from `results/human_data/measures.json`) first, so what our agents do with
the proxy is read against what people did together. A caveat goes with it: the human trials ran in real time,
where a person presses no key on most frames, so their idle shares are not comparable with lockstep play.
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import tyro

from agents.match import play_games
from agents.specs import load_agent
from overcooked.human_data import measures_markdown
from overcooked.layouts import get_layout
from overcooked.measures import replay_many, seat_rows
from training.evaluate import defined_mean
from training.evaluation.heldout import HUMAN_PROXY, method_order
from training.experiments.methods import METHODS

HUMANS = "humans (overcooked-ai trials)"


@dataclass(frozen=True)
class ProxyMeasuresConfig:
    """Measure the zoo's teams with the human proxy beside the human-human trials."""

    layouts: tuple[str, ...] = ("forced_coordination", "asymmetric_advantages")
    """Layouts whose zoo folder holds a human proxy."""
    episodes: int = 10
    """Games per (team, seat); game e uses seed `seed + e`."""
    seed: int = 0
    zoo: str = "agents/zoo"
    humans: str = "results/human_data/measures.json"
    """`python -m overcooked.human_data measures --out results/human_data/measures`'s JSON (made by make human-data)."""
    out: str = "results/human_data/with_proxy"
    """Writes <out>.json and <out>.md."""


def trials(layout_name: str, results: list[Any], focal: list[int | None]) -> list[dict[str, Any]]:
    """Games as the human-data table's trial records (`overcooked.human_data.trial_measures`), and more.

    Each also holds the focal seat's share (`ai_share`, None for the proxy's own games) and the game's score.
    """
    measured = replay_many(get_layout(layout_name), [r.history.actions for r in results])
    out = []
    for k, seat in enumerate(focal):
        seats = seat_rows(measured, k)
        shares = [s["share"] for s in seats if not math.isnan(s["share"])]
        ai = None if seat is None or math.isnan(seats[seat]["share"]) else seats[seat]["share"]
        out.append({"steps": int(measured["steps"][k]), "seats": seats, "concurrent": float(measured["concurrent"][k]),
                    "hand_off_wait": float(measured["hand_off_wait"][k]), "max_share": max(shares, default=math.nan),
                    "ai_share": ai, "score": results[k].score})
    return out


def measure(config: ProxyMeasuresConfig) -> dict[str, dict[str, list[dict[str, Any]]]]:
    """{layout: {team: trial records}}: the proxy with itself, then each zoo method with it at every seat."""
    report: dict[str, dict[str, list[dict[str, Any]]]] = {}
    for name in config.layouts:
        folder = Path(config.zoo) / name
        proxy = folder / HUMAN_PROXY
        if not (proxy / "meta.json").exists():
            raise ValueError(f"{proxy}: no human proxy for {name} (train one with training.algorithms.bc, "
                             f"docs/human-data.md)")
        n = get_layout(name).n_agents
        methods = sorted((m for m in METHODS if (folder / m / "meta.json").exists()), key=method_order)
        line_ups: list[tuple[str, list[str], int | None]] = [(f"{HUMAN_PROXY} + {HUMAN_PROXY}", [str(proxy)] * n, None)]
        for method in methods:
            for seat in range(n):
                seats = [str(proxy)] * n
                seats[seat] = str(folder / method)
                line_ups.append((f"{method} + {HUMAN_PROXY}", seats, seat))
        seeds = [config.seed + e for e in range(config.episodes)]
        games = play_games(get_layout(name), [[load_agent(s) for s in seats] for _, seats, _ in line_ups
                                              for _ in seeds], seeds=seeds * len(line_ups))
        records = trials(name, games, [seat for *_, seat in line_ups for _ in seeds])
        report[name] = {}
        for k, (team, _, _) in enumerate(line_ups):
            report[name].setdefault(team, []).extend(records[k * len(seeds):(k + 1) * len(seeds)])
    return report


def markdown(report: dict[str, dict[str, list[dict[str, Any]]]], humans: dict[str, list[dict[str, Any]]],
             episodes: int) -> str:
    """Per layout: the human teams' row, then the proxy's and each method's, in the human-data table's columns."""
    parts = []
    for name, teams in report.items():
        rows = {HUMANS: humans[name]} if name in humans else {}
        rows.update(teams)
        table = measures_markdown(rows, ordered=True).replace("| layout | trials |", "| team | games |")
        ai = ["AI's chain share"] + ["–" if team in (HUMANS, f"{HUMAN_PROXY} + {HUMAN_PROXY}") else
                                      _share([t["ai_share"] for t in trials]) for team, trials in rows.items()]
        scores = ["score"] + ["–" if team == HUMANS else f"{np.mean([t['score'] for t in trials]):.0f}"
                              for team, trials in rows.items()]
        lines = table.split("\n")
        lines[0] += f" {ai[0]} | {scores[0]} |"
        lines[1] += "---|---|"
        lines[2:] = [f"{line} {a} | {s} |" for line, a, s in zip(lines[2:], ai[1:], scores[1:], strict=True)]
        parts += [f"**{name}**", "", *lines, ""]
    return ("The human proxy's teams beside overcooked-ai's human-human trials, in the same teamwork measures "
            "(`overcooked.measures`, docs/measures.md). Made with `python -m training.evaluation.proxy_measures` "
            f"({episodes} games per team and seat, every seat; the human rows from "
            "`results/human_data/measures.json`, both splits). The human trials ran in real time (about 6 frames a "
            "second, a person presses no key on most frames), so their idle share is not comparable with the "
            "lockstep games below; their division of labour and hand-offs are.\n\n" + "\n".join(parts))


def _share(values: list[float | None]) -> str:
    """The mean of the defined shares as a table cell (`training.evaluate.defined_mean`; '–' if none)."""
    mean = defined_mean([v for v in values if v is not None] or [np.nan])
    return "–" if mean is None else f"{mean:.2f}"


def main(config: ProxyMeasuresConfig) -> int:
    humans_file = Path(config.humans)
    try:
        humans = json.loads(humans_file.read_text()) if humans_file.exists() else {}
        report = measure(config)
    except (OSError, ValueError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    text = markdown(report, humans, config.episodes)
    out = Path(config.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps(report, indent=1) + "\n")
    out.with_suffix(".md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main(tyro.cli(ProxyMeasuresConfig)))
