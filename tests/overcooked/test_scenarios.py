"""Scripted scenarios on tiny layouts with exact expected states."""

import numpy as np
import pytest

from overcooked.dynamics import step
from overcooked.enums import Action, Interaction, Item
from overcooked.layouts import parse_layout
from overcooked.rewards import compute_rewards
from overcooked.rules import RulesConfig
from overcooked.snapshot import from_snapshot, to_snapshot
from overcooked.state import reset

N, S, E, W, STAY, I = (int(a) for a in Action)  # noqa: E741
RULES = RulesConfig()
TINY = parse_layout(["XXPXX", "O1 2O", "XDXSX"], name="tiny")


def play(layout, actions, state=None, rules=RULES):
    state = state if state is not None else reset(layout, 1)
    log = []
    for joint in actions:
        state, events = step(layout, state, np.array([joint]), rules)
        log.append((events, compute_rewards(events, rules)))
    return state, log


def test_agent_zero_pots_an_onion():
    state, log = play(TINY, [[W, STAY], [I, STAY], [E, STAY], [N, STAY], [I, STAY]])
    assert state.pot_onions.tolist() == [[1]]
    assert state.held.tolist() == [[Item.NOTHING, Item.NOTHING]]
    assert log[1][0].onion_from_dispenser.tolist() == [[True, False]]
    assert log[4][0].onion_potted.tolist() == [[True, False]]
    assert log[4][1].shaped.tolist() == [[3, 0]]


def test_pot_cooks_by_itself_and_is_ready_twenty_steps_after_the_third_onion():
    snap = to_snapshot(TINY, reset(TINY, 1), RULES)
    snap["players"][0].update(pos=[2, 1], orient=0, held={"name": "onion"})
    snap["players"][1].update(pos=[3, 1], orient=0)
    snap["pots"][0].update(num_onions=2, status="idle")
    state = from_snapshot(TINY, snap, RULES)
    state, log = play(TINY, [[I, STAY]], state)
    assert state.pot_tick.tolist() == [[1]]  # started and ticked once in the potting step
    state, _ = play(TINY, [[STAY, STAY]] * 18, state)
    assert to_snapshot(TINY, state, RULES)["pots"][0]["status"] == "cooking"
    state, _ = play(TINY, [[STAY, STAY]], state)
    pot = to_snapshot(TINY, state, RULES)["pots"][0]
    assert (pot["status"], pot["cooking_tick"], pot["cook_time_remaining"]) == ("ready", 20, 0)
    assert int(state.t[0]) == 20


def test_soup_pickup_and_delivery_are_rewarded_to_the_actor():
    snap = to_snapshot(TINY, reset(TINY, 1), RULES)
    snap["players"][0].update(pos=[2, 1], orient=0, held={"name": "dish"})
    snap["players"][1].update(pos=[3, 1], orient=0)
    snap["pots"][0].update(num_onions=3, cooking_tick=20, status="ready", cook_time_remaining=0, is_ready=True)
    state, log = play(TINY, [[I, STAY]], from_snapshot(TINY, snap, RULES))
    assert log[0][1].shaped.tolist() == [[5, 0]] and state.held[0, 0] == Item.SOUP
    assert state.pot_onions.tolist() == [[0]] and state.pot_tick.tolist() == [[-1]]


def test_delivery_gives_sparse_reward():
    snap = to_snapshot(TINY, reset(TINY, 1), RULES)
    snap["players"][1].update(pos=[3, 1], orient=1, held={"name": "soup", "ingredients": ["onion"] * 3,
                                                          "cooking_tick": 20, "is_ready": True})
    state, log = play(TINY, [[STAY, I]], from_snapshot(TINY, snap, RULES))
    assert log[0][1].sparse.tolist() == [[0, 20]] and log[0][1].shaped.tolist() == [[0, 0]]
    assert log[0][0].soup_delivered.tolist() == [[False, True]]
    assert state.held.tolist() == [[0, 0]]


HANDOFF = parse_layout(["XPXXXX", "O1X2 S", "XDXXXX"], name="handoff")


def _facing_counter(held0, held1, on_counter=None):
    snap = to_snapshot(HANDOFF, reset(HANDOFF, 1), RULES)
    snap["players"][0].update(orient=2, held=held0)  # (1,1) faces east: the counter (2,1)
    snap["players"][1].update(orient=3, held=held1)  # (3,1) faces west: the same counter
    if on_counter:
        snap["counter_objects"] = [{"pos": [2, 1], **on_counter}]
    return from_snapshot(HANDOFF, snap, RULES)


def test_same_step_drop_then_pickup_goes_to_the_higher_seat():
    state, log = play(HANDOFF, [[I, I]], _facing_counter({"name": "onion"}, None))
    assert state.held.tolist() == [[Item.NOTHING, Item.ONION]] and not state.counter.any()
    assert log[0][0].interaction.tolist() == [[Interaction.ONION_TO_COUNTER, Interaction.ONION_FROM_COUNTER]]


