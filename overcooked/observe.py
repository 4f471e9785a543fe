"""Observation encodings, batched: the lossless grid planes, a compact vector, and the critic's global state.

Lossless grid (`encode_grid`): per agent, 5A + 16 uint8 planes in overcooked-ai's channel order
(26 for A = 2), laid out (B, A, C, H, W):

* A position planes: the agent itself first, then teammates in relative seat order (ego+1, ego+2, ...);
* 4A orientation planes, in the same agent order (4 per agent, Direction order N, S, E, W);
* 16 shared planes: pot, counter, onion dispenser, tomato dispenser, dish dispenser, serving cells;
  onions / tomatoes in idle pots; onions / tomatoes in soups (cooking or ready pots, and every soup
  held or on a counter); cook time remaining of cooking and ready pots; soup done (ready pots and every
  soup outside a pot); dishes, onions, tomatoes (loose and held, at their cells); urgency (all ones
  when fewer than 40 steps are left). Tomato planes are always zero here.

The global state (`encode_global_grid`) is the same planes with the 5A agent planes in absolute seat
order, once per game: (B, C, H, W).
"""

from __future__ import annotations

from functools import cache

import numpy as np

from overcooked.enums import Item, Tile
from overcooked.layouts import Layout
from overcooked.rules import RulesConfig
from overcooked.state import State

SHARED_PLANES = (
    "pot_loc", "counter_loc", "onion_disp_loc", "tomato_disp_loc", "dish_disp_loc", "serve_loc",
    "onions_in_pot", "tomatoes_in_pot", "onions_in_soup", "tomatoes_in_soup", "soup_cook_time_remaining",
    "soup_done", "dishes", "onions", "tomatoes", "urgency",
)
_P = {name: i for i, name in enumerate(SHARED_PLANES)}
_URGENCY_STEPS = 40
# What a loose or held item adds to the planes `_ITEM_PLANES` (a soup outside a pot is a done 3-onion soup).
_ITEM_PLANES = np.array([_P["onions_in_soup"], _P["soup_done"], _P["dishes"], _P["onions"]], dtype=np.int64)
_ITEM_VALUES = np.array([[0, 0, 0, 0], [0, 0, 0, 1], [0, 0, 1, 0], [3, 1, 0, 0]], dtype=np.uint8)  # by Item
_POT_PLANES = np.array(
    [_P["onions_in_pot"], _P["onions_in_soup"], _P["soup_cook_time_remaining"], _P["soup_done"]], dtype=np.int64
)


def grid_channels(n_agents: int) -> int:
    """Channels of the lossless encoding for `n_agents` agents: 5A + 16."""
    return 5 * n_agents + len(SHARED_PLANES)


@cache
def _static_planes(layout: Layout) -> np.ndarray:
    """(6, N) uint8 terrain planes."""
    tiles = (Tile.POT, Tile.COUNTER, Tile.ONION_DISPENSER, None, Tile.DISH_DISPENSER, Tile.SERVING)
    flat = layout.terrain.reshape(-1)
    planes = np.stack([flat == tile if tile is not None else np.zeros_like(flat, bool) for tile in tiles])
    return planes.astype(np.uint8)


@cache
def _agent_plane_index(
    batch: int, views: int, n_agents: int, channels: int, cells: int
) -> tuple[np.ndarray, np.ndarray]:
    """Flat base offsets into a (B, E, C, N) array for the position and orientation planes.

    Returns (position base, orientation base), each (B, E, K): view E, agent rank K.
    """
    b = np.arange(batch)[:, None, None]
    e = np.arange(views)[None, :, None]
    k = np.arange(n_agents)[None, None, :]
    row = (b * views + e) * channels
    return (row + k) * cells, (row + n_agents + 4 * k) * cells


@cache
def _ego_order(n_agents: int, egocentric: bool) -> np.ndarray:
    """(E, K) seat of the teammate of rank K for ego E (relative order), or absolute order."""
    if not egocentric:
        return np.broadcast_to(np.arange(n_agents), (n_agents, n_agents))
    return (np.arange(n_agents)[:, None] + np.arange(n_agents)[None, :]) % n_agents


@cache
def _held_index(batch: int, cells: int) -> np.ndarray:
    """(B, 1, 4) flat offsets of the item planes of each game in a (B, 16, N) array."""
    rows = np.arange(batch)[:, None, None] * (len(SHARED_PLANES) * cells)
    return rows + _ITEM_PLANES * cells


@cache
def _pot_index(layout: Layout) -> tuple[np.ndarray, np.ndarray]:
    """(4, 1) planes and (1, P) flat cells addressing the pot planes at every pot."""
    pots = layout.pot_pos[:, 1] * layout.width + layout.pot_pos[:, 0]
    return _POT_PLANES[:, None], pots[None, :]


