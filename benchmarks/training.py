"""Training speed: end-to-end MAPPO env-steps/s (rollout + update) and the update alone on random data.

`python -m benchmarks.training [--updates N]` prints one JSON line per configuration, e.g.
{"layout": "forced_coordination", "agents": 2, "preset": "study", "env_steps_per_s": ..., "share_env": ...,
 "share_inference": ..., "share_update": ..., "update_only_env_steps_per_s": ...}
Both figures come from the same networks in the same run, so the overhead is visible on any machine.

Then the IBTS configurations, each beside its reference measured in the same run:
* `ibts_pool`: 5 teams with influence shaping (lambda_inf 5) and the diversity term, vs plain MAPPO with
  5 teams (`ratio_to_mappo`; goal >= 0.6);
* `ibts_teacher`: a steering teacher (predictor stepping in the rollout; `share_predictor` of its wall
  time) vs the plain best response on the same pool (`ratio_to_best_response`; goal >= 5k env-steps/s).
  The predictor's weights are untrained: its cost does not depend on them.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from agents.predictor import PredictorShape, TrajectoryPredictor
from overcooked.layouts import get_layout
from overcooked.observe import global_vector_size, vector_size
from training import best_response
from training.mappo import N_ACTIONS, PRESETS, Rollout, build_population, train, update
from training.predictor import save_predictor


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
    parser.add_argument("--skip-ibts", action="store_true", help="only the plain MAPPO configurations")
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
    if not args.skip_ibts:
        for layout in ("forced_coordination", "forced_coordination_3"):
            ibts(layout, args.updates, args.threads)


def _mean_rate(rows: list[dict[str, float]]) -> float:
    return float(np.mean([r["env_steps_per_s"] for r in rows]))


def ibts(layout_name: str, updates: int, threads: int) -> None:
    """Pool and teacher speed, each against its plain counterpart on the same layout."""
    layout = get_layout(layout_name)
    base = dataclasses.replace(PRESETS["study"][1], layout=layout_name, teams=5, progress=False, threads=threads,
                               checkpoint_every=10**6, snapshot_every=10**6)
    budget = base.samples_per_update * (updates + 1)
    with tempfile.TemporaryDirectory() as root:
        rates = {}
        for name, mep, influence in (("mappo", 0.0, 0.0), ("ibts_pool", 0.01, 5.0)):
            config = dataclasses.replace(base, run_dir=f"{root}/{name}", total_env_steps=budget, mep_lambda=mep,
                                         influence_lambda=influence)
            rates[name] = _mean_rate(train(config).metrics[1:])
        print(json.dumps({"layout": layout_name, "agents": layout.n_agents, "config": "ibts_pool", "teams": 5,
                          "env_steps_per_s": round(rates["ibts_pool"]), "mappo_env_steps_per_s": round(rates["mappo"]),
                          "ratio_to_mappo": round(rates["ibts_pool"] / rates["mappo"], 3)}), flush=True)
        shape = PredictorShape(n_agents=layout.n_agents, n_teams=5, grid_size=max(layout.width, layout.height))
        save_predictor(Path(root) / "predictor", TrajectoryPredictor(shape).eval(),
                       {"layout": layout_name, "quality": [0.0, 0.25, 0.5, 0.75, 1.0]})
        teacher = best_response.BestResponseConfig(pool_run=f"{root}/mappo", method="mep", pool_teams=5, seat=0,
                                                   threads=threads, progress=False, checkpoint_every=10**6)
        budget = 5 * teacher.games_per_slot * teacher.rollout_steps * (updates + 1)
        timed = {}
        for name, predictor in (("best_response", ""), ("ibts_teacher", f"{root}/predictor")):
            began = time.perf_counter()
            _, _, rows = best_response.train(dataclasses.replace(teacher, run_dir=f"{root}/{name}",
                                                                 predictor=predictor, total_env_steps=budget))
            timed[name] = (_mean_rate(rows[1:]), time.perf_counter() - began, rows)
        share = timed["ibts_teacher"][2][-1].get("predictor_seconds", float("nan")) / timed["ibts_teacher"][1]
        print(json.dumps({"layout": layout_name, "agents": layout.n_agents, "config": "ibts_teacher",
                          "env_steps_per_s": round(timed["ibts_teacher"][0]),
                          "best_response_env_steps_per_s": round(timed["best_response"][0]),
                          "ratio_to_best_response": round(timed["ibts_teacher"][0] / timed["best_response"][0], 3),
                          "share_predictor": round(share, 3)}), flush=True)


if __name__ == "__main__":
    main()
