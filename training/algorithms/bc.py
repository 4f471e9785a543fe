r"""Behaviour cloning of human play (Carroll et al. 2019): `python -m training.algorithms.bc --layout L --split S`.

    python -m overcooked.human_data import          # once: the human trials as traces (make human-data)
    python -m training.algorithms.bc --layout forced_coordination --split train   # -> agents/zoo/<layout>/bc
    python -m training.algorithms.bc --layout forced_coordination --split test    # -> agents/zoo/<layout>/hproxy

`bc`, cloned from the train split, is a partner for training; `hproxy`, cloned from the test split, is a
human proxy for evaluation only (Carroll et al.'s protocol: nothing is trained against the people it is
judged by). Both are seat-agnostic MLPs on this engine's vector features of either player of every frame
of a split's trials of one layout, deployable through the agent-spec grammar (`agents.bc`).

Recipe (Carroll et al.'s BC, the parts that carry over; docs/human-data.md): 2 hidden layers of 64,
Adam at 1e-3, batches of 64, up to 100 epochs, 15% of the frames held out for early stopping (patience
20, the best epoch's weights kept). Differences: tanh instead of ReLU (the zoo's network), and the two
time features masked (the human game was 180 s long, ours are 400 steps; see `agents.bc`).

The card reports the top-1 accuracy and cross-entropy on the other split's trials (held out: other
people), next to the majority-action baseline, and a BC-BC team's deliveries per 400 steps next to the
humans' own rate in the data.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import torch
import tyro

from agents.bc import TIME_FEATURES, mask_time
from agents.checkpoints import save_policy
from agents.networks import StackedMLP
from overcooked import human_data
from overcooked.enums import Action
from overcooked.layouts import Layout, get_layout
from overcooked.observe import VECTOR_ENCODER_VERSION, encode_vector, vector_size
from overcooked.snapshot import from_snapshot
from overcooked.state import stack
from overcooked.trace import Trace, read_trace
from training.algorithms.ppo import adam
from training.algorithms.rollout import N_ACTIONS
from training.cli import run_cli
from training.evaluate import evaluate
from training.tracking import head

ROLE = {"train": "bc", "test": "hproxy"}
"""Which zoo entry each split makes: `bc` from the train split, `hproxy` (evaluation only) from the test split."""


@dataclass(frozen=True)
class BCConfig:
    """Clone one split's human play on one layout (or, with --summary, print the table of the zoo's human models)."""

    layout: str = ""
    """One of the data's layouts: cramped_room, asymmetric_advantages, coordination_ring, forced_coordination,
    counter_circuit."""
    split: Literal["train", "test"] = "train"
    """train -> `bc` (a training partner); test -> `hproxy` (a human proxy, evaluation only)."""
    out: str | None = None
    """Policy directory to write (default agents/zoo/<layout>/bc or hproxy)."""
    cache: str | None = None
    """The human-data cache (default `overcooked.human_data.default_cache()`), after `import`."""
    hidden: int = 64
    layers: int = 2
    lr: float = 1e-3
    batch: int = 64
    epochs: int = 100
    patience: int = 20
    """Stop after this many epochs without a better validation loss; the best epoch's weights are kept."""
    validation: float = 0.15
    """Share of the split's frames held out for early stopping."""
    idle_frames: Literal["drop", "keep"] = "drop"
    """Frames where every player stays (the data's `is_wait`, 35% of them): dropped from training and scoring,
    or kept."""
    seed: int = 0
    episodes: int = 5
    """Evaluation episodes per row of the card."""
    threads: int = 1
    summary: bool = False
    """Print the markdown table of every `bc` and `hproxy` under `zoo` (from their meta.json) and exit."""
    zoo: str = "agents/zoo"


@dataclass(frozen=True)
class Samples:
    """Frames of human play as classifier data: one row per player and frame."""

    features: torch.Tensor
    """(N, F) float32 vector features of the acting player, time features masked."""
    actions: torch.Tensor
    """(N,) int64 the action that player took."""


