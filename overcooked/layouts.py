"""Layouts: the text-grid format of overcooked-ai, parsed into static arrays, and the shipped kitchens.

A grid is a list of equal-length rows over the characters of overcooked-ai's format:
`X` counter, `O` onion dispenser, `D` dish dispenser, `P` pot, `S` serving location, ` ` floor, and the
digits `1`..`9` for the start cells of seats 0..8 (they become floor). `T` (tomatoes) is refused: tomato
soups are out of scope for this project.

Examples:
    >>> layout = parse_layout(["XXPXX", "O1 2O", "XDXSX"], name="tiny")
    >>> layout.n_agents, layout.width, layout.height
    (2, 5, 3)
"""

from __future__ import annotations

import ast
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from overcooked.enums import Tile

_CHAR_TILE = {
    " ": Tile.FLOOR,
    "X": Tile.COUNTER,
    "O": Tile.ONION_DISPENSER,
    "D": Tile.DISH_DISPENSER,
    "P": Tile.POT,
    "S": Tile.SERVING,
}
_TILE_CHAR = {tile: char for char, tile in _CHAR_TILE.items()}
_REQUIRED = {"P": "pot", "S": "serving location", "O": "onion dispenser", "D": "dish dispenser"}


class LayoutError(ValueError):
    """A grid or layout file that cannot be played; the message names the row and column."""


@dataclass(frozen=True, eq=False)
class Layout:
    """A kitchen: terrain and start cells as static arrays. H = rows, W = columns, A = agents, P = pots."""

    name: str
    grid: tuple[str, ...]
    """The rows as written, start digits included."""
    terrain: np.ndarray
    """(H, W) int8 Tile."""
    start_pos: np.ndarray
    """(A, 2) int64 (x, y) start cell of each seat."""
    description: str = ""
    pot_pos: np.ndarray = field(init=False)
    """(P, 2) int64 (x, y) of each pot, row-major (y, then x) as in the reference traces."""
    cell_pot: np.ndarray = field(init=False)
    """(H*W,) int64 pot index of each flat cell, 0 where the cell is not a pot (gated by the tile)."""
    is_floor: np.ndarray = field(init=False)
    """(H*W,) bool."""
    terrain_flat: np.ndarray = field(init=False)
    """(H*W,) int64 Tile of each flat cell."""
    move_offset: np.ndarray = field(init=False)
    """(6,) int64 flat-cell offset of each Action (0 for STAY and INTERACT)."""

    def __post_init__(self) -> None:
        ys, xs = np.nonzero(self.terrain == Tile.POT)  # row-major order
        object.__setattr__(self, "pot_pos", np.stack([xs, ys], axis=1).astype(np.int64))
        cell_pot = np.zeros(self.height * self.width, dtype=np.int64)
        cell_pot[ys * self.width + xs] = np.arange(len(xs))
        object.__setattr__(self, "cell_pot", cell_pot)
        object.__setattr__(self, "is_floor", (self.terrain == Tile.FLOOR).reshape(-1))
        object.__setattr__(self, "terrain_flat", self.terrain.reshape(-1).astype(np.int64))
        w = self.width
        object.__setattr__(self, "move_offset", np.array([-w, w, 1, -1, 0, 0], dtype=np.int64))
        arrays = (self.terrain, self.start_pos, self.pot_pos, self.cell_pot, self.is_floor, self.terrain_flat)
        for array in (*arrays, self.move_offset):
            array.setflags(write=False)

    @property
    def height(self) -> int:
        return int(self.terrain.shape[0])

    @property
    def width(self) -> int:
        return int(self.terrain.shape[1])

    @property
    def n_agents(self) -> int:
        return int(self.start_pos.shape[0])

    @property
    def n_pots(self) -> int:
        return int(self.pot_pos.shape[0])

    @property
    def start_cell(self) -> np.ndarray:
        """(A,) int64 flat cell index (y * W + x) of each seat's start."""
        return self.start_pos[:, 1] * self.width + self.start_pos[:, 0]

    def terrain_rows(self) -> list[str]:
        """The grid with start digits replaced by floor, as in the traces' `terrain`."""
        return ["".join(_TILE_CHAR[Tile(v)] for v in row) for row in self.terrain]


