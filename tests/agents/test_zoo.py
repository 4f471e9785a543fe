"""Every shipped policy loads (hashes, shapes, encoder version) and plays through the agent interface."""

import json
from pathlib import Path

import pytest

from agents.match import play_game
from agents.specs import load_agent
from overcooked.layouts import get_layout
from overcooked.rules import RulesConfig
from training.evaluate import evaluate

ZOO = Path(__file__).parents[2] / "agents" / "zoo"
POLICIES = sorted(path.parent for path in ZOO.glob("*/*/meta.json"))


def test_the_zoo_is_not_empty():
    assert POLICIES


@pytest.mark.parametrize("policy", POLICIES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_policy_loads_and_plays(policy):
    meta = json.loads((policy / "meta.json").read_text())
    layout = get_layout(meta["layout"])
    assert meta["layout"] == policy.parent.name and (policy / "README.md").exists()
    seats = [load_agent(str(policy))] + [load_agent("greedy") for _ in range(layout.n_agents - 1)]
    result = play_game(layout, seats, rules=RulesConfig(horizon=40), seed=0)
    assert len(result.history.actions) == 40


def _greedy_row(meta: dict) -> tuple[int, float, int]:
    """(seat, mean score, episodes) of the card's row with the greedy partner at its first seat."""
    evaluation = meta["evaluation"]
    if "partners" in evaluation:  # training.algorithms.export's cards
        row = evaluation["partners"]["greedy"][0]
        return row["seat"], row["score_mean"], evaluation["episodes"]
    return 0, evaluation["greedy, seat 0"]["score_mean"], 5  # training.algorithms.bc's cards (5 episodes a row)


@pytest.mark.parametrize("policy", POLICIES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_policy_replays_the_score_its_card_states(policy):
    """The card's seeded evaluation games, played again today, give its score exactly (with the greedy partner)."""
    meta = json.loads((policy / "meta.json").read_text())
    layout = get_layout(meta["layout"])
    seat, score, episodes = _greedy_row(meta)
    seats = ["greedy"] * layout.n_agents
    seats[seat] = str(policy)
    assert evaluate(meta["layout"], seats, episodes).score_mean == pytest.approx(score, abs=1e-9)
