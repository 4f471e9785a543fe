"""IBTS stage 2: train the trajectory predictor on the pool's self-play: `python -m training.algorithms.predictor`.

    python -m training.algorithms.predictor --pool-run runs/ibts_pool/pipeline --out runs/predictor/pipeline

Dataset: `episodes` self-play episodes of every pool team; every step t gives the window h_t of the
last 20 completed steps (`agents.predictor.windows`), labelled with the team. Split 0.8/0.1/0.1 by
episode. Cross-entropy, batch 256, AdamW lr 1e-3, weight decay 1e-4, early stopping on the validation
loss (patience 25, at most 500 epochs). An epoch visits every `stride`-th (4th) training window of
each episode, with an offset rotating from epoch to epoch: consecutive windows overlap in 19 of 20
steps, and a full pass over 80k nearly duplicate windows took ~50 s on a loaded core, so early
stopping alone waited 20 minutes. A validation loss counts as better only when it is 0.5% below the
best so far: at 99% accuracy the loss kept creeping down by 0.0001 per epoch.

Also stores the quality scores S(m): each team's mean self-play score over the same rollouts, min-max
normalised to [0, 1]. Writes `predictor.safetensors`, `predictor.json` (shape, S, accuracies) and
`confusion.png`.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import tyro
from safetensors.torch import save_file

from agents.networks import StackedMLP
from agents.predictor import PREDICTOR_FILE, PREDICTOR_META, PredictorShape, TrajectoryPredictor, windows
from overcooked.env import Transition, VectorEnv
from overcooked.features import predictor_features
from overcooked.layouts import Layout, get_layout
from overcooked.observe import vector_size
from overcooked.state import State
from training.algorithms.rollout import EpisodeTracker, TeamPlay, episode_scores, play
from training.cli import run_cli


@dataclass(frozen=True)
class PredictorConfig:
    """Train the trajectory predictor of a pool run."""

    pool_run: str
    """Population run (training.algorithms.mappo) whose teams are the labels."""
    out: str = "runs/predictor"
    episodes: int = 40
    """Self-play episodes per team."""
    batch: int = 256
    lr: float = 1e-3
    weight_decay: float = 1e-4
    max_epochs: int = 500
    patience: int = 25
    """Epochs without a better validation loss before stopping."""
    min_improvement: float = 0.005
    """A validation loss counts as better when it is this fraction below the best so far (0.5%)."""
    stride: int = 4
    """An epoch visits every stride-th training window of each episode, the offset rotating from epoch to
    epoch (consecutive windows share 19 of their 20 steps); 1 visits all of them every epoch."""
    seed: int = 0
    threads: int = 2


@dataclass
class Dataset:
    """Windows of every step of every episode: (N, window, A, 5), validity (N, window), team, episode, step (N,)."""

    features: np.ndarray
    valid: np.ndarray
    team: np.ndarray
    episode: np.ndarray
    step: np.ndarray


class FeatureLog:
    """An `Observer` that keeps `predictor_features` of every step (the pre-step state and the joint actions)."""

    def __init__(self, layout: Layout) -> None:
        self.layout = layout
        self.steps: list[np.ndarray] = []

    def observe(self, before: State, joint: np.ndarray, out: Transition) -> None:
        self.steps.append(predictor_features(self.layout, before, joint))


def team_rollouts(actors: StackedMLP, layout_name: str, teams: int, episodes: int,
                  seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Self-play of every team: features (K, E, T, A, 5) and scores (K, E). All K*E games step as one batch."""
    layout = get_layout(layout_name)
    env = VectorEnv(layout, teams * episodes, encoding="none")
    log = FeatureLog(layout)
    rollout = play(env, TeamPlay(actors, teams, layout.n_agents, episodes, obs_size=vector_size(layout)),
                   env.rules.horizon, torch.Generator().manual_seed(seed), EpisodeTracker.zeros(env.num_games),
                   observers=(log,))
    features = np.stack(log.steps, axis=1)  # (K*E, T, A, 5)
    return features.reshape(teams, episodes, *features.shape[1:]), episode_scores(rollout).reshape(teams, episodes)


def make_dataset(features: np.ndarray) -> Dataset:
    """Windows of (K, E, T, A, 5) episode features, labelled by team and episode."""
    k, e = features.shape[:2]
    parts = [windows(features[team, ep]) for team in range(k) for ep in range(e)]
    t_len = features.shape[2]
    return Dataset(
        features=np.concatenate([w for w, _ in parts]).astype(np.int16),
        valid=np.concatenate([v for _, v in parts]),
        team=np.repeat(np.arange(k), e * t_len),
        episode=np.repeat(np.arange(k * e), t_len),
        step=np.tile(np.arange(t_len), k * e),
    )


def split(dataset: Dataset, seed: int) -> dict[str, np.ndarray]:
    """Sample indices of train/val/test, 0.8/0.1/0.1 of each team's episodes."""
    rng = np.random.default_rng(seed)
    parts: dict[str, list[int]] = {"train": [], "val": [], "test": []}
    for team in np.unique(dataset.team):
        episodes = rng.permutation(np.unique(dataset.episode[dataset.team == team]))
        cut = [int(round(len(episodes) * 0.8)), int(round(len(episodes) * 0.9))]
        for name, chosen in zip(parts, np.split(episodes, cut), strict=True):
            parts[name].extend(np.flatnonzero(np.isin(dataset.episode, chosen)).tolist())
    return {name: np.array(index, dtype=np.int64) for name, index in parts.items()}


