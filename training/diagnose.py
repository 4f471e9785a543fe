"""Who does what in a team: `python -m training.diagnose --layout pipeline [--partner greedy] [--episodes 2]`.

For each zoo method of the layout, the policy plays every seat with `--partner` in the other seats, and
also its own self-play. The games are replayed through the engine to count, per seat and per episode,
each sub-task of the soup chain (onions taken and potted, dishes taken, soups taken from a pot and
delivered), hand-offs (items put on and taken from counters), INTERACTs that changed nothing, and how
often the seat stood still (did not change cell or facing). A row `partner team` is the all-partner
team for reference. The table says which part of the chain a best response leaves to its partner.

`--pool NAME=RUN` adds every team of a self-play pool (`training.mappo`'s run directory) as policies
`NAME-team<k>`, each team's own actor at every seat: who in a pool's teams cooks, and who only stands by.

    python -m training.diagnose --layout pipeline --partner random --methods --pool sp=RUNS/sp mep=RUNS/mep_pool
"""

from __future__ import annotations

import json
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tyro

from agents.match import GameResult, play_games
from agents.specs import AgentSpecError, load_agent
from overcooked.dynamics import step
from overcooked.enums import Interaction
from overcooked.layouts import Layout, get_layout
from overcooked.rules import RulesConfig
from overcooked.state import reset
from training.fair_eval import write_policy

COLUMNS = {
    "onions": (Interaction.ONION_FROM_DISPENSER, Interaction.ONION_FROM_COUNTER),
    "potted": (Interaction.ONION_POTTED,),
    "dishes": (Interaction.DISH_FROM_DISPENSER, Interaction.DISH_FROM_COUNTER),
    "soups": (Interaction.SOUP_FROM_POT, Interaction.SOUP_FROM_COUNTER),
    "served": (Interaction.SOUP_DELIVERED,),
    "put down": (Interaction.ONION_TO_COUNTER, Interaction.DISH_TO_COUNTER, Interaction.SOUP_TO_COUNTER),
    "picked up": (Interaction.ONION_FROM_COUNTER, Interaction.DISH_FROM_COUNTER, Interaction.SOUP_FROM_COUNTER),
    "no-op interacts": (Interaction.NOOP,),
}
"""Column -> the interactions it counts (an onion taken from a counter is both an onion and a pick-up)."""


@dataclass(frozen=True)
class DiagnoseConfig:
    """Count each seat's sub-tasks for every zoo method of one layout."""

    layout: str = "pipeline"
    partner: str = "greedy"
    """Agent spec of every other seat."""
    methods: tuple[str, ...] = ("sp", "fcp", "mep", "gamma", "ibts")
    episodes: int = 2
    seed: int = 900
    zoo: str = "agents/zoo"
    pool: tuple[str, ...] = ()
    """NAME=RUN ...: every team of each training.mappo run as a policy NAME-team<k> (after --methods)."""


def seat_counts(layout: Layout, result: GameResult, rules: RulesConfig) -> np.ndarray:
    """(A, len(COLUMNS) + 1) counts per seat of one game, the last column the steps it stood still."""
    state = reset(layout, 1)
    counts = np.zeros((layout.n_agents, len(COLUMNS) + 1))
    for joint in result.history.actions:
        after, events = step(layout, state, np.array([joint]), rules)
        codes = events.interaction[0]
        for c, kinds in enumerate(COLUMNS.values()):
            counts[:, c] += np.isin(codes, [int(k) for k in kinds])
        counts[:, -1] += (after.cell[0] == state.cell[0]) & (after.facing[0] == state.facing[0])
        state = after
    return counts


def pool_policies(pools: tuple[str, ...], layout: str, folder: Path) -> dict[str, Path]:
    """{NAME-team<k>: policy directory written below `folder`} of every team of each NAME=RUN pool."""
    policies = {}
    for item in pools:
        name, sep, run = item.partition("=")
        if not sep or not name or not run:
            raise ValueError(f"--pool {item!r}: expected NAME=RUN, a name and a training.mappo run directory")
        info = json.loads((Path(run) / "config.json").read_text()) if (Path(run) / "config.json").exists() else None
        if info is None or "teams" not in info.get("config", {}):
            raise ValueError(f"--pool {item!r}: {run} is not a training.mappo run (no config.json with teams)")
        if (info["config"].get("layout") or info.get("layout")) != layout:
            raise ValueError(f"--pool {item!r}: the run is on {info['config'].get('layout')}, not {layout}")
        for team in range(int(info["config"]["teams"])):
            policies[f"{name}-team{team}"] = write_policy(Path(run), "sp", team, folder / f"{name}-team{team}")
    return policies


def diagnose(config: DiagnoseConfig) -> list[tuple[str, str, float, np.ndarray]]:
    """Rows (who, seats, mean score, (A, columns) mean counts per seat) for the table."""
    layout, rules = get_layout(config.layout), RulesConfig()
    n = layout.n_agents
    seeds = [config.seed + e for e in range(config.episodes)]
    line_ups: list[tuple[str, str, list[str]]] = [("partner team", "all", [config.partner] * n)]
    policies = {method: Path(config.zoo) / config.layout / method for method in config.methods}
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
    rows = []
    for k, (who, seats, _) in enumerate(line_ups):
        mine = results[k * len(seeds):(k + 1) * len(seeds)]
        counts = np.mean([seat_counts(layout, r, rules) for r in mine], axis=0)
        rows.append((who, seats, float(np.mean([r.score for r in mine])), counts))
    return rows


def table(config: DiagnoseConfig, rows: list[tuple[str, str, float, np.ndarray]]) -> str:
    names = [*COLUMNS, "still %"]
    lines = [f"**{config.layout}** with `{config.partner}`: mean per episode over {config.episodes} "
             f"(seeds {config.seed}-{config.seed + config.episodes - 1}); each cell lists seat 0 / seat 1 ...; "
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
    try:
        rows = diagnose(config)
    except (KeyError, ValueError, AgentSpecError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(table(config, rows))
    return 0


if __name__ == "__main__":
    sys.exit(main(tyro.cli(DiagnoseConfig)))
