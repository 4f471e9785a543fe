"""Greedy team deliveries on every shipped layout and two trace layouts: `python -m benchmarks.greedy_scores`.

Options: `--seeds N` (default 5); `--mixed` also plays, on the 2-agent layouts, teams where one seat is a
`RandomAgent` and the other greedy.
"""

from __future__ import annotations

import argparse
import time

from agents.match import play_game
from agents.scripted import GreedyAgent, RandomAgent
from overcooked.layouts import LAYOUTS, Layout, parse_layout

EXTRA = {
    "counter_circuit_3p": ["XXXPPXXX", "X  2   X", "D XXXX S", "X 31   X", "XXXOOXXX"],
    "multiplayer_schelling": ["XXSPDXX", "X  1  X", "X  X  X", "O3   4O", "X  X  X", "X  2  X", "XXDPSXX"],
}


def layouts() -> dict[str, Layout]:
    """The shipped layouts plus the trace layouts of `EXTRA`."""
    return {**LAYOUTS, **{name: parse_layout(rows, name=name) for name, rows in EXTRA.items()}}


def main() -> None:
    """Print deliveries (and scores) per layout and seed."""
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--mixed", action="store_true")
    args = parser.parse_args()
    start = time.perf_counter()
    for name, layout in layouts().items():
        seats = layout.n_agents
        results = [play_game(layout, [GreedyAgent() for _ in range(seats)], seed=s) for s in range(args.seeds)]
        print(f"{name:26} deliveries {[r.deliveries for r in results]} scores {[r.score for r in results]}")
    if args.mixed:
        for name, layout in layouts().items():
            if layout.n_agents != 2:
                continue
            for random_seat in range(2):
                team = [RandomAgent() if seat == random_seat else GreedyAgent() for seat in range(2)]
                results = [play_game(layout, team, seed=s) for s in range(args.seeds)]
                print(f"{name:26} random@{random_seat} deliveries {[r.deliveries for r in results]}")
    print(f"{time.perf_counter() - start:.1f} s")


if __name__ == "__main__":
    main()
