"""The prompt check's situations say true things: every good action makes progress in the engine."""

import json

import numpy as np
import pytest

from agents.llm_check import LAYOUT, SITUATIONS, WORDS, Args, main, snapshot
from overcooked.dynamics import step
from overcooked.enums import Action
from overcooked.layouts import get_layout
from overcooked.rules import RulesConfig
from overcooked.snapshot import from_snapshot, to_snapshot

RULES = RulesConfig()


def play(situation, first: str) -> tuple[dict, dict]:
    """From the situation, the seat plays `first`, then after a move the same move twice more (it walks on or
    stays put against a counter) and INTERACT; the other seat stays. The snapshots before and after."""
    layout = get_layout(LAYOUT)
    before = snapshot(situation, RULES)
    state = from_snapshot(layout, before, RULES)
    plan = [first] if first in ("interact", "stay") else [first, first, first, "interact"]
    for word in plan:
        actions = np.full((1, layout.n_agents), int(Action.STAY))
        actions[0, situation.seat] = WORDS.index(word)
        state, _ = step(layout, state, actions, RULES)
    return before, to_snapshot(layout, state, RULES)


def progress(before: dict, after: dict, seat: int) -> bool:
    """The seat's hands changed (it took, potted, filled or served something), a pot took an onion, or a counter
    changed."""
    return (before["players"][seat]["held"] != after["players"][seat]["held"]
            or [p["num_onions"] for p in before["pots"]] != [p["num_onions"] for p in after["pots"]]
            or before["counter_objects"] != after["counter_objects"])


@pytest.mark.parametrize("situation", SITUATIONS, ids=[s.name for s in SITUATIONS])
def test_every_good_action_makes_progress_and_staying_does_not(situation):
    for word in situation.good:
        before, after = play(situation, word)
        assert progress(before, after, situation.seat), (situation.name, word)
    before, after = play(situation, "stay")
    assert not progress(before, after, situation.seat)


def test_the_check_writes_every_agents_answers(tmp_path):
    result = main(Args(agents=("greedy", "random"), out=str(tmp_path / "check")))
    saved = json.loads((tmp_path / "check.json").read_text())
    assert saved["agents"].keys() == {"greedy", "random"}
    greedy = saved["agents"]["greedy"]["summary"]
    assert greedy["situations"] == len(SITUATIONS) and greedy["valid"] == len(SITUATIONS)
    assert greedy["useful"] >= len(SITUATIONS) - 1  # the planner knows the kitchen
    assert result["agents"]["random"]["summary"]["useful"] < greedy["useful"]
    assert "| take an onion | interact |" in (tmp_path / "check.md").read_text()
