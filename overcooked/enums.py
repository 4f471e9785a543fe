"""Categorical values stored in engine arrays.

Every categorical number in a `State` is one of these `IntEnum`s; characters appear only in layout
parsing. Index orders match overcooked-ai (`Action.INDEX_TO_ACTION`, `Direction.INDEX_TO_DIRECTION`).
"""

from enum import IntEnum

import numpy as np


class Action(IntEnum):
    """A seat's action in one step, in overcooked-ai's index order."""

    NORTH = 0
    SOUTH = 1
    EAST = 2
    WEST = 3
    STAY = 4
    INTERACT = 5


class Direction(IntEnum):
    """Facing of an agent; the first four actions turn the agent to the same index."""

    NORTH = 0
    SOUTH = 1
    EAST = 2
    WEST = 3


class Tile(IntEnum):
    """Terrain of one grid cell. FLOOR is 0 so that "no interaction" can reuse it."""

    FLOOR = 0
    COUNTER = 1
    ONION_DISPENSER = 2
    DISH_DISPENSER = 3
    POT = 4
    SERVING = 5


class Item(IntEnum):
    """What an agent holds or a counter carries. A SOUP outside a pot is always a ready 3-onion soup."""

    NOTHING = 0
    ONION = 1
    DISH = 2
    SOUP = 3


class Interaction(IntEnum):
    """Outcome of one agent's INTERACT (or of any other action: NONE), one per agent per step."""

    NONE = 0
    NOOP = 1
    ONION_FROM_DISPENSER = 2
    DISH_FROM_DISPENSER = 3
    ONION_FROM_COUNTER = 4
    DISH_FROM_COUNTER = 5
    SOUP_FROM_COUNTER = 6
    ONION_TO_COUNTER = 7
    DISH_TO_COUNTER = 8
    SOUP_TO_COUNTER = 9
    ONION_POTTED = 10
    SOUP_FROM_POT = 11
    SOUP_DELIVERED = 12


# (dx, dy) for each Direction; NORTH is y - 1 (rows grow downwards), as in overcooked-ai.
DIRECTION_VECTORS = np.array([[0, -1], [0, 1], [1, 0], [-1, 0]], dtype=np.int64)

ITEM_NAMES = {Item.ONION: "onion", Item.DISH: "dish", Item.SOUP: "soup"}
