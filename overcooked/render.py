"""Text rendering of one game, for tests and terminals (the browser draws from JSON snapshots)."""

from __future__ import annotations

from overcooked.enums import Item
from overcooked.layouts import Layout
from overcooked.rules import RulesConfig
from overcooked.state import State

_ITEM_CHAR = {Item.ONION: "o", Item.DISH: "d", Item.SOUP: "s"}
_FACING_CHAR = "^v><"


def render_text(layout: Layout, state: State, rules: RulesConfig | None = None, game: int = 0) -> str:
    """Draw the grid: each cell is two characters.

    Agents show as their seat digit and facing arrow (`0^`); a held item follows in a legend line.
    Counter items show as `Xo`/`Xd`/`Xs`; pots as `P` plus onion count or `!` when ready.
    """
    w, cook_time = layout.width, (rules or RulesConfig()).cook_time
    rows = [[char + " " for char in row] for row in layout.terrain_rows()]
    for cell, item in enumerate(state.counter[game]):
        if item:
            rows[cell // w][cell % w] = "X" + _ITEM_CHAR[Item(int(item))]
    for (x, y), onions, tick in zip(layout.pot_pos, state.pot_onions[game], state.pot_tick[game], strict=True):
        rows[y][x] = "P" + ("!" if tick >= cook_time else str(int(onions)))
    legend = []
    agents = zip(state.cell[game], state.facing[game], state.held[game], strict=True)
    for seat, (cell, facing, held) in enumerate(agents):
        rows[cell // w][cell % w] = f"{seat}{_FACING_CHAR[facing]}"
        if held:
            legend.append(f"{seat}:{Item(int(held)).name.lower()}")
    lines = ["".join(row).rstrip() for row in rows]
    lines.append(f"t={int(state.t[game])} " + " ".join(legend))
    return "\n".join(lines)

