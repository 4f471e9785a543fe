"""Teamwork measures: counted where they happen, the same in a batch as one game at a time, and what they mean."""

from __future__ import annotations

import numpy as np
import pytest

from agents.match import play_game, play_games
from agents.specs import load_agent
from overcooked.dynamics import step
from overcooked.enums import Action, Interaction
from overcooked.layouts import get_layout
from overcooked.measures import Tracker, replay, seat_rows
from overcooked.rules import RulesConfig
from overcooked.state import reset, stack
from tests.training.test_diagnose import Idle, Script

RULES = RulesConfig()
TAKES = {Interaction.ONION_FROM_COUNTER, Interaction.DISH_FROM_COUNTER, Interaction.SOUP_FROM_COUNTER}
PUTS = {Interaction.ONION_TO_COUNTER, Interaction.DISH_TO_COUNTER, Interaction.SOUP_TO_COUNTER}


def oracle(layout, actions):
    """Hand-offs, their waits and idle steps by a plain replay: one dict of (owner, step) per counter cell."""
    state, owner = reset(layout, 1), {}
    a = layout.n_agents
    hand_offs, waits, idle = np.zeros((a, a), dtype=int), [], np.zeros(a, dtype=int)
    for t, joint in enumerate(actions):
        after, events = step(layout, state, np.array([joint]), RULES)
        for seat, code in enumerate(events.interaction[0].tolist()):
            cell = int(state.cell[0, seat]) + int(layout.move_offset[int(state.facing[0, seat])])
            if code in TAKES:
                giver = owner.pop(cell, None)
                if giver is not None and giver[0] != seat:
                    hand_offs[giver[0], seat] += 1
                    waits.append(t - giver[1])
            elif code in PUTS:
                owner[cell] = (seat, t)
            moved = int(after.cell[0, seat]) != int(state.cell[0, seat]) or \
                int(after.facing[0, seat]) != int(state.facing[0, seat])
            idle[seat] += not moved and code < Interaction.ONION_FROM_DISPENSER
        state = after
    return hand_offs, (np.mean(waits) if waits else np.nan), idle / len(actions)


@pytest.mark.parametrize("layout_name", ["forced_coordination", "forced_coordination_3", "pipeline_3"])
def test_hand_offs_waits_and_idle_match_a_plain_replay_of_greedy_cooks(layout_name):
    layout = get_layout(layout_name)
    result = play_game(layout, [load_agent("greedy") for _ in range(layout.n_agents)], rules=RULES, seed=3)
    ours = replay(layout, result.history.actions)
    hand_offs, wait, idle = oracle(layout, result.history.actions)
    assert ours["hand_offs"][0].tolist() == hand_offs.tolist() and hand_offs.sum() > 10
    assert ours["hand_off_wait"][0] == pytest.approx(wait)
    assert ours["idle"][0] == pytest.approx(idle)
    assert ours["served"][0].sum() == result.deliveries and ours["steps"][0] == len(result.history.actions)
    rows = seat_rows(ours)
    assert sum(r["share"] for r in rows) == pytest.approx(1.0)
    assert sum(r["hand_offs_given"] for r in rows) == sum(r["hand_offs_received"] for r in rows) == hand_offs.sum()


def test_a_batch_counts_each_game_as_if_it_were_alone():
    layout = get_layout("forced_coordination")
    lineups = [[load_agent("greedy"), load_agent(spec)] for spec in ("greedy", "random", "persona:neurotic")]
    results = play_games(layout, lineups, rules=RULES, seeds=[1, 2, 3])
    state = stack([reset(layout, 1)] * 3)
    tracker = Tracker(layout, 3)
    for k in range(RULES.horizon):
        joint = np.array([r.history.actions[k] for r in results])
        after, events = step(layout, state, joint, RULES)
        tracker.step(state, after, events)
        state = after
    batched = tracker.result()
    for g, result in enumerate(results):
        alone = replay(layout, result.history.actions)
        for name, values in alone.items():
            np.testing.assert_array_equal(batched[name][g], values[0], err_msg=name)


def test_a_bystander_shows_no_share_and_its_partner_no_help():
    """A cook beside a partner that never moves: the cook does the whole chain, the other is idle throughout."""
    layout = get_layout("cramped_room")
    result = play_game(layout, [load_agent("greedy"), Idle()], rules=RULES, seed=0)
    m = replay(layout, result.history.actions)
    assert m["share"][0].tolist() == [1.0, 0.0] and m["idle"][0, 1] == 1.0
    assert m["concurrent"][0] == 0.0 and m["hand_offs"][0].sum() == 0 and np.isnan(m["hand_off_wait"][0])
    assert np.isnan(m["enabled"][0, :, 1]).all()  # the bystander did nothing useful that could have been enabled


def test_taking_back_ones_own_item_is_no_hand_off_and_every_interact_counts_where_it_happens():
    layout = get_layout("cramped_room")
    e, n, i = Action.EAST, Action.NORTH, Action.INTERACT
    result = play_game(layout, [Idle(), Script([e, i, n])], rules=RULES, seed=0)
    m = replay(layout, result.history.actions)
    assert m["hand_offs"][0].sum() == 0 and m["put_down"][0, 1] > 100 and m["onions"][0, 1] > 100
    assert m["enabled"][0, 0, 1] == 0.0
