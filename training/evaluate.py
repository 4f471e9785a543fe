r"""Evaluate agents, one per seat, over N episodes with fixed seeds: `python -m training.evaluate`.

    python -m training.evaluate --layout forced_coordination --seat greedy \
        --seat agents/zoo/forced_coordination/sp --episodes 10

SPEC is the agent-spec grammar of `agents.specs` (greedy, random, a policy directory, module:Class).
Episode e uses seed `seed + e` for every seat, so runs are repeatable. The episodes are played together as
one batch (`agents.match.play_games`), each with its own agents, and equal the games played one by one.

Beside the score, every evaluation here reports how each seat worked (`seat_work`, from `overcooked.measures`):
its share of the team's soup-chain sub-tasks and its share of idle steps. A bystander, which scores what its
partner scores alone, shows a share near 0 (docs/measures.md).
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import tyro

from agents.match import GameResult, play_games
from agents.specs import AgentSpecError, load_agent
from overcooked.layouts import Layout, get_layout
from overcooked.measures import replay_many
from overcooked.rules import RulesConfig

WORK = ("share", "idle")
"""The measures every evaluation reports beside the score: a seat's share of its team's soup chain, and of idle
steps (`overcooked.measures`)."""


def seat_work(layout: Layout, results: Sequence[GameResult], rules: RulesConfig | None = None) -> dict[str, np.ndarray]:
    """{share, idle}: (G, A) arrays, every seat of every game played.

    Each seat's share of its team's soup chain (NaN where nobody did any of it) and of idle steps, from the games'
    recorded actions replayed through the engine.
    """
    if not results:
        return {name: np.zeros((0, layout.n_agents)) for name in WORK}
    measured = replay_many(layout, [result.history.actions for result in results], rules)
    return {name: measured[name] for name in WORK}


def defined_mean(values: np.ndarray | Sequence[float]) -> float | None:
    """The mean of the defined values (a share is undefined in a game where the team did nothing); None if none.

    Examples:
        >>> defined_mean([0.5, float("nan"), 0.25]), defined_mean([float("nan")])
        (0.375, None)
    """
    flat = np.asarray(values, dtype=float).ravel()
    flat = flat[~np.isnan(flat)]
    return round(float(flat.mean()), 4) if flat.size else None


def work_text(share: float | None, idle: float | None) -> str:
    """'share · idle' as a table cell ('–' for what was not measured).

    Examples:
        >>> work_text(0.4812, 0.07), work_text(None, 0.5)
        ('0.48 · 0.07', '– · 0.50')
    """
    def fmt(value: float | None) -> str:
        return "–" if value is None else f"{value:.2f}"

    return f"{fmt(share)} · {fmt(idle)}"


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
    share: list[float | None]
    """Each seat's mean share of the team's soup chain (`seat_work`)."""
    idle: list[float | None]
    """Each seat's mean share of idle steps."""

    def to_json(self) -> dict[str, object]:
        return {"layout": self.layout, "seats": self.seats, "episodes": self.episodes,
                "score_mean": self.score_mean, "score_std": self.score_std, "deliveries_mean": self.deliveries_mean,
                "share": self.share, "idle": self.idle}


def evaluate(layout_name: str, seats: list[str], episodes: int, seed: int = 0) -> Evaluation:
    """Mean and std of the team score (all sparse + shaped rewards) and mean deliveries."""
    layout = get_layout(layout_name)
    if len(seats) != layout.n_agents:
        raise ValueError(f"layout {layout_name!r} has {layout.n_agents} seats, got {len(seats)} --seat specs")
    lineups = [[load_agent(spec) for spec in seats] for _ in range(episodes)]
    results = play_games(layout, lineups, seeds=[seed + e for e in range(episodes)])
    scores = [r.score for r in results]
    work = seat_work(layout, results)
    per_seat = {name: [defined_mean(work[name][:, seat]) for seat in range(layout.n_agents)] for name in WORK}
    return Evaluation(layout_name, list(seats), episodes, float(np.mean(scores)), float(np.std(scores)),
                      float(np.mean([r.deliveries for r in results])), scores, **per_seat)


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
            print(f"{'seat ' + str(seat):12} {spec}  (chain share · idle: "
                  f"{work_text(result.share[seat], result.idle[seat])})")
        print(f"{'score':12} {result.score_mean:.1f} ± {result.score_std:.1f} over {result.episodes} episodes")
        print(f"{'deliveries':12} {result.deliveries_mean:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(tyro.cli(EvaluateConfig)))