def shared_planes(layout: Layout, state: State, rules: RulesConfig) -> np.ndarray:
    """(B, 16, N) uint8: the planes every agent sees identically.

    Planes that are all zero in every game of the batch are skipped, which matters for one game.
    """
    b, n = state.batch_size, layout.height * layout.width
    out = np.zeros((b, len(SHARED_PLANES), n), dtype=np.uint8)
    out[:, :6] = _static_planes(layout)
    counter = state.counter
    if counter.any():  # comparisons, not a table gather: the gather is ~10x slower at large B
        out[:, _P["onions"]] = counter == Item.ONION
        out[:, _P["dishes"]] = counter == Item.DISH
        soup = counter == Item.SOUP
        out[:, _P["soup_done"]] = soup
        np.multiply(soup, 3, out=out[:, _P["onions_in_soup"]], casting="unsafe")
    if state.held.any():  # held items sit on their holders' floor cells, where no loose item can be
        out.reshape(-1)[_held_index(b, n) + state.cell[:, :, None]] = _ITEM_VALUES[state.held]
    onions, tick = state.pot_onions, state.pot_tick
    if onions.any():
        busy = tick >= 0
        values = np.stack([onions * ~busy, onions * busy, (rules.cook_time - tick) * busy, tick >= rules.cook_time], 1)
        out[(slice(None), *_pot_index(layout))] = values
    urgent = rules.horizon - state.t < _URGENCY_STEPS
    if urgent.any():
        out[:, _P["urgency"]] = urgent[:, None]
    return out


def _encode(layout: Layout, state: State, rules: RulesConfig, egocentric: bool) -> np.ndarray:
    b, a = state.cell.shape
    n, c = layout.height * layout.width, grid_channels(a)
    views = a if egocentric else 1
    obs = np.empty((b, views, c, n), dtype=np.uint8)
    obs[:, :, : 5 * a] = 0  # the shared planes below overwrite the rest: no full memset
    obs[:, :, 5 * a:] = shared_planes(layout, state, rules)[:, None]
    order = _ego_order(a, egocentric)[:views]  # (E, K)
    pos_base, orient_base = _agent_plane_index(b, views, a, c, n)
    cells = state.cell[:, order]  # (B, E, K)
    flat = obs.reshape(-1)
    flat[pos_base + cells] = 1
    flat[orient_base + state.facing[:, order] * n + cells] = 1
    return obs.reshape(b, views, c, layout.height, layout.width)


def encode_grid(layout: Layout, state: State, rules: RulesConfig) -> np.ndarray:
    """(B, A, 5A+16, H, W) uint8 lossless planes, each agent's own view (ego first)."""
    return _encode(layout, state, rules, egocentric=True)


def encode_global_grid(layout: Layout, state: State, rules: RulesConfig) -> np.ndarray:
    """(B, 5A+16, H, W) uint8 planes with agents in absolute seat order: the centralized critic's input."""
    return _encode(layout, state, rules, egocentric=False)[:, 0]


_STATIONS = (Tile.ONION_DISPENSER, Tile.DISH_DISPENSER, Tile.POT, Tile.SERVING)
_EYE4 = np.eye(4, dtype=np.float32)
_HELD3 = np.eye(4, dtype=np.float32)[:, 1:]  # one-hot over ONION, DISH, SOUP; NOTHING is all zero


@cache
def station_distances(layout: Layout) -> np.ndarray:
    """(N, 4) float32 shortest walking distance from each cell to a cell facing each station kind.

    Kinds in `_STATIONS` order (onion dispenser, dish dispenser, pot, serving); divided by the number of
    cells so values lie in [0, 1); 1.0 where the kind cannot be reached. Agents are not obstacles.
    """
    w, n = layout.width, layout.height * layout.width
    floor, terrain = layout.is_floor, layout.terrain_flat
    steps = (-w, w, 1, -1)
    out = np.ones((n, len(_STATIONS)), dtype=np.float32)
    for k, kind in enumerate(_STATIONS):
        frontier = [c for c in range(n) if floor[c] and any(terrain[c + d] == kind for d in steps)]
        dist = {c: 0 for c in frontier}
        while frontier:
            nxt = []
            for c in frontier:
                for d in steps:
                    if floor[c + d] and c + d not in dist:
                        dist[c + d] = dist[c] + 1
                        nxt.append(c + d)
            frontier = nxt
        for c, value in dist.items():
            out[c, k] = value / n
    out.setflags(write=False)
    return out