def parse_layout(grid: str | list[str] | tuple[str, ...], *, name: str, description: str = "") -> Layout:
    """Parse a text grid (rows, or one string of newline-separated rows) into a validated `Layout`.

    Rows are stripped of surrounding whitespace (as overcooked-ai does) only when given as one string;
    given as a list they are taken verbatim. Raises `LayoutError` naming the row and column of a problem.
    """
    if isinstance(grid, str):
        rows = [row.strip() for row in grid.strip("\n").split("\n")]
        rows = [row for row in rows if row]
    else:
        rows = list(grid)
    where = f"layout {name!r}"
    if not rows:
        raise LayoutError(f"{where}: the grid is empty")
    width = len(rows[0])
    for y, row in enumerate(rows):
        if len(row) != width:
            raise LayoutError(f"{where}: row {y} has {len(row)} columns, row 0 has {width}")
    terrain = np.zeros((len(rows), width), dtype=np.int8)
    starts: dict[int, tuple[int, int]] = {}
    for y, row in enumerate(rows):
        for x, char in enumerate(row):
            if char.isdigit() and char != "0":
                seat = int(char) - 1
                if seat in starts:
                    raise LayoutError(f"{where}: start digit {char} appears twice (row {y}, column {x})")
                starts[seat] = (x, y)
                continue
            if char == "T":
                raise LayoutError(
                    f"{where}: row {y}, column {x}: 'T' (tomato dispenser) is not supported: "
                    "this engine plays onion-only soups"
                )
            if char not in _CHAR_TILE:
                raise LayoutError(f"{where}: row {y}, column {x}: unknown character {char!r}")
            terrain[y, x] = _CHAR_TILE[char]
    for char, label in _REQUIRED.items():
        if not any(char in row for row in rows):
            raise LayoutError(f"{where}: no {label} ('{char}') in the grid")
    if not starts:
        raise LayoutError(f"{where}: no start cells (digits 1..9)")
    missing = [seat + 1 for seat in range(max(starts) + 1) if seat not in starts]
    if missing:
        raise LayoutError(f"{where}: start digits must be 1..{max(starts) + 1}; missing {missing}")
    height = len(rows)
    for y in range(height):
        for x in range(width):
            on_border = y in (0, height - 1) or x in (0, width - 1)
            if on_border and (terrain[y, x] == Tile.FLOOR):
                raise LayoutError(f"{where}: row {y}, column {x}: the border must not be floor (open border)")
    start_pos = np.array([starts[seat] for seat in range(len(starts))], dtype=np.int64)
    layout = Layout(name=name, grid=tuple(rows), terrain=terrain, start_pos=start_pos, description=description)
    _check_reachable(layout)
    return layout


def floor_regions(layout: Layout) -> np.ndarray:
    """Label connected floor areas: (H, W) int64 region id, -1 on non-floor cells."""
    labels = np.full(layout.terrain.shape, -1, dtype=np.int64)
    region = 0
    for y0, x0 in zip(*np.nonzero(layout.terrain == Tile.FLOOR), strict=True):
        if labels[y0, x0] >= 0:
            continue
        labels[y0, x0] = region
        queue = deque([(int(y0), int(x0))])
        while queue:
            y, x = queue.popleft()
            for dy, dx in ((-1, 0), (1, 0), (0, 1), (0, -1)):
                ny, nx = y + dy, x + dx
                if layout.terrain[ny, nx] == Tile.FLOOR and labels[ny, nx] < 0:
                    labels[ny, nx] = region
                    queue.append((ny, nx))
        region += 1
    return labels


def region_tiles(layout: Layout, labels: np.ndarray, region: int) -> set[tuple[int, int]]:
    """Non-floor cells (x, y) an agent standing in `region` can face and interact with."""
    touched = set()
    for y, x in zip(*np.nonzero(labels == region), strict=True):
        for dy, dx in ((-1, 0), (1, 0), (0, 1), (0, -1)):
            if layout.terrain[y + dy, x + dx] != Tile.FLOOR:
                touched.add((int(x + dx), int(y + dy)))
    return touched


def agent_regions(layout: Layout) -> list[set[tuple[int, int]]]:
    """For each seat, the non-floor cells it can ever interact with from its start region."""
    labels = floor_regions(layout)
    return [region_tiles(layout, labels, int(labels[y, x])) for x, y in layout.start_pos]


def _check_reachable(layout: Layout) -> None:
    """Refuse a start from which the agent can reach no station and hand nothing to anyone."""
    reach = agent_regions(layout)
    for seat, tiles in enumerate(reach):
        stations = [t for t in tiles if layout.terrain[t[1], t[0]] != Tile.COUNTER]
        shared = [t for t in tiles if any(t in other for k, other in enumerate(reach) if k != seat)]
        if not stations and not shared:
            x, y = layout.start_pos[seat]
            raise LayoutError(
                f"layout {layout.name!r}: row {y}, column {x}: start of seat {seat} is unreachable: "
                "from it no dispenser, pot or serving cell and no counter shared with another seat can be reached"
            )
    kinds = {layout.terrain[y, x] for tiles in reach for x, y in tiles}
    for char, label in _REQUIRED.items():
        if _CHAR_TILE[char] not in kinds:
            raise LayoutError(f"layout {layout.name!r}: no seat can reach a {label} ('{char}')")


@dataclass(frozen=True)
class LayoutFile:
    """An overcooked-ai `.layout` file: the grid and the rule parameters it sets."""

    layout: Layout
    params: dict[str, object]
    """Every key besides `grid`, as written (e.g. `cook_time`, `rew_shaping_params`)."""


