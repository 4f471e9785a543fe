"""Who does what in a team: `python -m training.evaluation.diagnose --layout pipeline [--partner greedy]`.

For each zoo method of the layout, the policy plays every seat with `--partner` in the other seats, and
also its own self-play. The games are replayed through the engine to count, per seat and per episode,
each sub-task of the soup chain (onions taken and potted, dishes taken, soups taken from a pot and
delivered), hand-offs (items put on and taken from counters), INTERACTs that changed nothing, and how
often the seat stood still (did not change cell or facing). A row `partner team` is the all-partner
team for reference. The table says which part of the chain a best response leaves to its partner.

`--policy NAME=DIR` adds any policy directory, e.g. one a `training.evaluation.fair_eval` node evaluated.
`--stalls K` adds a second table: for each policy at each seat, the K situations in which its INTERACTs most
often changed nothing (its cell, the cell it faces and what lies there, what it holds). A best response
that holds a soup and faces a counter where a partner left a dish, step after step, is waiting for a
hand-off its training partners never blocked. `--puts` adds a third: where each seat put items down,
by item and counter cell, which shows a team's hand-off conventions.

`--pool NAME=RUN` adds every team of a self-play pool (`training.algorithms.mappo`'s run directory) as policies
`NAME-team<k>`, each team's own actor at every seat: who in a pool's teams cooks, and who only stands by.

    python -m training.evaluation.diagnose --layout pipeline --partner random --methods \
        --pool sp=RUNS/sp mep=RUNS/mep_pool
"""

from __future__ import annotations

import json
import sys
import tempfile
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tyro

from agents.match import GameResult, play_games
from agents.specs import AgentSpecError, load_agent
from overcooked.dynamics import step
from overcooked.enums import ITEM_NAMES, Interaction, Item, Tile
from overcooked.layouts import Layout, get_layout
from overcooked.measures import replay
from overcooked.rules import RulesConfig
from overcooked.state import State, reset
from training.evaluation.fair_eval import write_policy
from training.evaluation.pages import seeds_text
from training.experiments.methods import paper_methods

COLUMNS = {"onions": "onions", "potted": "potted", "dishes": "dishes", "soups": "soups", "served": "served",
           "put down": "put_down", "picked up": "picked_up", "no-op interacts": "noop_interacts"}
"""Column -> its `overcooked.measures` count (an onion taken from a counter is both an onion and a pick-up)."""


@dataclass(frozen=True)
class DiagnoseConfig:
    """Count each seat's sub-tasks for every zoo method of one layout."""

    layout: str = "pipeline"
    partner: str = "greedy"
    """Agent spec of every other seat."""
    methods: tuple[str, ...] = paper_methods()
    """The zoo policies to diagnose (default the paper's methods, `training.experiments.methods`)."""
    episodes: int = 2
    seed: int = 900
    zoo: str = "agents/zoo"
    pool: tuple[str, ...] = ()
    """NAME=RUN ...: every team of each training.algorithms.mappo run as a policy NAME-team<k> (after --methods)."""
    policy: tuple[str, ...] = ()
    """NAME=DIR ...: any policy directory (with meta.json) as a policy NAME (after --methods)."""
    stalls: int = 0
    """Also list, per policy and seat, the K situations of most INTERACTs that changed nothing."""
    puts: bool = False
    """Also list where each seat put items down: which counter cell for which item."""


def seat_counts(layout: Layout, result: GameResult, rules: RulesConfig) -> np.ndarray:
    """(A, len(COLUMNS) + 1) counts per seat of one game, the last column the steps it stood still."""
    measures = replay(layout, result.history.actions, rules)
    return np.stack([measures[name][0] for name in (*COLUMNS.values(), "still")], axis=1).astype(float)


def _a(item: Item) -> str:
    """'nothing', 'an onion', 'a dish', 'a soup'."""
    if item == Item.NOTHING:
        return "nothing"
    name = ITEM_NAMES[item]
    return ("an " if name[0] in "aeiou" else "a ") + name