@cache
def _counter_cells(layout: Layout) -> np.ndarray:
    """(K,) flat cells of the counters next to some floor cell (the only ones an item can reach)."""
    w, floor = layout.width, layout.is_floor
    cells = [
        c for c in np.flatnonzero(layout.terrain_flat == Tile.COUNTER)
        if any(0 <= c + d < len(floor) and floor[c + d] for d in (-w, w, 1, -1))
    ]
    return np.array(cells, dtype=np.int64)


VECTOR_ENCODER_VERSION = 1
"""Bumped whenever `encode_vector`'s features change, so stored policies can refuse a mismatch."""


def vector_size(layout: Layout) -> int:
    """Length F of `encode_vector`'s per-agent feature vector."""
    return 9 * layout.n_agents + 5 * layout.n_pots + 3 * len(_counter_cells(layout)) + 4 + 2


def encode_vector(layout: Layout, state: State, rules: RulesConfig) -> np.ndarray:
    """(B, A, F) float32 compact per-agent features for fast MLPs, ego first. F = `vector_size(layout)`.

    Features, in order:
    * ego: x / W, y / H, facing one-hot (4), held one-hot over onion, dish, soup (3);
    * each teammate in relative seat order: (x, y) minus the ego's, divided by (W, H); facing (4); held (3);
    * each pot (layout order): (x, y) minus the ego's over (W, H); onions / 3; cooking progress
      tick / cook_time (0 when idle); ready flag;
    * each reachable counter (row-major): the item on it, one-hot over onion, dish, soup (3);
    * walking distance from the ego's cell to the nearest onion dispenser, dish dispenser, pot and
      serving cell (`station_distances`);
    * time: t / horizon, and the urgency flag (fewer than 40 steps left).
    """
    b, a = state.cell.shape
    w, h = layout.width, layout.height
    scale = np.array([w, h], dtype=np.float32)
    pos = state.pos(w).astype(np.float32)  # (B, A, 2)
    order = _ego_order(a, True)
    agents = np.concatenate([pos, _EYE4[state.facing], _HELD3[state.held]], axis=-1)[:, order]  # (B, E, K, 9)
    agents[:, :, 1:, :2] -= pos[:, :, None]
    agents[:, :, :, :2] /= scale
    pot_xy = (layout.pot_pos[None, None].astype(np.float32) - pos[:, :, None]) / scale  # (B, E, P, 2)
    ready = state.pot_tick >= rules.cook_time
    pot_state = np.stack(
        [state.pot_onions / 3.0, np.maximum(state.pot_tick, 0) / rules.cook_time, ready], axis=-1
    ).astype(np.float32)  # (B, P, 3)
    pots = np.concatenate([pot_xy, np.broadcast_to(pot_state[:, None], (b, a) + pot_state.shape[1:])], axis=-1)
    counters = _HELD3[state.counter[:, _counter_cells(layout)]].reshape(b, 1, -1)
    time = np.stack([state.t / rules.horizon, rules.horizon - state.t < _URGENCY_STEPS], axis=-1).astype(np.float32)
    parts = [
        agents.reshape(b, a, -1),
        pots.reshape(b, a, -1),
        np.broadcast_to(counters, (b, a, counters.shape[-1])),
        station_distances(layout)[state.cell],
        np.broadcast_to(time[:, None], (b, a, 2)),
    ]
    return np.concatenate(parts, axis=-1)


def global_vector_size(layout: Layout) -> int:
    """Length of `encode_global_vector`."""
    return 9 * layout.n_agents + 3 * layout.n_pots + 3 * len(_counter_cells(layout)) + 2


def encode_global_vector(layout: Layout, state: State, rules: RulesConfig) -> np.ndarray:
    """(B, G) float32 compact global state for a centralized critic, agents in absolute seat order.

    Per seat: x / W, y / H, facing (4), held (3); per pot: onions / 3, progress, ready; per reachable
    counter: item one-hot (3); time: t / horizon and the urgency flag.
    """
    b = state.batch_size
    scale = np.array([layout.width, layout.height], dtype=np.float32)
    agents = np.concatenate([state.pos(layout.width) / scale, _EYE4[state.facing], _HELD3[state.held]], axis=-1)
    ready = state.pot_tick >= rules.cook_time
    pots = np.stack([state.pot_onions / 3.0, np.maximum(state.pot_tick, 0) / rules.cook_time, ready], axis=-1)
    counters = _HELD3[state.counter[:, _counter_cells(layout)]]
    time = np.stack([state.t / rules.horizon, rules.horizon - state.t < _URGENCY_STEPS], axis=-1)
    parts = [agents.reshape(b, -1), pots.reshape(b, -1), counters.reshape(b, -1), time]
    return np.concatenate(parts, axis=-1).astype(np.float32)
