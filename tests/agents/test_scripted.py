import json

import pytest

from agents.match import play_game
from agents.policy import Agent, History
from agents.scripted import GreedyAgent, RandomAgent
from agents.specs import AgentSpecError, load_agent
from overcooked.enums import Action
from overcooked.layouts import LAYOUTS, parse_layout
from overcooked.rules import RulesConfig


@pytest.mark.parametrize("name", sorted(LAYOUTS))
def test_every_shipped_layout_is_solvable_by_the_greedy_team(name):
    layout = LAYOUTS[name]
    result = play_game(layout, [GreedyAgent() for _ in range(layout.n_agents)], seed=0)
    assert result.deliveries > 0 and result.score > 0
    assert result.score == sum(result.sparse_by_seat) + sum(result.shaped_by_seat)
    assert len(result.history.snapshots) == 401 and len(result.history.actions) == 400


def test_greedy_plays_unseen_layouts_at_any_seat():
    layout = parse_layout(["XXSPDXX", "X  1  X", "X  X  X", "O3   4O", "X  X  X", "X  2  X", "XXDPSXX"],
                          name="multiplayer_schelling")
    result = play_game(layout, [GreedyAgent() for _ in range(4)], rules=RulesConfig(horizon=200), seed=1)
    assert result.deliveries > 0


def test_greedy_and_random_are_deterministic_given_the_seed():
    layout = LAYOUTS["cramped_room"]
    a = play_game(layout, [GreedyAgent(), RandomAgent()], seed=4)
    b = play_game(layout, [GreedyAgent(), RandomAgent()], seed=4)
    assert a.history.actions == b.history.actions


class EchoAgent:
    """A bring-your-own agent used by the spec test."""

    def reset(self, *, layout, seat, n_agents, seed, rules):
        self.seat = seat

    def act(self, history: History) -> int:
        return 4


def test_specs_load_scripted_and_custom_agents():
    assert isinstance(load_agent("greedy"), GreedyAgent)
    assert isinstance(load_agent("random"), RandomAgent)
    agent = load_agent("tests.agents.test_scripted:EchoAgent")
    assert isinstance(agent, Agent)


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("grееdy", "unknown agent spec"),
        ("", "non-empty"),
        ("no_such_module_xyz:Agent", "cannot import module"),
        ("tests.agents.test_scripted:Missing", "has no attribute 'Missing'"),
        ("tests.agents.test_scripted:History", "no reset"),
    ],
)
def test_bad_specs_fail_with_the_spec_named(spec, message):
    with pytest.raises(AgentSpecError, match=message):
        load_agent(spec)


def test_policy_directories_need_meta_and_a_known_method(tmp_path):
    with pytest.raises(AgentSpecError, match="no meta.json"):
        load_agent(str(tmp_path))
    (tmp_path / "meta.json").write_text("{broken")
    with pytest.raises(AgentSpecError, match="not valid JSON"):
        load_agent(str(tmp_path))
    (tmp_path / "meta.json").write_text(json.dumps({"method": "alien"}))
    with pytest.raises(AgentSpecError, match="no loader for policy method 'alien'"):
        load_agent(str(tmp_path))


def test_a_loose_dish_is_taken_when_the_teammate_holding_one_cannot_reach_a_pot():
    """Forced coordination: seat 1 (no pot on its side) holds a dish, another lies on the middle counter, a soup is
    ready. Seat 0 must fetch the loose dish: the one its teammate holds can reach the pot only by a hand-off. (The
    planner once counted that dish as on its way, and seat 0 waited beside the counter for the rest of the game.)"""
    layout = LAYOUTS["forced_coordination"]
    ready = {"status": "ready", "num_onions": 3, "num_tomatoes": 0, "cooking_tick": 20, "cook_time_remaining": 0,
             "is_ready": True}
    idle = {"status": "idle", "num_onions": 2, "num_tomatoes": 0, "cooking_tick": -1, "cook_time_remaining": None,
            "is_ready": False}
    snapshot = {"timestep": 140, "counter_objects": [{"pos": [2, 2], "name": "dish"}],
                "pots": [{"pos": [3, 0], **idle}, {"pos": [4, 1], **ready}],
                "players": [{"pos": [3, 2], "orient": 3, "held": None},  # facing the dish on (2, 2)
                            {"pos": [1, 3], "orient": 3, "held": {"name": "dish"}}]}
    cook = GreedyAgent()
    cook.reset(layout=layout, seat=0, n_agents=2, seed=0, rules=RulesConfig())
    assert cook.act(History(snapshots=[snapshot])) == Action.INTERACT