def _what(layout: Layout, state: State, cell: int) -> str:
    """What one cell of game 0 is, and what lies on or in it: 'the counter (6, 2) with a dish'."""
    tile, where = Tile(int(layout.terrain_flat[cell])), (cell % layout.width, cell // layout.width)
    name = f"the {tile.name.lower().replace('_', ' ')} {where}"
    if tile == Tile.COUNTER:
        return f"{name} with {_a(Item(int(state.counter[0, cell])))}"
    if tile == Tile.POT:
        pot = int(layout.cell_pot[cell])
        onions, tick = int(state.pot_onions[0, pot]), int(state.pot_tick[0, pot])
        return f"{name} with {onions} onion{'s' * (onions != 1)}" + (", cooking" if tick >= 0 else "")
    return name


def stall_spots(layout: Layout, result: GameResult, seat: int, rules: RulesConfig) -> Counter[str]:
    """{situation: steps} of one seat's INTERACTs that changed nothing in one game, replayed."""
    state, spots = reset(layout, 1), Counter[str]()
    for joint in result.history.actions:
        after, events = step(layout, state, np.array([joint]), rules)
        if events.interaction[0, seat] == Interaction.NOOP:
            cell, facing = int(state.cell[0, seat]), int(state.facing[0, seat])
            where, held = (cell % layout.width, cell // layout.width), _a(Item(int(state.held[0, seat])))
            faced = _what(layout, state, cell + int(layout.move_offset[facing]))
            spots[f"at {where} holding {held}, facing {faced}"] += 1
        state = after
    return spots


PUT_DOWN = {Interaction.ONION_TO_COUNTER: Item.ONION, Interaction.DISH_TO_COUNTER: Item.DISH,
            Interaction.SOUP_TO_COUNTER: Item.SOUP}


def put_spots(layout: Layout, result: GameResult, rules: RulesConfig) -> Counter[tuple[int, str]]:
    """{(seat, 'onion on (3, 1)'): times} of every item put down on a counter in one game, replayed."""
    state, spots = reset(layout, 1), Counter[tuple[int, str]]()
    for joint in result.history.actions:
        after, events = step(layout, state, np.array([joint]), rules)
        for seat, code in enumerate(events.interaction[0]):
            if int(code) in PUT_DOWN:
                cell = int(state.cell[0, seat]) + int(layout.move_offset[int(state.facing[0, seat])])
                where = (cell % layout.width, cell // layout.width)
                spots[seat, f"{ITEM_NAMES[PUT_DOWN[Interaction(int(code))]]} on {where}"] += 1
        state = after
    return spots


def pool_policies(pools: tuple[str, ...], layout: str, folder: Path) -> dict[str, Path]:
    """{NAME-team<k>: policy directory written below `folder`} of every team of each NAME=RUN pool."""
    policies = {}
    for item in pools:
        name, sep, run = item.partition("=")
        if not sep or not name or not run:
            raise ValueError(f"--pool {item!r}: expected NAME=RUN, a name and a training.algorithms.mappo run "
                             f"directory")
        info = json.loads((Path(run) / "config.json").read_text()) if (Path(run) / "config.json").exists() else None
        if info is None or "teams" not in info.get("config", {}):
            raise ValueError(f"--pool {item!r}: {run} is not a training.algorithms.mappo run (no config.json with "
                             f"teams)")
        if (info["config"].get("layout") or info.get("layout")) != layout:
            raise ValueError(f"--pool {item!r}: the run is on {info['config'].get('layout')}, not {layout}")
        for team in range(int(info["config"]["teams"])):
            policies[f"{name}-team{team}"] = write_policy(Path(run), "sp", team, folder / f"{name}-team{team}")
    return policies


Played = list[tuple[str, str, list[GameResult]]]
"""(who, seats, the games) of every line-up: `seats` is 'all', 'self-play' or 'seat <k>' (the policy's seat)."""


def play(config: DiagnoseConfig) -> Played:
    """Every line-up's games: the all-partner team, then each policy in self-play and at each seat."""
    layout = get_layout(config.layout)
    n = layout.n_agents
    seeds = [config.seed + e for e in range(config.episodes)]
    line_ups: list[tuple[str, str, list[str]]] = [("partner team", "all", [config.partner] * n)]
    policies = {method: Path(config.zoo) / config.layout / method for method in config.methods}
    for item in config.policy:
        name, sep, folder = item.partition("=")
        if not sep or not name or not (Path(folder) / "meta.json").exists():
            raise ValueError(f"--policy {item!r}: expected NAME=DIR, a name and a policy directory with meta.json")
        policies[name] = Path(folder)
    with tempfile.TemporaryDirectory(prefix="diagnose-") as folder:
        policies.update(pool_policies(config.pool, config.layout, Path(folder)))
        for name, policy in policies.items():
            if (policy / "meta.json").exists():
                line_ups.append((name, "self-play", [str(policy)] * n))
                for seat in range(n):
                    specs = [config.partner] * n
                    specs[seat] = str(policy)
                    line_ups.append((name, f"seat {seat}", specs))
        games = [[load_agent(spec) for spec in specs] for _, _, specs in line_ups for _ in seeds]
    results = play_games(layout, games, seeds=seeds * len(line_ups))
    return [(who, seats, results[k * len(seeds):(k + 1) * len(seeds)]) for k, (who, seats, _) in enumerate(line_ups)]


def diagnose(config: DiagnoseConfig, played: Played | None = None) -> list[tuple[str, str, float, np.ndarray]]:
    """Rows (who, seats, mean score, (A, columns) mean counts per seat) for the table."""
    layout, rules = get_layout(config.layout), RulesConfig()
    rows = []
    for who, seats, mine in play(config) if played is None else played:
        counts = np.mean([seat_counts(layout, r, rules) for r in mine], axis=0)
        rows.append((who, seats, float(np.mean([r.score for r in mine])), counts))
    return rows


def stall_table(config: DiagnoseConfig, played: Played) -> str:
    """Per policy and seat, its `config.stalls` most frequent INTERACTs that changed nothing, per episode."""
    layout, rules = get_layout(config.layout), RulesConfig()
    lines = [f"INTERACTs that changed nothing at the policy's seat, mean per episode over {config.episodes}, "
             f"the {config.stalls} most frequent situations", "",
             "| policy | seats | no-op INTERACTs | where (per episode) |", "|---|---|---|---|"]
    for who, seats, mine in played:
        if not seats.startswith("seat "):
            continue
        spots = sum((stall_spots(layout, r, int(seats.split()[1]), rules) for r in mine), Counter[str]())
        top = "; ".join(f"{n / len(mine):.0f}× {what}" for what, n in spots.most_common(config.stalls))
        lines.append(f"| {who} | {seats} | {spots.total() / len(mine):.0f} | {top or '–'} |")
    return "\n".join(lines)


def put_table(config: DiagnoseConfig, played: Played) -> str:
    """Per line-up, where each seat put items down (hand-off conventions), per episode."""
    layout, rules = get_layout(config.layout), RulesConfig()
    seats_header = " | ".join(f"seat {k}" for k in range(layout.n_agents))
    lines = [f"Items put down on counters, by seat, item and cell, mean per episode over {config.episodes} "
             "(a dagger marks the policy's own seat)", "",
             f"| policy | seats | {seats_header} |", "|---" * (layout.n_agents + 2) + "|"]
    for who, seats, mine in played:
        spots = sum((put_spots(layout, r, rules) for r in mine), Counter[tuple[int, str]]())
        own = int(seats.split()[1]) if seats.startswith("seat ") else None
        cells = []
        for k in range(layout.n_agents):
            mine_k = sorted(((n, what) for (seat, what), n in spots.items() if seat == k), reverse=True)
            text = "; ".join(f"{n / len(mine):.1f} {what}" for n, what in mine_k if n / len(mine) >= 0.5) or "–"
            cells.append(f"† {text}" if k == own else text)
        lines.append(f"| {who} | {seats} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def table(config: DiagnoseConfig, rows: list[tuple[str, str, float, np.ndarray]]) -> str:
    names = [*COLUMNS, "still %"]
    lines = [f"**{config.layout}** with `{config.partner}`: mean per episode over {config.episodes} "
             f"({seeds_text(config.seed, config.episodes)}); each cell lists seat 0 / seat 1 ...; "
             "the policy's own seat in bold", "",
             "| policy | seats | score | " + " | ".join(names) + " |", "|---" * (len(names) + 3) + "|"]
    for who, seats, score, counts in rows:
        own = int(seats.split()[1]) if seats.startswith("seat") else None
        cells = []
        for c in range(counts.shape[1]):
            values = counts[:, c] * (100 / RulesConfig().horizon if c == counts.shape[1] - 1 else 1)
            parts = [f"**{v:.0f}**" if seat == own else f"{v:.0f}" for seat, v in enumerate(values)]
            cells.append(" / ".join(parts))
        lines.append(f"| {who} | {seats} | {score:.0f} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(config: DiagnoseConfig) -> int:
    if config.stalls < 0:
        print(f"error: --stalls {config.stalls}: expected a count of situations, 0 or more", file=sys.stderr)
        return 2
    try:
        played = play(config)
    except (KeyError, ValueError, AgentSpecError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(table(config, diagnose(config, played)))
    if config.stalls:
        print("\n" + stall_table(config, played))
    if config.puts:
        print("\n" + put_table(config, played))
    return 0


if __name__ == "__main__":
    sys.exit(main(tyro.cli(DiagnoseConfig)))
