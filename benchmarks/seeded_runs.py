"""Fingerprints of short seeded runs of every trainer and data collector: a refactor must leave them unchanged.

    python -m benchmarks.seeded_runs --out /tmp/after.json
    python -m benchmarks.seeded_runs --compare /tmp/before.json /tmp/after.json

Each entry point runs a few updates (or one small dataset) with fixed seeds on cramped_room, and its outputs
are hashed: the weights it saved and its logged metrics (less the wall-time columns). Run it on two commits
(the old one from a `git worktree`) and compare: equal hashes mean the refactor did not change what a seeded
run computes, bit for bit.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import hashlib
import json
import sys
import tempfile
from pathlib import Path
from typing import Any

import torch

TIMING = ("wall_time", "env_steps_per_s", "predictor_seconds")
"""Metrics columns that measure time, not what was computed."""


def _tensor_hash(tree: object, digest: hashlib._Hash) -> None:
    if isinstance(tree, torch.Tensor):
        digest.update(tree.detach().contiguous().cpu().numpy().tobytes())
    elif isinstance(tree, dict):
        for key in sorted(tree, key=str):
            digest.update(str(key).encode())
            _tensor_hash(tree[key], digest)
    elif isinstance(tree, list | tuple):
        for item in tree:
            _tensor_hash(item, digest)


def weights_hash(path: Path, key: str | None = "actors") -> str:
    """sha256 of the tensors saved in a .pt or .safetensors file (one entry of a checkpoint when `key`)."""
    if path.suffix == ".safetensors":
        from safetensors.torch import load_file

        payload: object = load_file(str(path))
    else:
        payload = torch.load(path, weights_only=False)
        if key is not None and isinstance(payload, dict):
            payload = {k: payload[k] for k in (key, "critics") if k in payload}
    digest = hashlib.sha256()
    _tensor_hash(payload, digest)
    return digest.hexdigest()[:16]


def metrics_hash(run: Path) -> str:
    """sha256 of metrics.csv without its timing columns (`share_*` included)."""
    with (run / "metrics.csv").open() as handle:
        rows = [{k: v for k, v in row.items() if k not in TIMING and not k.startswith("share_")}
                for row in csv.DictReader(handle)]
    return hashlib.sha256(json.dumps(rows, sort_keys=True).encode()).hexdigest()[:16]


def fingerprint(root: Path) -> dict[str, str]:
    """Train every entry point briefly under `root` and hash what each wrote."""
    from training.algorithms.best_response import BestResponseConfig
    from training.algorithms.best_response import train as train_br
    from training.algorithms.distill import DistillConfig, distill
    from training.algorithms.gamma import GammaConfig
    from training.algorithms.gamma import main as train_vae
    from training.algorithms.mappo import PRESETS, MappoConfig
    from training.algorithms.mappo import train as train_mappo
    from training.algorithms.predictor import PredictorConfig
    from training.algorithms.predictor import main as train_predictor

    smoke: MappoConfig = PRESETS["smoke"][1]
    out: dict[str, str] = {}

    def pool(name: str, **changes: Any) -> Path:
        run = root / name
        train_mappo(dataclasses.replace(smoke, run_dir=str(run), teams=3, seed=7, **changes))
        out[f"mappo/{name}/weights"] = weights_hash(run / "checkpoint.pt")
        out[f"mappo/{name}/metrics"] = metrics_hash(run)
        return run

    sp = pool("sp")
    mep = pool("mep", mep_lambda=0.01)
    ibts = pool("ibts", mep_lambda=0.01, influence_lambda=5.0)
    pool("gated", influence_lambda=5.0, shaping_after_score=1.0, reward_sharing="team")

    vae = root / "vae"
    train_vae(GammaConfig(pool_run=str(mep), out=str(vae), episodes=2, epochs=2, hidden=16, seed=3))
    out["gamma/decoder"] = weights_hash(vae / "decoder.safetensors")
    predictor = root / "predictor"
    train_predictor(PredictorConfig(pool_run=str(ibts), out=str(predictor), episodes=3, max_epochs=2, threads=1,
                                    seed=4))
    out["predictor/weights"] = weights_hash(predictor / "predictor.safetensors")

    br = BestResponseConfig(pool_run=str(sp), threads=1, pool_teams=3, games_per_slot=2, rollout_steps=50,
                            total_env_steps=600, hidden=16, minibatch=100, epochs=2, progress=False, seed=11)
    cases = {
        "fcp": {"method": "fcp"},
        "mep_prioritized": {"method": "mep", "pool_run": str(mep), "prioritized": True},
        "gamma": {"method": "gamma", "pool_run": str(mep), "gamma_vae": str(vae), "gamma_pool_mix": 0.5},
        "own_shaping_warmup": {"method": "mep", "pool_run": str(mep), "reward": "own-shaping",
                               "warmup_env_steps": 200},
        "scripted": {"method": "mep", "pool_run": str(mep), "scripted_partners": "greedy", "scripted_mix": 0.4},
    }
    teachers = []
    for seat in (0, 1):
        cases[f"teacher{seat}"] = {"method": "mep", "pool_run": str(ibts), "seat": seat, "predictor": str(predictor),
                                   "seed": 20 + seat, "warmup_env_steps": 100, "steer_in_warmup": False}
    for name, changes in cases.items():
        run = root / f"br_{name}"
        train_br(dataclasses.replace(br, run_dir=str(run), **changes))  # type: ignore[arg-type]
        out[f"best_response/{name}/weights"] = weights_hash(run / "checkpoint.pt")
        out[f"best_response/{name}/metrics"] = metrics_hash(run)
        if name.startswith("teacher"):
            teachers.append(str(run))
    bundle = root / "bundle"
    distill(DistillConfig(teacher=teachers, out=str(bundle), episodes=1, epochs=2, hidden=16, threads=1,
                          eval_episodes=1, seed=5))
    student = next(bundle.glob("*.safetensors"), None) or next(bundle.glob("*.pt"))
    out["distill/student"] = weights_hash(student, key=None)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, help="write the fingerprints here (JSON)")
    parser.add_argument("--compare", nargs=2, type=Path, metavar=("BEFORE", "AFTER"),
                        help="compare two fingerprint files; exit 1 if any entry differs")
    args = parser.parse_args()
    if args.compare:
        before, after = (json.loads(p.read_text()) for p in args.compare)
        differ = sorted(k for k in before.keys() | after.keys() if before.get(k) != after.get(k))
        for key in sorted(before.keys() | after.keys()):
            print(f"{'same' if key not in differ else 'DIFFERS'}  {key}")
        print(f"{len(differ)} of {len(before.keys() | after.keys())} entries differ")
        return 1 if differ else 0
    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory() as tmp:
        prints = fingerprint(Path(tmp))
    text = json.dumps(prints, indent=1, sort_keys=True) + "\n"
    if args.out:
        args.out.write_text(text)
    print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
