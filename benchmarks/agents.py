"""Agent inference cost: `python -m benchmarks.agents [--layout L] [--batches 1 8 32] [--steps 120] [--baseline REF]`.

For the study's partners on one layout (IBTS, MEP, greedy), plays `batch` games at once with random
teammates and times one `agents.policy.act_many` call per step (one forward pass per network for the
whole batch, as the server's batcher makes). Prints one JSON line per (agent, batch): p50 and p99 of the
call [ms] and the cost per game-step [ms], so the gain of batching reads as a ratio within one run.

With `--baseline REF` the same measurement runs `--rounds` times in this tree and in REF's code (a git
worktree, as `benchmarks.training` makes one), alternating, on this tree's agents; each row names its tree,
and the last lines give each tree's median p50 and the ratio now / REF.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from agents.policy import History, act_many
from agents.specs import load_agent
from overcooked.dynamics import step
from overcooked.layouts import get_layout
from overcooked.rules import RulesConfig
from overcooked.snapshot import to_snapshot
from overcooked.state import reset

ZOO = Path(__file__).parents[1] / "agents" / "zoo"


def measure(spec: str, layout_name: str, batch: int, steps: int) -> dict[str, float | int | str]:
    layout, rules = get_layout(layout_name), RulesConfig()
    seat = layout.n_agents - 1
    agents = [load_agent(spec) for _ in range(batch)]
    for i, agent in enumerate(agents):
        agent.reset(layout=layout, seat=seat, n_agents=layout.n_agents, seed=i, rules=rules)
    rng = np.random.default_rng(0)
    states = [reset(layout, 1) for _ in range(batch)]
    histories = [History(snapshots=[to_snapshot(layout, s, rules)]) for s in states]
    times = []
    for _ in range(steps):
        began = time.perf_counter()
        chosen = act_many(agents, histories)
        times.append(time.perf_counter() - began)
        for g, action in enumerate(chosen):
            joint = [int(a) for a in rng.integers(0, 6, layout.n_agents)]
            joint[seat] = action
            states[g], _ = step(layout, states[g], np.array([joint]), rules)
            histories[g].append(joint, to_snapshot(layout, states[g], rules))
    ms = np.array(times[10:]) * 1000  # the first calls pay for lazy imports and allocations
    return {"agent": spec.removeprefix(str(ZOO) + "/"), "layout": layout_name, "batch": batch,
            "call_p50_ms": round(float(np.percentile(ms, 50)), 3),
            "call_p99_ms": round(float(np.percentile(ms, 99)), 3),
            "per_game_step_ms": round(float(np.percentile(ms, 50)) / batch, 3)}


def compare(args: argparse.Namespace) -> None:
    """This tree against `args.baseline`'s code, alternating `args.rounds` times; a median p50 and ratio per row."""
    from benchmarks.training import RUN_FILE, git, run_lines, worktree

    root = Path(__file__).resolve().parents[1]
    trees = [("baseline", worktree(args.baseline), git("rev-parse", "--short", args.baseline)),
             ("current", root, git("rev-parse", "--short", "HEAD"))]
    inner = ["--layout", args.layout, "--batches", *map(str, args.batches), "--steps", str(args.steps)]
    p50: dict[tuple[str, int, str], list[float]] = {}
    for _ in range(args.rounds):
        for name, tree, commit in trees:
            env = {**os.environ, "PYTHONPATH": str(tree)}  # this file, run against the tree's packages
            command = [sys.executable, "-c", RUN_FILE, str(Path(__file__).resolve()), *inner]
            for row in run_lines(command, env, cwd=tree):
                print(json.dumps({"tree": name, "commit": commit, **row}))  # noqa: T201
                p50.setdefault((row["agent"], row["batch"], name), []).append(row["call_p50_ms"])
    for agent, batch in dict.fromkeys((a, b) for a, b, _ in p50):
        old, new = (round(statistics.median(p50[agent, batch, name]), 3) for name in ("baseline", "current"))
        print(json.dumps({"agent": agent, "batch": batch, "median_p50_ms": {"baseline": old, "current": new},  # noqa: T201
                          "ratio": round(new / old, 3)}))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--layout", default="forced_coordination_3")
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 8, 32])
    parser.add_argument("--steps", type=int, default=120, help="steps per game (calls timed per batch size)")
    parser.add_argument("--baseline", default="", help="also measure this commit's code, alternating with this tree's")
    parser.add_argument("--rounds", type=int, default=2, help="alternations of the two trees (with --baseline)")
    args = parser.parse_args()
    if args.baseline:
        compare(args)
        return
    specs = [str(ZOO / args.layout / "ibts"), str(ZOO / args.layout / "mep"), "greedy"]
    for spec in specs:
        for batch in args.batches:
            print(json.dumps(measure(spec, args.layout, batch, args.steps)))  # noqa: T201 - a script's output


if __name__ == "__main__":
    main()