def load_layout_file(path: str | Path) -> LayoutFile:
    """Read an overcooked-ai `.layout` file (a Python dict literal) without `eval`.

    Uses `ast.literal_eval`, which accepts only literals, so a file cannot run code.
    """
    path = Path(path)
    try:
        data = ast.literal_eval(path.read_text())
    except (ValueError, SyntaxError) as error:
        raise LayoutError(f"{path}: not a dict literal: {error}") from error
    if not isinstance(data, dict) or not isinstance(data.get("grid"), str):
        raise LayoutError(f"{path}: expected a dict with a 'grid' string")
    params = {k: v for k, v in data.items() if k != "grid"}
    return LayoutFile(layout=parse_layout(data["grid"], name=path.stem), params=params)


def _shipped(name: str, description: str, grid: str) -> Layout:
    return parse_layout([row for row in grid.split("\n") if row], name=name, description=description)


_SHIPPED = [
    # 2 agents: overcooked-ai's grids, played with this project's rules.
    ("cramped_room", "two agents share one small room and one pot: avoid getting in each other's way",
     "XXPXX\nO  2O\nX1  X\nXDXSX"),
    ("asymmetric_advantages", "two separate rooms, each near a different station: use your own advantage",
     "XXXXXXXXX\nO XSXOX S\nX   P 1 X\nX2  P   X\nXXXDXDXXX"),
    ("coordination_ring", "a ring around a central counter: agree on a direction of travel",
     "XXXPX\nX 1 P\nD2X X\nO   X\nXOSXX"),
    ("forced_coordination", "onions and dishes on one side, pots and serving on the other: hand over",
     "XXXPX\nO X1P\nO2X X\nD X X\nXXXSX"),
    ("counter_circuit", "a long loop around a counter island (counter_circuit_o_1order): pass over it",
     "XXXPPXXX\nX  2   X\nD XXXX S\nX  1   X\nXXXOOXXX"),
    ("pipeline", "long corridors between onions at the bottom and pots at the top: divide the route",
     "XXXPDPXXX\nX       X\nX XXXXX X\nX X     X\nX XXXXX X\nX  1 2  X\nXXXOSOXXX"),
    # 3 agents: authored for this project.
    ("forced_coordination_3", "onions | pots | dishes and serving in three rooms: every soup needs all three",
     "XXXXPPXXXX\nO 1X  X 3D\nO  X2 X  X\nX  X  X  S\nXXXXXXXXXX"),
    ("pipeline_3", "three stacked corridors: onions pass bottom to middle to the pots at the top",
     "XXXPXPXXX\nX   3   X\nXXXXXXXXX\nD   2   S\nXXXXXXXXX\nX   1   X\nXXXOXOXXX"),
    ("asymmetric_advantages_3", "three rooms between pot columns, each missing a different station",
     "XXXXXXDXXXXXX\nO   P   P   X\nX1  X 2 X  3O\nX   P   P   X\nXXXSXXSXXXXDX"),
    ("cramped_room_3", "three agents in one small room with two pots: traffic is the problem",
     "XXPXPXX\nO  2  O\nX1   3X\nXDXXXSX"),
    ("coordination_ring_3", "a ring around a 2x2 island for three agents: keep the traffic flowing",
     "XXXXPXX\nX  1  P\nD XX  X\nO XX 3X\nX2    X\nXOSXXXX"),
    ("open_room_3", "one open room with stations on every wall: split the work without a forced role",
     "XXXPPXXX\nO      S\nD 1 2 3X\nO      S\nXXXDXXXX"),
    # 4 agents: authored for this project.
    ("forced_coordination_4", "onions | pots | dishes | serving in four rooms: a soup passes every agent",
     "XXXXPPXXXXXXX\nO1 X  X  X  S\nO  X 2X3 X4 S\nXXXXXXXDDXXXX"),
    ("pipeline_4", "four stacked corridors: onions climb through three hand-offs to the pots",
     "XXXPXPXXX\nX   4   X\nXXXXXXXXX\nD   3   S\nXXXXXXXXX\nX   2   X\nXXXXXXXXX\nX   1   X\nXXXOXOXXX"),
    ("asymmetric_advantages_4", "four rooms between pot columns with unequal access to every station",
     "XXXXXXDXXXDXXXXXX\nO   P   P   P   X\nX1  X 2 O 3 X  4O\nX   P   P   P   X\nXXXSXXSXXXSXXXXDX"),
]

LAYOUTS: dict[str, Layout] = {name: _shipped(name, text, grid) for name, text, grid in _SHIPPED}
"""The shipped layouts by name; these names are used by the CLIs, the REST API and study configs."""


class UnknownLayout(KeyError):
    """A layout name that is not shipped; its message lists the known ones.

    A `KeyError` (so `except KeyError` still catches it) that prints as its message, without the quotes
    `str(KeyError(...))` adds, so a CLI's `error: {error}` reads cleanly.
    """

    def __str__(self) -> str:
        return str(self.args[0])


def get_layout(name: str) -> Layout:
    """Return a shipped layout, or raise `UnknownLayout` (a `KeyError`) listing the known names."""
    try:
        return LAYOUTS[name]
    except KeyError:
        raise UnknownLayout(f"unknown layout {name!r}; known: {', '.join(sorted(LAYOUTS))}") from None
