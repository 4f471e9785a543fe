"""Engine speed: env-steps/s of the batched step, with and without every agent's lossless observations.

`python -m benchmarks.engine [--seconds S] [--batches 1 64 ...]` prints one JSON line per configuration.
An env-step is one game advancing one step (a batch of B games stepping once is B env-steps). Actions
are uniformly random, drawn before timing. When `.venv-ref` holds overcooked-ai (make it with
`bash benchmarks/make_ref_venv.sh`), the same run measures its single-env step and prints ratios.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import time
from pathlib import Path

import numpy as np

from overcooked.dynamics import step
from overcooked.layouts import LAYOUTS
from overcooked.observe import encode_grid
from overcooked.rules import RulesConfig
from overcooked.state import reset

LAYOUT_BY_AGENTS = {2: "cramped_room", 3: "cramped_room_3", 4: "forced_coordination_4"}
REFERENCE_PYTHON = Path(__file__).parents[1] / ".venv-ref" / "bin" / "python"


def measure(name: str, batch: int, observations: bool, seconds: float) -> float:
    """Env-steps/s over about `seconds` of stepping (episodes restart at the horizon)."""
    layout, rules = LAYOUTS[name], RulesConfig()
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 6, size=(64, batch, layout.n_agents))
    start = reset(layout, batch)
    state, steps, began = start, 0, time.perf_counter()
    while True:
        for k in range(64):
            state, _ = step(layout, state, actions[k], rules)
            if observations:
                encode_grid(layout, state, rules)
        steps += 64
        if steps % rules.horizon < 64:
            state = start
        elapsed = time.perf_counter() - began
        if elapsed >= seconds:
            return steps * batch / elapsed


def reference(seconds: float) -> list[dict]:
    """overcooked-ai's own single-env figures, from its separate venv (empty when it is absent)."""
    if not REFERENCE_PYTHON.exists():
        return []
    script = Path(__file__).with_name("reference_overcooked_ai.py")
    out = subprocess.run([str(REFERENCE_PYTHON), str(script), "--seconds", str(seconds)],
                         capture_output=True, text=True, check=True)
    return [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1.5, help="time per configuration [s]")
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 64, 1024, 4096])
    parser.add_argument("--agents", type=int, nargs="+", default=[2, 3, 4], choices=[2, 3, 4])
    args = parser.parse_args()
    ours = {}
    for agents in args.agents:
        name = LAYOUT_BY_AGENTS[agents]
        for batch in args.batches:
            for observations in (False, True):
                rate = measure(name, batch, observations, args.seconds)
                ours[(name, batch, observations)] = rate
                print(json.dumps({"impl": "ibts", "layout": name, "agents": agents, "batch": batch,
                                  "observations": observations, "env_steps_per_s": round(rate)}), flush=True)
    for ref in reference(args.seconds):
        print(json.dumps(ref), flush=True)
        mine = ours.get((ref["layout"], 1, ref["observations"]))
        if mine:
            print(json.dumps({"ratio": "ibts batch 1 / overcooked-ai", "layout": ref["layout"],
                              "observations": ref["observations"], "value": round(mine / ref["env_steps_per_s"], 2)}))


if __name__ == "__main__":
    main()
