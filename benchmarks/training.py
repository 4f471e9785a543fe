"""Training speed, with its references measured in the same run, on a quiet machine and beside a busy one.

    python -m benchmarks.training                        # this tree, quiet, then beside one busy process
    python -m benchmarks.training --baseline 54d00e8     # and that commit (from a git worktree), interleaved
    python -m benchmarks.training --inner                # one tree, the machine as it is: JSON lines only

Configurations (each prints one JSON line; env-steps are per team, as the trainers count them):
* `mappo`: MAPPO self-play end to end (rollout + update), study preset, on forced_coordination (2 agents)
  and forced_coordination_3, and `update_only_env_steps_per_s`, the update alone on random data;
* `ibts_pool`: 5 teams with influence shaping (lambda_inf 5) and the diversity term, against plain MAPPO with
  5 teams in the same run (`ratio_to_mappo`);
* `ibts_teacher`: a steering teacher (the predictor stepping in the rollout) against the plain best
  response on the same pool (`ratio_to_best_response`). The predictor's weights are untrained: its cost
  does not depend on them.

The orchestrator (without `--inner`) runs the inner benchmark once per (tree, load): this tree and, with
`--baseline REF`, REF checked out in a worktree (the same benchmark file runs against each tree's
`training`), each with its own default `--threads` unless `--threads` is given. The load is `--load`
busy-looping processes beside it (default: 0, then 1). Where `.venv-jaxmarl` exists
(`bash benchmarks/make_jaxmarl_venv.sh`), JaxMARL's IPPO on the same batch shape (`benchmarks/jaxmarl_ippo.py`)
runs at each load too. Every row gets the tree's commit, the load, the 1-minute load average before it,
and the time; `--out` appends them to a JSON-lines file (benchmarks/results/training.jsonl).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
JAXMARL_PYTHON = ROOT / ".venv-jaxmarl" / "bin" / "python"
BUSY = "while True: pass"
RUN_FILE = "import runpy, sys; path = sys.argv[1]; sys.argv = sys.argv[1:]; runpy.run_path(path, run_name='__main__')"
"""`python -c RUN_FILE FILE ARGS`: run FILE as a script with the working directory first on sys.path."""


def update_only(config, layout_name: str) -> float:
    """Env-steps/s of `update` on random data shaped like one rollout."""
    import torch

    from overcooked.layouts import get_layout
    from overcooked.observe import global_vector_size, vector_size
    from training.algorithms.mappo import N_ACTIONS, Rollout, build_population, update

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


def _mean_rate(rows: list[dict[str, float]]) -> float:
    return float(np.mean([r["env_steps_per_s"] for r in rows]))


def mappo_rows(updates: int, threads: int | None) -> None:
    import torch

    from overcooked.layouts import get_layout
    from training.algorithms.mappo import PRESETS, train

    for layout in ("forced_coordination", "forced_coordination_3"):
        with tempfile.TemporaryDirectory() as run_dir:
            base = PRESETS["study"][1]
            config = dataclasses.replace(base, layout=layout, run_dir=run_dir, progress=False,
                                         threads=base.threads if threads is None else threads,
                                         total_env_steps=base.samples_per_update * (updates + 1),
                                         checkpoint_every=10**6, snapshot_every=10**6)
            rows = train(config).metrics[1:]  # the first update warms up
        torch.set_num_threads(config.threads)
        print(json.dumps({
            "config": "mappo", "layout": layout, "agents": get_layout(layout).n_agents, "preset": "study",
            "threads": config.threads, "env_steps_per_s": round(_mean_rate(rows)),
            **{key: round(float(np.mean([r[key] for r in rows])), 3)
               for key in ("share_env", "share_inference", "share_update")},
            "update_only_env_steps_per_s": round(update_only(config, layout)),
        }), flush=True)


def ibts_rows(layout_name: str, updates: int, threads: int | None) -> None:
    """Pool and teacher speed, each against its plain counterpart on the same layout."""
    from agents.predictor import PredictorShape, TrajectoryPredictor
    from overcooked.layouts import get_layout
    from training.algorithms import best_response
    from training.algorithms.mappo import PRESETS, train
    from training.algorithms.predictor import save_predictor

    layout = get_layout(layout_name)
    study = PRESETS["study"][1]
    threads = study.threads if threads is None else threads
    base = dataclasses.replace(study, layout=layout_name, teams=5, progress=False, threads=threads,
                               checkpoint_every=10**6, snapshot_every=10**6)
    budget = base.samples_per_update * (updates + 1)
    with tempfile.TemporaryDirectory() as root:
        rates = {}
        for name, mep, influence in (("mappo", 0.0, 0.0), ("ibts_pool", 0.01, 5.0)):
            config = dataclasses.replace(base, run_dir=f"{root}/{name}", total_env_steps=budget, mep_lambda=mep,
                                         influence_lambda=influence)
            rates[name] = _mean_rate(train(config).metrics[1:])
        print(json.dumps({"config": "ibts_pool", "layout": layout_name, "agents": layout.n_agents, "teams": 5,
                          "threads": threads, "env_steps_per_s": round(rates["ibts_pool"]),
                          "mappo_env_steps_per_s": round(rates["mappo"]),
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
        print(json.dumps({"config": "ibts_teacher", "layout": layout_name, "agents": layout.n_agents,
                          "threads": threads, "env_steps_per_s": round(timed["ibts_teacher"][0]),
                          "best_response_env_steps_per_s": round(timed["best_response"][0]),
                          "ratio_to_best_response": round(timed["ibts_teacher"][0] / timed["best_response"][0], 3),
                          "share_predictor": round(share, 3)}), flush=True)


def inner(updates: int, threads: int | None, skip_ibts: bool) -> None:
    mappo_rows(updates, threads)
    if not skip_ibts:
        for layout in ("forced_coordination", "forced_coordination_3"):
            ibts_rows(layout, updates, threads)


def git(*args: str, cwd: Path = ROOT) -> str:
    """A git command's output; a failing one (an unknown --baseline commit) ends the benchmark with git's message."""
    out = subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True)
    if out.returncode != 0:
        said = out.stderr.strip().splitlines()[-1] if out.stderr.strip() else f"exit {out.returncode}"
        raise SystemExit(f"error: git {' '.join(args)}: {said}")
    return out.stdout.strip()


def worktree(ref: str) -> Path:
    """A worktree of `ref` (made once, under the system's temp folder), for the baseline's `training`."""
    commit = git("rev-parse", "--short", ref)
    path = Path(tempfile.gettempdir()) / f"ibts-baseline-{commit}"
    if not (path / "training").is_dir():
        subprocess.run(["git", "worktree", "add", "--force", "--detach", str(path), commit], cwd=ROOT, check=True,
                       capture_output=True)
    return path


def run_lines(command: list[str], env: dict[str, str], cwd: Path = ROOT) -> list[dict]:
    out = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True)
    if out.returncode != 0:
        sys.stderr.write(out.stderr[-3000:])
        raise SystemExit(f"benchmark failed: {' '.join(command)}")
    return [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]


def orchestrate(args: argparse.Namespace) -> None:
    trees = [("current", ROOT, git("rev-parse", "--short", "HEAD"))]
    if args.baseline:
        trees.insert(0, ("baseline", worktree(args.baseline), git("rev-parse", "--short", args.baseline)))
    dirty = bool(git("status", "--porcelain", "--untracked-files=no"))
    rows = []
    for load in args.load:
        busy = [subprocess.Popen([sys.executable, "-c", BUSY]) for _ in range(load)]
        try:
            time.sleep(1.0 if load else 0.0)
            for name, tree, commit in trees:
                env = {**os.environ, "PYTHONPATH": str(tree)}
                # this file, run from the tree's root so that `training` is the tree's (not this file)
                command = [sys.executable, "-c", RUN_FILE, str(Path(__file__).resolve()), "--inner", "--updates",
                           str(args.updates)]
                command += (["--threads", str(args.threads)] if args.threads else []) + \
                    (["--skip-ibts"] if args.skip_ibts else [])
                before = os.getloadavg()[0]
                for row in run_lines(command, env, cwd=tree):
                    rows.append({"tree": name, "commit": commit + ("+dirty" if name == "current" and dirty else ""),
                                 **row, "busy_processes": load, "load_avg_1m_before": round(before, 2)})
                    print(json.dumps(rows[-1]), flush=True)
            if JAXMARL_PYTHON.exists():
                before = os.getloadavg()[0]
                for row in run_lines([str(JAXMARL_PYTHON), str(ROOT / "benchmarks" / "jaxmarl_ippo.py"), "--updates",
                                      str(args.updates)], dict(os.environ)):
                    rows.append({"tree": "jaxmarl", **row, "busy_processes": load,
                                 "load_avg_1m_before": round(before, 2)})
                    print(json.dumps(rows[-1]), flush=True)
        finally:
            for process in busy:
                process.kill()
    at = datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    if args.out:
        with args.out.open("a") as handle:
            for row in rows:
                handle.write(json.dumps({**row, "cpus": os.cpu_count(), "at": at}) + "\n")
    print(table(rows))


def table(rows: list[dict]) -> str:
    """A markdown table of the end-to-end rows: each tree and JaxMARL, quiet and loaded."""
    lines = ["| configuration | busy processes | " + " | ".join(dict.fromkeys(r["tree"] for r in rows)) + " |"]
    trees = list(dict.fromkeys(r["tree"] for r in rows))
    lines.append("|---|---|" + "---|" * len(trees))
    keys = dict.fromkeys((r["config"], r.get("layout"), r["busy_processes"]) for r in rows if r["tree"] != "jaxmarl")
    for config, layout, load in keys:
        cells = []
        for tree in trees:
            match = [r for r in rows if r["tree"] == tree and r["busy_processes"] == load and (
                (r["config"], r.get("layout")) == (config, layout) or
                (tree == "jaxmarl" and config == "mappo" and layout == "forced_coordination"))]
            cells.append(f"{match[0]['env_steps_per_s']:,}" if match else "")
        lines.append(f"| {config} {layout} | {load} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--updates", type=int, default=4, help="updates timed per configuration")
    parser.add_argument("--threads", type=int, default=0, help="torch threads (0: each tree's trainer default)")
    parser.add_argument("--skip-ibts", action="store_true", help="only the plain MAPPO configurations")
    parser.add_argument("--inner", action="store_true", help="measure this process's tree once, as the machine is")
    parser.add_argument("--baseline", default="", help="also measure this commit, from a git worktree")
    parser.add_argument("--load", type=int, nargs="+", default=[0, 1], help="busy processes beside each pass")
    parser.add_argument("--out", type=Path, help="append the rows to this JSON-lines file")
    args = parser.parse_args()
    if args.inner:
        inner(args.updates, args.threads or None, args.skip_ibts)
    else:
        orchestrate(args)


if __name__ == "__main__":
    main()
