import json
from pathlib import Path

import numpy as np
import pytest

from overcooked.dynamics import step
from overcooked.layouts import LAYOUTS, parse_layout
from overcooked.observe import (
    encode_global_grid,
    encode_global_vector,
    encode_grid,
    encode_vector,
    global_vector_size,
    grid_channels,
    vector_size,
)
from overcooked.rules import RulesConfig
from overcooked.snapshot import from_snapshot
from overcooked.state import reset

RULES = RulesConfig()
FIXTURE = Path(__file__).parents[1] / "data" / "reference_obs.npz"


def test_lossless_planes_equal_overcooked_ai_on_recorded_states():
    data = np.load(FIXTURE)
    count = int(data["count"])
    assert count > 500
    for i in range(count):
        layout = parse_layout(json.loads(str(data[f"grid_{i}"])), name="fixture")
        state = from_snapshot(layout, json.loads(str(data[f"snapshot_{i}"])), RULES)
        ours = encode_grid(layout, state, RULES)[0]
        np.testing.assert_array_equal(ours, data[f"obs_{i}"], err_msg=f"sample {i}")


@pytest.mark.parametrize("name", sorted(LAYOUTS))
def test_shapes_and_dtypes(name):
    layout = LAYOUTS[name]
    state = reset(layout, 3)
    a = layout.n_agents
    grid = encode_grid(layout, state, RULES)
    assert grid.shape == (3, a, 5 * a + 16, layout.height, layout.width) and grid.dtype == np.uint8
    assert grid_channels(a) == 5 * a + 16
    assert encode_global_grid(layout, state, RULES).shape == (3, 5 * a + 16, layout.height, layout.width)
    vec = encode_vector(layout, state, RULES)
    assert vec.shape == (3, a, vector_size(layout)) and vec.dtype == np.float32
    assert encode_global_vector(layout, state, RULES).shape == (3, global_vector_size(layout))


def test_teammates_appear_in_relative_seat_order():
    layout = LAYOUTS["cramped_room_3"]
    state = reset(layout, 1)
    grid = encode_grid(layout, state, RULES)[0]  # (A, C, H, W)
    pos = state.pos(layout.width)[0]
    for ego in range(3):
        for rank in range(3):
            x, y = pos[(ego + rank) % 3]
            assert grid[ego, rank, y, x] == 1 and grid[ego, rank].sum() == 1
            assert grid[ego, 3 + 4 * rank + 0, y, x] == 1  # everyone starts facing NORTH
    glob = encode_global_grid(layout, state, RULES)[0]
    for seat in range(3):
        x, y = pos[seat]
        assert glob[seat, y, x] == 1


def test_vector_encoding_is_relative_to_the_ego():
    layout = LAYOUTS["forced_coordination"]
    state, _ = step(layout, reset(layout, 1), np.array([[5, 5]]), RULES)
    vec = encode_vector(layout, state, RULES)[0]
    (x0, y0), (x1, y1) = state.pos(layout.width)[0]
    assert np.allclose(vec[0, :2], [x0 / 5, y0 / 5]) and np.allclose(vec[0, 9:11], [(x1 - x0) / 5, (y1 - y0) / 5])
    assert np.allclose(vec[1, 9:11], [(x0 - x1) / 5, (y0 - y1) / 5])
    assert np.isfinite(vec).all()
