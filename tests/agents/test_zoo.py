"""Every shipped policy loads (hashes, shapes, encoder version) and plays through the agent interface."""

import json
from pathlib import Path

import pytest

from agents.match import play_game
from agents.specs import load_agent
from overcooked.layouts import get_layout
from overcooked.rules import RulesConfig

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
