"""Evaluation speed: `python -m benchmarks.evaluation [--episodes 4] [--repeats 2]`.

The persona grid of `training.evaluation.paper_eval synthetic` is many games of one layout with the same policies.
This plays a sample of it both ways in one run, alternating: one game at a time (`agents.match.play_game`,
as evaluation did before) and all games of a layout together (`agents.match.play_games`), and checks that
both give the same games. It prints one JSON line per (layout, way) with seconds per game, the speed-up
as a ratio measured in the same run, and the IBTS agent's per-step cost at batch 1 (the server, where
each game asks alone unless games wait at the same moment) and at the grid's batch (`benchmarks.agents`).
The whole grid's wall time is in the `wall_time_s` of `results/paper_eval/synthetic_personas.json`.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from agents.match import play_game, play_games
from agents.specs import load_agent
from benchmarks.agents import measure
from overcooked.layouts import get_layout

ZOO = Path(__file__).parents[1] / "agents" / "zoo"
SAMPLE = {"forced_coordination_3": ("ibts", "mep"), "pipeline": ("ibts", "gamma")}
"""Layouts and methods of the sample: a 3-agent and a 2-agent setting, IBTS and an MLP best response."""


def lineups(layout_name: str, methods: tuple[str, ...], episodes: int) -> tuple[list[list], list[int]]:
    """Every method at every seat with `persona:neurotic` elsewhere, `episodes` games each, with their seeds."""
    layout = get_layout(layout_name)
    games, seeds = [], []
    for method in methods:
        for seat in range(layout.n_agents):
            for episode in range(episodes):
                specs = ["persona:neurotic"] * layout.n_agents
                specs[seat] = str(ZOO / layout_name / method)
                games.append([load_agent(spec) for spec in specs])
                seeds.append(episode)
    return games, seeds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=4, help="episodes per method and seat in the sample")
    parser.add_argument("--repeats", type=int, default=2, help="alternating rounds of both ways")
    args = parser.parse_args()
    import torch

    torch.set_num_threads(1)  # as paper_eval's workers
    load_before = round(os.getloadavg()[0], 2)
    for layout_name, methods in SAMPLE.items():
        layout = get_layout(layout_name)
        timings: dict[str, list[float]] = {"one_by_one": [], "together": []}
        for _ in range(args.repeats):
            games, seeds = lineups(layout_name, methods, args.episodes)
            began = time.perf_counter()
            alone = [play_game(layout, lineup, seed=seed) for lineup, seed in zip(games, seeds, strict=True)]
            timings["one_by_one"].append((time.perf_counter() - began) / len(games))
            games, seeds = lineups(layout_name, methods, args.episodes)
            began = time.perf_counter()
            together = play_games(layout, games, seeds=seeds)
            timings["together"].append((time.perf_counter() - began) / len(games))
            assert [r.history.actions for r in alone] == [r.history.actions for r in together], "batched games differ"
        ibts = str(ZOO / layout_name / "ibts")
        per_step = {f"ibts_batch_{b}_ms": measure(ibts, layout_name, b, 60)["per_game_step_ms"]
                    for b in (1, len(games))}
        best = {way: min(values) for way, values in timings.items()}
        print(json.dumps({"layout": layout_name, "methods": list(methods), "games": len(games),
                          "s_per_game_one_by_one": round(best["one_by_one"], 3),
                          "s_per_game_together": round(best["together"], 3),
                          "speedup": round(best["one_by_one"] / best["together"], 2), **per_step,
                          "cpus": os.cpu_count(), "load_avg_1m_before": load_before,
                          "at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}))


if __name__ == "__main__":
    main()
