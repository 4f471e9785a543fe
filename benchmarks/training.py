"""Training speed: end-to-end MAPPO env-steps/s (rollout + update) and the update alone on random data.

`python -m benchmarks.training [--updates N]` prints one JSON line per configuration, e.g.
{"layout": "forced_coordination", "agents": 2, "preset": "study", "env_steps_per_s": ..., "share_env": ...,
 "share_inference": ..., "share_update": ..., "update_only_env_steps_per_s": ...}
Both figures come from the same networks in the same run, so the overhead is visible on any machine.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import tempfile
import time

import numpy as np
import torch

from overcooked.layouts import get_layout
from overcooked.observe import global_vector_size, vector_size
from training.mappo import N_ACTIONS, PRESETS, Rollout, build_population, train, update


def update_only(config, layout_name: str) -> float:
    """Env-steps/s of `update` on random data shaped like one rollout."""
    layout = get_layout(layout_name)
    a, t, b, k = layout.n_agents, config.rollout_steps, config.num_games, config.teams
    pop = build_population(config, a, vector_size(layout), global_vector_size(layout))
    m = k * a
    rollout = Rollout(
        obs=torch.randn(t, m, b, vector_size(layout)), global_obs=torch.randn(t, k, b, global_vector_size(layout)),
        actions=torch.randint(0, N_ACTIONS, (t, m, b)), logp=torch.full((t, m, b), -np.log(N_ACTIONS)),
        values=torch.randn(t, m, b), rewards=torch.randn(t, m, b), dones=torch.zeros(t, m, b),
        next_values=torch.zeros(m, b), scores=[], deliveries=[],
    )
    generator = torch.Generator().manual_seed(0)
    began = time.perf_counter()
    update(dataclasses.replace(config, target_kl=0.0), pop, rollout, 0.01, generator, a, k)
    return t * b * k / (time.perf_counter() - began)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--updates", type=int, default=4, help="updates timed per configuration")
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    for layout in ("forced_coordination", "forced_coordination_3"):
        with tempfile.TemporaryDirectory() as run_dir:
            base = PRESETS["study"][1]
            config = dataclasses.replace(base, layout=layout, run_dir=run_dir, progress=False, threads=args.threads,
                                         total_env_steps=base.samples_per_update * (args.updates + 1),
                                         checkpoint_every=10**6, snapshot_every=10**6)
            rows = train(config).metrics[1:]  # the first update warms up
        torch.set_num_threads(args.threads)
        print(json.dumps({
            "layout": layout, "agents": get_layout(layout).n_agents, "preset": "study",
            "env_steps_per_s": round(float(np.mean([r["env_steps_per_s"] for r in rows]))),
            **{key: round(float(np.mean([r[key] for r in rows])), 3)
               for key in ("share_env", "share_inference", "share_update")},
            "update_only_env_steps_per_s": round(update_only(config, layout)),
        }), flush=True)


if __name__ == "__main__":
    main()
