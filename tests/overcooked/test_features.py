from pathlib import Path

import numpy as np

from overcooked.dynamics import step
from overcooked.enums import Action
from overcooked.features import collaborative_features, event_labels, phi_size, predictor_features, salient_actions
from overcooked.layouts import LAYOUTS
from overcooked.rules import RulesConfig
from overcooked.snapshot import from_snapshot
from overcooked.state import reset, stack
from overcooked.trace import read_trace

RULES = RulesConfig()
TRACES = sorted((Path(__file__).parents[1] / "data" / "engine-traces").glob("*.jsonl.gz"))


def test_salient_action_look_ahead_agrees_with_effective_interact_events():
    checked = 0
    for path in TRACES:  # 2, 3 and 4 agents, recorded states with items everywhere
        trace = read_trace(path)
        layout, rules = trace.layout, trace.rules
        records = [r for e in trace.episodes[:2] for r in e.steps[::3]]
        # Step records hold post-step states; pair each with the next record's actions via its own t.
        states = stack([from_snapshot(layout, r["state"], rules) for r in records[:-1]])
        actions = np.array([r["actions"] for r in records[1:]])
        salient, collaborative = salient_actions(layout, states, actions, rules)
        _, events = step(layout, states, actions, rules)
        np.testing.assert_array_equal((salient == actions) & collaborative, events.effective_interact)
        checked += int(events.effective_interact.sum())
    assert checked > 100


def test_phi_weights_interacts_above_moves():
    layout = LAYOUTS["cramped_room"]
    state = reset(layout, 1)
    moved, _ = step(layout, state, np.array([[Action.NORTH, Action.STAY]]), RULES)
    turned, _ = step(layout, moved, np.array([[Action.WEST, Action.STAY]]), RULES)  # faces the onion pile
    took, _ = step(layout, turned, np.array([[Action.INTERACT, Action.STAY]]), RULES)
    phi = [collaborative_features(layout, s)[0] for s in (state, moved, turned, took)]
    assert collaborative_features(layout, state).shape == (1, phi_size(layout))
    assert np.linalg.norm(phi[1] - phi[0]) <= 1 / 5 + 1e-6
    assert np.linalg.norm(phi[3] - phi[2]) >= np.sqrt(2) - 1e-6


def test_event_labels_look_ahead_and_mask():
    effective = np.zeros((10, 1, 2), dtype=bool)
    effective[3, 0, 0] = True
    effective[9, 0, 1] = True
    ends = np.zeros((10, 1), dtype=bool)
    ends[5, 0] = True  # steps 0..5 are one episode, 6..9 the next
    labels, mask = event_labels(effective, ends, horizon_k=2)
    assert labels[:, 0, 0].tolist() == [False, True, True, False, False, False, False, False, False, False]
    assert labels[:, 0, 1].tolist() == [False] * 7 + [True, True, False]
    # valid: t+1..t+2 inside the rollout and inside t's episode
    assert mask[:, 0].tolist() == [True, True, True, True, False, False, True, True, False, False]


def test_predictor_features_are_absolute_seat_order():
    layout = LAYOUTS["cramped_room_3"]
    state = reset(layout, 2)
    actions = np.array([[0, 1, 2], [5, 4, 3]])
    feats = predictor_features(layout, state, actions)
    assert feats.shape == (2, 3, 5)
    assert feats[1, :, 4].tolist() == [5, 4, 3]
    assert feats[0, :, :2].tolist() == layout.start_pos.tolist()
