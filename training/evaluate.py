r"""Evaluate agents, one per seat, over N episodes with fixed seeds: `python -m training.evaluate`.

    python -m training.evaluate --layout forced_coordination --seat greedy \
        --seat agents/zoo/forced_coordination/sp --episodes 10

SPEC is the agent-spec grammar of `agents.specs` (greedy, random, a policy directory, module:Class).
Episode e uses seed `seed + e` for every seat, so runs are repeatable. The episodes are played together as
one batch (`agents.match.play_games`), each with its own agents, and equal the games played one by one.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field

import numpy as np
import tyro

from agents.match import play_games
from agents.specs import AgentSpecError, load_agent
from overcooked.layouts import get_layout


@dataclass(frozen=True)
class EvaluateConfig:
    """Play one agent per seat."""

    layout: str
    """Shipped layout name."""
    seat: tyro.conf.UseAppendAction[list[str]] = field(default_factory=list)
    """Agent spec of each seat, in seat order (repeat the flag once per seat)."""
    episodes: int = 10
    seed: int = 0
    """Seed of the first episode."""
    json: bool = False
    """Print one JSON object instead of a table."""


@dataclass(frozen=True)
class Evaluation:
    layout: str
    seats: list[str]
    episodes: int
    score_mean: float
    score_std: float
    deliveries_mean: float
    scores: list[int]

    def to_json(self) -> dict[str, object]:
        return {"layout": self.layout, "seats": self.seats, "episodes": self.episodes,
                "score_mean": self.score_mean, "score_std": self.score_std, "deliveries_mean": self.deliveries_mean}


def evaluate(layout_name: str, seats: list[str], episodes: int, seed: int = 0) -> Evaluation:
    """Mean and std of the team score (all sparse + shaped rewards) and mean deliveries."""
    layout = get_layout(layout_name)
    if len(seats) != layout.n_agents:
        raise ValueError(f"layout {layout_name!r} has {layout.n_agents} seats, got {len(seats)} --seat specs")
    lineups = [[load_agent(spec) for spec in seats] for _ in range(episodes)]
    results = play_games(layout, lineups, seeds=[seed + e for e in range(episodes)])
    scores = [r.score for r in results]
    return Evaluation(layout_name, list(seats), episodes, float(np.mean(scores)), float(np.std(scores)),
                      float(np.mean([r.deliveries for r in results])), scores)


def main(config: EvaluateConfig) -> int:
    try:
        result = evaluate(config.layout, config.seat, config.episodes, config.seed)
    except (KeyError, ValueError, AgentSpecError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    if config.json:
        print(json.dumps(result.to_json()))
    else:
        print(f"{'layout':12} {result.layout}")
        for seat, spec in enumerate(result.seats):
            print(f"{'seat ' + str(seat):12} {spec}")
        print(f"{'score':12} {result.score_mean:.1f} ± {result.score_std:.1f} over {result.episodes} episodes")
        print(f"{'deliveries':12} {result.deliveries_mean:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(tyro.cli(EvaluateConfig)))