def test_same_step_pickup_by_seat_zero_sees_an_empty_counter():
    state, log = play(HANDOFF, [[I, I]], _facing_counter(None, {"name": "dish"}))
    assert state.held.tolist() == [[Item.NOTHING, Item.NOTHING]]
    assert state.counter[0, 1 * 6 + 2] == Item.DISH
    assert log[0][0].noop_interact.tolist() == [[True, False]]


def test_two_agents_race_for_the_last_onion_slot():
    layout = parse_layout(["XDXXX", "X1P2X", "XOXSX", "XXXXX"], name="race")
    snap = to_snapshot(layout, reset(layout, 1), RULES)
    snap["players"][0].update(orient=2, held={"name": "onion"})
    snap["players"][1].update(orient=3, held={"name": "onion"})
    snap["pots"][0].update(num_onions=2, status="idle")
    state, log = play(layout, [[I, I]], from_snapshot(layout, snap, RULES))
    assert state.held.tolist() == [[Item.NOTHING, Item.ONION]]
    assert log[0][1].shaped.tolist() == [[3, 0]] and state.pot_tick.tolist() == [[1]]


ROOM = parse_layout(["XXXPXX", "O1  2X", "X3  4S", "XXXDXX"], name="room")


@pytest.mark.parametrize(
    ("actions", "expected"),
    [
        ([E, W, STAY, STAY], [[2, 1], [3, 1], [1, 2], [4, 2]]),
        ([E, STAY, STAY, STAY], [[2, 1], [4, 1], [1, 2], [4, 2]]),
        ([S, STAY, STAY, STAY], [[1, 1], [4, 1], [1, 2], [4, 2]]),  # into a standing agent: revert
        ([N, STAY, STAY, STAY], [[1, 1], [4, 1], [1, 2], [4, 2]]),  # wall bump: turn only
    ],
)
def test_moves_and_bumps(actions, expected):
    state, log = play(ROOM, [actions])
    assert state.pos(ROOM.width).tolist() == [expected]


def test_any_collision_reverts_every_agent():
    state, _ = play(ROOM, [[E, STAY, STAY, STAY]])  # seat 0 to (2,1)
    # seat 0 east into (3,1) while seat 1 west into (3,1): same cell; seat 2 east is legal but reverted too.
    state, log = play(ROOM, [[E, W, E, STAY]], state)
    assert state.pos(ROOM.width).tolist() == [[[2, 1], [4, 1], [1, 2], [4, 2]]]
    assert state.facing.tolist() == [[E, W, E, 0]]  # orientations still turn
    assert log[0][0].move_blocked.tolist() == [[True, True, True, False]]


def test_swap_is_a_collision_and_following_is_not():
    layout = parse_layout(["XXXXXX", "O12  X", "XPXDSX", "XXXXXX"], name="line")
    state, _ = play(layout, [[E, W]])
    assert state.pos(layout.width).tolist() == [[[1, 1], [2, 1]]]
    state, _ = play(layout, [[E, E]], state)
    assert state.pos(layout.width).tolist() == [[[2, 1], [3, 1]]]


def test_four_cycle_rotation_succeeds():
    layout = parse_layout(["XXXXX", "O12XX", "P43SX", "XDXXX"], name="cycle")
    state, log = play(layout, [[E, S, W, N]])
    assert state.pos(layout.width).tolist() == [[[2, 1], [2, 2], [1, 2], [1, 1]]]


def test_invalid_actions_are_refused():
    with pytest.raises(ValueError, match="0..5"):
        step(TINY, reset(TINY, 1), np.array([[6, 0]]), RULES)
    with pytest.raises(ValueError, match="shape"):
        step(TINY, reset(TINY, 2), np.array([[0, 0]]), RULES)


def test_useful_dish_pickup_is_rewarded_only_when_configured():
    rules = RulesConfig(dish_pickup_reward=3)
    snap = to_snapshot(TINY, reset(TINY, 1), rules)
    snap["players"][0].update(orient=1)  # (1,1) faces the dish dispenser (1,2)
    snap["pots"][0].update(num_onions=1, status="idle")
    state, log = play(TINY, [[I, STAY]], from_snapshot(TINY, snap, rules), rules)
    assert log[0][1].shaped.tolist() == [[3, 0]] and log[0][0].useful_dish_pickup.tolist() == [[True, False]]
    snap["pots"][0].update(num_onions=0, status="empty")  # no pot in use: not useful
    state, log = play(TINY, [[I, STAY]], from_snapshot(TINY, snap, rules), rules)
    assert log[0][1].shaped.tolist() == [[0, 0]] and state.held[0, 0] == Item.DISH