def trace_path(cache: Path | None, split: str, layout: str) -> Path:
    if layout not in human_data.LAYOUT_NAMES.values():
        raise ValueError(f"no human data on layout {layout!r}; the data has "
                         f"{', '.join(sorted(human_data.LAYOUT_NAMES.values()))}")
    path = (cache or human_data.default_cache()) / "traces" / split / f"{layout}.jsonl.gz"
    if not path.exists():
        raise FileNotFoundError(f"{path} is missing: run `python -m overcooked.human_data import` (make human-data)")
    return path


def load_samples(trace: Trace, layout: Layout | None = None, idle_frames: str = "drop") -> tuple[Layout, list[Samples]]:
    """One `Samples` per trial of a converted trace file, encoded on the shipped layout of the same terrain.

    With `idle_frames="drop"`, frames in which every player stayed are left out.
    """
    layout = layout or get_layout(trace.layout.name)
    if not np.array_equal(layout.terrain, trace.layout.terrain):
        raise ValueError(f"{trace.path}: the data's {trace.layout.name} grid is not the shipped layout's terrain")
    trials = []
    for episode in trace.episodes:
        states = [episode.reset] + [record["state"] for record in episode.steps[:-1]]
        state = stack([from_snapshot(layout, snapshot, trace.rules) for snapshot in states])
        features = mask_time(encode_vector(layout, state, trace.rules))  # (T, A, F)
        actions = np.array([record["actions"] for record in episode.steps], dtype=np.int64)  # (T, A)
        if idle_frames == "drop":
            busy = (actions != Action.STAY).any(axis=1)
            features, actions = features[busy], actions[busy]
        trials.append(Samples(torch.from_numpy(features.reshape(-1, features.shape[-1])),
                              torch.from_numpy(actions.reshape(-1))))
    return layout, trials


def concat(parts: list[Samples]) -> Samples:
    return Samples(torch.cat([p.features for p in parts]), torch.cat([p.actions for p in parts]))


@dataclass(frozen=True)
class Scores:
    accuracy: float
    """Top-1: the most likely action is the person's."""
    cross_entropy: float
    """Mean negative log-likelihood of the person's action [nats]."""
    majority_accuracy: float
    """The same split's share of its most common action (the constant classifier's accuracy)."""


def score(actor: StackedMLP, data: Samples, majority_action: int) -> Scores:
    with torch.no_grad():
        logits = actor(data.features[None])[0]
        loss = torch.nn.functional.cross_entropy(logits, data.actions)
    return Scores(float((logits.argmax(-1) == data.actions).float().mean()), float(loss),
                  float((data.actions == majority_action).float().mean()))


def fit(data: Samples, config: BCConfig) -> tuple[StackedMLP, dict[str, object]]:
    """Train on `data` with a random validation share for early stopping; returns the best epoch's actor."""
    generator = torch.Generator().manual_seed(config.seed)
    torch.manual_seed(config.seed)
    order = torch.randperm(len(data.actions), generator=generator)
    n_val = max(1, int(round(config.validation * len(order))))
    val, train = order[:n_val], order[n_val:]
    x, y = data.features[train], data.actions[train]
    vx, vy = data.features[val], data.actions[val]
    actor = StackedMLP(1, [x.shape[1]] + [config.hidden] * config.layers + [N_ACTIONS], out_gain=0.01)
    optimiser = adam(actor.parameters(), lr=config.lr)
    best = (float("inf"), 0, {k: v.clone() for k, v in actor.state_dict().items()})
    history = []
    for epoch in range(config.epochs):
        for batch in torch.randperm(len(y), generator=generator).split(config.batch):
            loss = torch.nn.functional.cross_entropy(actor(x[batch][None])[0], y[batch])
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
        with torch.no_grad():
            val_loss = float(torch.nn.functional.cross_entropy(actor(vx[None])[0], vy))
        history.append(round(val_loss, 5))
        if val_loss < best[0]:
            best = (val_loss, epoch, {k: v.clone() for k, v in actor.state_dict().items()})
        elif epoch - best[1] >= config.patience:
            break
    actor.load_state_dict(best[2])
    return actor, {"best_epoch": best[1], "epochs_run": len(history), "validation_loss": history,
                   "train_frames": int(len(y)), "validation_frames": int(n_val)}


