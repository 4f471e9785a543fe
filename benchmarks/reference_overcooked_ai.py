"""Single-environment speed of overcooked-ai (PyPI 1.1.0) itself, as a reference figure.

Run with the reference venv (see benchmarks/make_ref_venv.sh):

    .venv-ref/bin/python benchmarks/reference_overcooked_ai.py [--seconds 3] [--layout NAME]

For each layout (grid and mdp params from tests/data/engine-traces/NAME.jsonl.gz, horizon 400)
it times `mdp.get_state_transition(state, joint_action)` with uniformly random joint actions
(numpy default_rng(0)), restarting from the standard start state every 400 steps; for
2-player layouts also the same plus `mdp.lossless_state_encoding(next_state)` every step
(the reference's encoding asserts exactly 2 players).  One JSON line per configuration.
Nothing is written anywhere.

Caveat: PyPI 1.1.0 has the "new" dynamics (a full pot cooks only after an INTERACT), while the
traces were recorded with old (auto-cook) dynamics, so random play visits slightly different
states than the trace policy would; the figures are a speed reference, not a behaviour one.
"""

from __future__ import annotations

import argparse
import gzip
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
from overcooked_ai_py.mdp.actions import Action
from overcooked_ai_py.mdp.overcooked_mdp import OvercookedGridworld

TRACES = Path(__file__).resolve().parent.parent / "tests" / "data" / "engine-traces"
DEFAULT_LAYOUTS = ("cramped_room", "counter_circuit_3p")
HORIZON = 400


def load_mdp(layout: str) -> OvercookedGridworld:
    with gzip.open(TRACES / f"{layout}.jsonl.gz", "rt") as f:
        header: dict[str, Any] = json.loads(f.readline())
    params = dict(header["mdp_params"])
    params.pop("old_dynamics", None)  # not a PyPI 1.1.0 parameter (see reference_obs_fixture.py)
    return OvercookedGridworld.from_grid(header["grid"], params)


def bench(mdp: OvercookedGridworld, observations: bool, seconds: float) -> float:
    """Env steps per second over whole 400-step episodes, run until `seconds` have passed."""
    rng = np.random.default_rng(0)
    actions = Action.ALL_ACTIONS  # index order NORTH, SOUTH, EAST, WEST, STAY, INTERACT
    n = mdp.num_players

    def episode() -> None:
        state = mdp.get_standard_start_state()
        idx = rng.integers(0, len(actions), size=(HORIZON, n))
        for t in range(HORIZON):
            state, _info = mdp.get_state_transition(state, tuple(actions[a] for a in idx[t]))
            if observations:
                mdp.lossless_state_encoding(state, horizon=HORIZON)

    episode()  # warm-up (Recipe caches etc.)
    steps, start = 0, time.perf_counter()
    while True:
        episode()
        steps += HORIZON
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return steps / elapsed


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=3.0, help="time per configuration")
    default = ", ".join(DEFAULT_LAYOUTS)
    ap.add_argument("--layout", action="append", help=f"trace layout name (repeatable); default: {default}")
    args = ap.parse_args()
    for layout in args.layout or DEFAULT_LAYOUTS:
        mdp = load_mdp(layout)
        for observations in (False, True) if mdp.num_players == 2 else (False,):
            rate = bench(mdp, observations, args.seconds)
            row = {
                "impl": "overcooked-ai",
                "layout": layout,
                "agents": mdp.num_players,
                "batch": 1,
                "observations": observations,
                "env_steps_per_s": round(rate, 1),
            }
            print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