def _batches(dataset: Dataset, index: np.ndarray, size: int):
    for start in range(0, len(index), size):
        chosen = index[start : start + size]
        yield (torch.from_numpy(dataset.features[chosen].astype(np.int64)), torch.from_numpy(dataset.valid[chosen]),
               torch.from_numpy(dataset.team[chosen]))


def evaluate(model: TrajectoryPredictor, dataset: Dataset, index: np.ndarray) -> tuple[float, float, np.ndarray]:
    """(mean cross-entropy, accuracy, confusion matrix) on some samples."""
    model.eval()
    k = model.shape.n_teams
    confusion = np.zeros((k, k), dtype=np.int64)
    total = 0.0
    with torch.no_grad():
        for x, valid, y in _batches(dataset, index, 4096):
            _, logits = model(x, valid)
            total += torch.nn.functional.cross_entropy(logits, y, reduction="sum").item()
            np.add.at(confusion, (y.numpy(), logits.argmax(-1).numpy()), 1)
    return total / max(len(index), 1), float(np.trace(confusion) / max(confusion.sum(), 1)), confusion


def fit(dataset: Dataset, shape: PredictorShape, config: PredictorConfig) -> tuple[TrajectoryPredictor, dict]:
    """Train with early stopping on validation loss; returns the best model and its report."""
    torch.manual_seed(config.seed)
    model = TrajectoryPredictor(shape)
    optimizer = torch.optim.AdamW(model.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    parts = split(dataset, config.seed)
    rng = np.random.default_rng(config.seed)
    best: float = float("inf")
    best_state: dict[str, torch.Tensor] | None = None
    waited, epochs = 0, 0
    for epoch in range(config.max_epochs):
        model.train()
        visit = parts["train"][(dataset.step[parts["train"]] + epoch) % config.stride == 0]
        for x, valid, y in _batches(dataset, rng.permutation(visit), config.batch):
            _, logits = model(x, valid)
            loss = torch.nn.functional.cross_entropy(logits, y)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
        epochs = epoch + 1
        val_loss, val_accuracy, _ = evaluate(model, dataset, parts["val"])
        sys.stderr.write(f"predictor epoch {epochs}: val loss {val_loss:.4f}, val accuracy {val_accuracy:.3f}\n")
        if val_loss < best * (1 - config.min_improvement):
            best, waited = val_loss, 0
            best_state = {key: value.clone() for key, value in model.state_dict().items()}
        else:
            waited += 1
            if waited >= config.patience:
                break
    if best_state is not None:
        model.load_state_dict(best_state)
    report: dict = {"epochs": epochs, "best_val_loss": best}
    for name, index in parts.items():
        split_loss, accuracy, confusion = evaluate(model, dataset, index)
        report[f"{name}_accuracy"] = accuracy
        report[f"{name}_loss"] = split_loss
        if name == "test":
            report["confusion"] = confusion.tolist()
    return model.eval(), report


def quality_scores(scores: np.ndarray) -> list[float]:
    """S(m): mean score per team, min-max normalised over the pool to [0, 1] (all 0.5 if they tie)."""
    means = scores.mean(axis=1)
    spread = means.max() - means.min()
    return ((means - means.min()) / spread).tolist() if spread > 0 else [0.5] * len(means)


def save_predictor(out: Path, model: TrajectoryPredictor, meta: dict) -> None:
    """Write a predictor directory (`agents.predictor.load_predictor` reads it): weights + meta with the shape."""
    out.mkdir(parents=True, exist_ok=True)
    weights = {key: value.contiguous() for key, value in model.state_dict().items()}
    save_file(weights, str(out / PREDICTOR_FILE))
    (out / PREDICTOR_META).write_text(json.dumps({**meta, "shape": model.shape.to_dict()}, indent=1) + "\n")


def draw_confusion(confusion: np.ndarray, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4 + 0.4 * len(confusion), 3.5 + 0.4 * len(confusion)))
    ax.imshow(confusion, cmap="Blues")
    dark = confusion.max() / 2
    for (i, j), value in np.ndenumerate(confusion):
        ax.text(j, i, str(value), ha="center", va="center", fontsize=8, color="white" if value > dark else "black")
    ax.set(xlabel="predicted team", ylabel="true team", title="trajectory predictor (test split)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(config: PredictorConfig) -> int:
    torch.set_num_threads(config.threads)
    run = Path(config.pool_run)
    info = json.loads((run / "config.json").read_text())
    layout = get_layout(info["config"]["layout"])
    actors = StackedMLP.from_state_dict(torch.load(run / "checkpoint.pt", weights_only=False)["actors"])
    teams = actors.members // layout.n_agents
    features, scores = team_rollouts(actors, layout.name, teams, config.episodes, config.seed)
    shape = PredictorShape(n_agents=layout.n_agents, n_teams=teams, grid_size=max(layout.width, layout.height))
    model, report = fit(make_dataset(features), shape, config)
    out = Path(config.out)
    save_predictor(out, model, {"layout": layout.name, "pool_run": str(run), "quality": quality_scores(scores),
                                "team_scores": scores.mean(axis=1).tolist(), "report": report})
    draw_confusion(np.array(report["confusion"]), out / "confusion.png")
    print(json.dumps({k: v for k, v in report.items() if k != "confusion"}))
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(lambda: main(tyro.cli(PredictorConfig))))