def human_rate(trace: Trace, per_steps: int = 400) -> dict[str, float]:
    """The people's own deliveries per `per_steps` steps in a converted trace, and their mean score."""
    soups = [sum(r["sparse_reward"] for r in e.steps) / trace.rules.delivery_reward for e in trace.episodes]
    steps = [len(e.steps) for e in trace.episodes]
    return {"trials": len(steps), "deliveries_per_trial": float(np.mean(soups)),
            "steps_per_trial": float(np.mean(steps)),
            f"deliveries_per_{per_steps}_steps": float(np.sum(soups) * per_steps / np.sum(steps)),
            "score_per_trial": float(np.mean([s * trace.rules.delivery_reward for s in soups]))}


def train(config: BCConfig) -> Path:
    """Clone, evaluate and write the policy directory; returns it."""
    torch.set_num_threads(config.threads)
    cache = Path(config.cache) if config.cache else None
    other = "test" if config.split == "train" else "train"
    path, held_path = trace_path(cache, config.split, config.layout), trace_path(cache, other, config.layout)
    trace, held_trace = read_trace(path), read_trace(held_path)
    layout, trials = load_samples(trace, idle_frames=config.idle_frames)
    _, held_trials = load_samples(held_trace, layout, config.idle_frames)
    data, held = concat(trials), concat(held_trials)
    started = time.time()
    actor, fitting = fit(data, config)
    majority = int(torch.bincount(data.actions, minlength=N_ACTIONS).argmax())
    out = Path(config.out or f"agents/zoo/{config.layout}/{ROLE[config.split]}")
    meta = {
        "method": ROLE[config.split], "loader": "bc", "layout": layout.name, "n_agents": layout.n_agents,
        "encoder": {"name": "vector", "version": VECTOR_ENCODER_VERSION, "size": vector_size(layout),
                    "masked": list(TIME_FEATURES)},
        "data": {"source": human_data.SDIST, "sha256": human_data.SDIST_SHA256, "split": config.split,
                 "trials": len(trials), "frames": int(sum(len(e.steps) for e in trace.episodes)),
                 "frames_used": int(len(data.actions) // layout.n_agents), "idle_frames": config.idle_frames,
                 "held_out_split": other, "held_out_trials": len(held_trials)},
        "train_config": asdict(config), "fitting": fitting, "wall_time_s": round(time.time() - started, 1),
        "git_commit": head(), "unstuck": True,
        "accuracy": {"held_out": asdict(score(actor, held, majority)),
                     "training_split": asdict(score(actor, data, majority))},
        "humans": {config.split: human_rate(trace), other: human_rate(held_trace)},
    }
    save_policy(out, {"any": actor.member(0)}, meta, card="(evaluating)\n")
    meta["evaluation"] = evaluate_bc(out, layout.name, config.episodes)
    save_policy(out, {"any": actor.member(0)}, meta, card=card(meta))
    return out


def evaluate_bc(policy: Path, layout_name: str, episodes: int,
                partners: tuple[str, ...] = ("itself", "greedy", "random")) -> dict[str, dict[str, float]]:
    """Team scores at the project's rules (400 steps, 20 a soup): with each of `partners`, each seat."""
    n_agents = get_layout(layout_name).n_agents
    rows = {}
    for partner in partners:
        spec = str(policy) if partner == "itself" else partner
        for seat in range(n_agents if partner != "itself" else 1):
            seats = [spec] * n_agents
            seats[seat] = str(policy)
            result = evaluate(layout_name, seats, episodes)
            rows[f"{partner}, seat {seat}" if partner != "itself" else partner] = {
                "score_mean": result.score_mean, "score_std": result.score_std,
                "deliveries_mean": result.deliveries_mean}
    return rows


def card_rows(meta: dict) -> str:
    """The team-play table's rows of a BC model's card."""
    return "\n".join(f"| {name} | {r['score_mean']:.1f} ± {r['score_std']:.1f} | {r['deliveries_mean']:.1f} |"
                     for name, r in meta["evaluation"].items() if name != "replayed")


def card(meta: dict) -> str:
    acc, data = meta["accuracy"]["held_out"], meta["data"]
    humans = meta["humans"][data["split"]]
    rows = card_rows(meta)
    use = ("a partner for training (cloned from the train split)" if meta["method"] == "bc" else
           "a human proxy for evaluation only (cloned from the test split; never train against it)")
    return f"""# {meta['method'].upper()} on {meta['layout']} (behaviour cloning of human play)

{use[0].upper() + use[1:]}. Made by `training.algorithms.bc` from overcooked-ai 1.1.0's human-human trials
({data['trials']} trials of {data['frames']:,} frames, of which {data['frames_used']:,} are used: the frames in
which someone moved or interacted, both players of each; `{data['source']}`, sha256
`{meta['data']['sha256'][:16]}…`), a 2x{meta['train_config']['hidden']} tanh MLP on the vector features with the
time features masked, best epoch {meta['fitting']['best_epoch']} of {meta['fitting']['epochs_run']},
{meta['wall_time_s']:.0f} s on 1 CPU thread, git {meta['git_commit']}.

Reproduce: `python -m overcooked.human_data import`, then
`python -m training.algorithms.bc --layout {meta['layout']} --split {data['split']}`

Held-out accuracy, on the {data['held_out_trials']} trials of the {data['held_out_split']} split (other people):
top-1 {acc['accuracy']:.3f} against {acc['majority_accuracy']:.3f} for always playing the most common action,
cross-entropy {acc['cross_entropy']:.3f} nats.

The people in this split delivered {humans['deliveries_per_400_steps']:.1f} soups per 400 frames
({humans['deliveries_per_trial']:.1f} per trial of {humans['steps_per_trial']:.0f} frames, idle frames included).
Team play at this project's rules (400 steps, 20 a soup; score = all sparse + shaped rewards;
{meta['train_config']['episodes']} episodes per row; the agent samples its actions and uses the unstuck rule):

| partner | score | deliveries |
|---|---|---|
{rows}
"""


def summary(zoo: Path) -> str:
    """One row per human model in the zoo: data, held-out accuracy, and team deliveries next to the people's."""
    lines = ["| layout | model | trials (frames used) | held-out top-1 | majority | cross-entropy | BC-BC | "
             "with greedy (seat 0 / 1) | people |", "|---|---|---|---|---|---|---|---|---|"]
    for meta_path in sorted(zoo.glob("*/*/meta.json")):
        meta = json.loads(meta_path.read_text())
        if meta.get("method") not in ROLE.values():
            continue
        acc, data, ev = meta["accuracy"]["held_out"], meta["data"], meta["evaluation"]
        people = meta["humans"][data["split"]]["deliveries_per_400_steps"]
        lines.append(
            f"| {meta['layout']} | {meta['method']} | {data['trials']} ({data['frames_used']:,}) | "
            f"{acc['accuracy']:.3f} | {acc['majority_accuracy']:.3f} | {acc['cross_entropy']:.3f} | "
            f"{ev['itself']['deliveries_mean']:.1f} | {ev['greedy, seat 0']['deliveries_mean']:.1f} / "
            f"{ev['greedy, seat 1']['deliveries_mean']:.1f} | {people:.1f} |")
    return "\n".join(lines)


def main(config: BCConfig) -> int:
    if config.summary:
        print(summary(Path(config.zoo)))
        return 0
    if not config.layout:
        print("error: --layout is required (one of " + ", ".join(human_data.LAYOUT_NAMES.values()) + ")",
              file=sys.stderr)
        return 2
    try:
        out = train(config)
    except (FileNotFoundError, ValueError, KeyError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    meta = json.loads((out / "meta.json").read_text())
    print(f"wrote {out}: held-out accuracy {meta['accuracy']['held_out']['accuracy']:.3f} "
          f"(majority {meta['accuracy']['held_out']['majority_accuracy']:.3f}), "
          f"self-play {meta['evaluation']['itself']['deliveries_mean']:.1f} deliveries per 400 steps "
          f"(people {meta['humans'][config.split]['deliveries_per_400_steps']:.1f})")
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(lambda: main(tyro.cli(BCConfig))))
