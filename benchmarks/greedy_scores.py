"""Greedy team scores on every shipped layout (3 seeds): `python -m benchmarks.greedy_scores`."""
import time, sys
from overcooked.layouts import LAYOUTS
from agents.scripted import GreedyAgent
from agents.match import play_game
for name, layout in LAYOUTS.items():
    scores=[play_game(layout, [GreedyAgent() for _ in range(layout.n_agents)], seed=s) for s in range(3)]
    print(f"{name:26} scores {[r.score for r in scores]} deliveries {[r.deliveries for r in scores]}")
