"""GAMMA: a VAE over the MEP pool's partner trajectories, and its decoded partners.

    python -m training.algorithms.gamma --pool-run runs/mep_pool/pipeline --out runs/gamma_vae/pipeline

Dataset: `episodes` self-play episodes of every team of an MEP population run; every seat of every
episode is one partner trajectory of (ego vector observation, action), cut into `chunk`-step pieces.
The vector observation is ego-first and carries no seat index, so one decoder serves every seat.

Model (after GAMMA, Liang et al. 2024, `mapbt/.../vae_model.py`): an encoder reads a chunk of
(o_t, one-hot a_t) through a GRU and gives a diagonal Gaussian q(z | chunk) from its last state
(z: 16-d); the decoder is a z-conditioned partner policy pi(a | o, z), an MLP on cat(o, z). Loss per
chunk = -sum_t log pi(a_t | o_t, z) + beta * KL(q || N(0, I)), z sampled by reparameterisation, with
beta annealed linearly 0.01 -> 1. Train/held-out split by episode (per team). Kept: the epoch with the
best held-out action log-likelihood among those whose held-out KL is at most `max_kl` (GAMMA's
`best_logp_kl_<k>` selection). Writes `decoder.safetensors`, `encoder.safetensors` and `vae.json`
(shape, report).

`training.algorithms.partners.GammaPartners` plays decoded partners in a best response
(`training.algorithms.best_response --method gamma`): every partner seat of every game holds its own z ~ N(0, I) for an
episode; optionally a fraction of the slots plays MEP pool teams instead.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import tyro
from safetensors.torch import load_file, save_file
from torch import nn

from agents.networks import StackedMLP
from overcooked.enums import Action
from overcooked.env import VectorEnv
from overcooked.layouts import Layout, get_layout
from overcooked.observe import vector_size
from training.algorithms.rollout import N_ACTIONS, EpisodeTracker, TeamPlay, episode_scores, play
from training.cli import run_cli

VAE_FILE = "vae.json"


@dataclass(frozen=True)
class GammaConfig:
    """Train the GAMMA partner VAE on an MEP pool's self-play."""

    pool_run: str
    """MEP population run (training.algorithms.mappo --mep-lambda) whose teams generate the partner trajectories."""
    out: str = "runs/gamma_vae"
    """Directory for decoder.safetensors, encoder.safetensors and vae.json."""
    episodes: int = 24
    """Self-play episodes per pool team."""
    chunk: int = 40
    """Steps per encoded chunk of a partner trajectory [steps]; must divide the horizon."""
    z_dim: int = 16
    """Size of the latent z."""
    hidden: int = 128
    """Width of the decoder's two hidden layers and of the encoder's GRU."""
    epochs: int = 60
    batch: int = 64
    """Chunks per minibatch."""
    lr: float = 1e-3
    weight_decay: float = 1e-4
    kl_start: float = 0.01
    """beta at the first epoch."""
    kl_end: float = 1.0
    """beta once annealed."""
    anneal_epochs: int = 30
    """Epochs over which beta rises linearly from kl_start to kl_end."""
    max_kl: float = 32.0
    """Checkpoint selection: only epochs whose held-out KL per chunk is at most this [nats]."""
    heldout: float = 0.2
    """Fraction of each team's episodes held out."""
    seed: int = 0
    threads: int = 1
    """torch CPU threads."""


@dataclass(frozen=True)
class VaeShape:
    """What a decoder needs to be rebuilt and checked against a layout."""

    layout: str
    n_agents: int
    obs_size: int
    z_dim: int
    hidden: int

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass
class PartnerData:
    """Partner trajectories in chunks: obs (N, T, F) float32, actions (N, T) int64, team (N,), episode (N,)."""

    obs: np.ndarray
    actions: np.ndarray
    team: np.ndarray
    episode: np.ndarray


class ChunkEncoder(nn.Module):
    """q(z | chunk): (o_t, one-hot a_t) -> tanh layer -> GRU -> last state -> (mean, log-variance)."""

    def __init__(self, obs_size: int, z_dim: int, hidden: int) -> None:
        super().__init__()
        self.embed = nn.Linear(obs_size + N_ACTIONS, hidden)
        self.gru = nn.GRU(hidden, hidden, batch_first=True)
        self.head = nn.Linear(hidden, 2 * z_dim)

    def forward(self, obs: torch.Tensor, actions: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(N, T, F) and (N, T) -> mean, log-variance, each (N, Z)."""
        x = torch.cat([obs, nn.functional.one_hot(actions, N_ACTIONS).float()], dim=-1)
        _, last = self.gru(torch.tanh(self.embed(x)))  # last: (1, N, hidden)
        mean, log_var = self.head(last[0]).chunk(2, dim=-1)
        return mean, log_var.clamp(-10.0, 10.0)


def make_decoder(shape: VaeShape) -> StackedMLP:
    """pi(a | o, z): one MLP (a one-member StackedMLP) on cat(o, z)."""
    return StackedMLP(1, [shape.obs_size + shape.z_dim, shape.hidden, shape.hidden, N_ACTIONS], out_gain=0.01)


def decode_logits(decoder: StackedMLP, obs: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
    """Action logits of decoded partners: obs (..., F) and z (..., Z) -> (..., 6)."""
    x = torch.cat([obs, z], dim=-1)
    return decoder(x.reshape(1, -1, x.shape[-1]))[0].reshape(*x.shape[:-1], N_ACTIONS)


def kl_weight(epoch: int, config: GammaConfig) -> float:
    """The KL weight beta of an epoch: linear from kl_start (epoch 0) to kl_end (epoch anneal_epochs), then constant."""
    if config.anneal_epochs <= 0:
        return config.kl_end
    progress = min(epoch / config.anneal_epochs, 1.0)
    return config.kl_start + (config.kl_end - config.kl_start) * progress


def pool_trajectories(actors: StackedMLP, layout: Layout, teams: int, episodes: int,
                      seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Self-play of every team, all K*E games as one batch (`training.algorithms.rollout.play`).

    Returns obs (K, E, A, T, F) float32, actions (K, E, A, T) int64 and scores (K, E).
    """
    a = layout.n_agents
    env = VectorEnv(layout, teams * episodes, encoding="none")
    learner = TeamPlay(actors, teams, a, episodes, obs_size=vector_size(layout))
    rollout = play(env, learner, env.rules.horizon, torch.Generator().manual_seed(seed),
                   EpisodeTracker.zeros(env.num_games))
    t = env.rules.horizon
    obs = rollout.obs.reshape(t, teams, a, episodes, -1).permute(1, 3, 2, 0, 4)
    actions = rollout.actions.reshape(t, teams, a, episodes).permute(1, 3, 2, 0)
    return (np.ascontiguousarray(obs.numpy()), np.ascontiguousarray(actions.numpy()),
            episode_scores(rollout).reshape(teams, episodes))


def make_chunks(obs: np.ndarray, actions: np.ndarray, chunk: int) -> PartnerData:
    """Cut (K, E, A, T, F) / (K, E, A, T) trajectories into chunks of `chunk` steps, every seat a partner."""
    k, e, a, t = actions.shape
    if t % chunk:
        raise ValueError(f"chunk={chunk} must divide the episode length {t}")
    pieces = t // chunk
    return PartnerData(obs=obs.reshape(k * e * a * pieces, chunk, obs.shape[-1]),
                       actions=actions.reshape(k * e * a * pieces, chunk),
                       team=np.repeat(np.arange(k), e * a * pieces),
                       episode=np.repeat(np.arange(k * e), a * pieces))


def split_episodes(data: PartnerData, heldout: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Chunk indices (train, held-out): a `heldout` fraction of every team's episodes (at least one)."""
    rng = np.random.default_rng(seed)
    held: list[np.ndarray] = []
    for team in np.unique(data.team):
        episodes = rng.permutation(np.unique(data.episode[data.team == team]))
        held.append(episodes[: max(1, int(round(len(episodes) * heldout)))])
    is_held = np.isin(data.episode, np.concatenate(held))
    return np.flatnonzero(~is_held), np.flatnonzero(is_held)


def _elbo_terms(encoder: ChunkEncoder, decoder: StackedMLP, obs: torch.Tensor, actions: torch.Tensor,
                generator: torch.Generator | None) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Per-chunk sum of action log-likelihoods, per-chunk KL, and argmax hits (N, T).

    With a generator z is sampled by reparameterisation (training); without one z is the posterior mean.
    """
    mean, log_var = encoder(obs, actions)
    z = mean
    if generator is not None:
        z = mean + torch.exp(0.5 * log_var) * torch.randn(mean.shape, generator=generator)
    logits = decode_logits(decoder, obs, z[:, None].expand(-1, obs.shape[1], -1))
    logp = torch.log_softmax(logits, -1).gather(-1, actions[..., None])[..., 0]  # (N, T)
    kl = 0.5 * (mean.pow(2) + log_var.exp() - 1.0 - log_var).sum(-1)  # (N,)
    return logp.sum(-1), kl, logits.argmax(-1) == actions


def evaluate_vae(encoder: ChunkEncoder, decoder: StackedMLP, data: PartnerData, index: np.ndarray,
                 prior_seed: int = 0) -> dict[str, float]:
    """Figures of some chunks: per-step log-likelihood and accuracy with z = the posterior mean.

    Also the KL per chunk, the accuracy on steps whose action is not STAY, and the per-step
    log-likelihood with z drawn from the prior N(0, I) instead.
    """
    generator = torch.Generator().manual_seed(prior_seed)
    totals = {"logp": 0.0, "kl": 0.0, "hits": 0.0, "moving_hits": 0.0, "moving": 0.0, "prior_logp": 0.0}
    with torch.no_grad():
        for start in range(0, len(index), 512):
            chosen = index[start : start + 512]
            obs, actions = torch.from_numpy(data.obs[chosen]), torch.from_numpy(data.actions[chosen])
            logp, kl, hits = _elbo_terms(encoder, decoder, obs, actions, None)
            moving = actions != Action.STAY
            z = torch.randn(len(chosen), 1, decoder.sizes[0] - obs.shape[-1], generator=generator)
            prior = torch.log_softmax(decode_logits(decoder, obs, z.expand(-1, obs.shape[1], -1)), -1)
            totals["logp"] += float(logp.sum())
            totals["kl"] += float(kl.sum())
            totals["hits"] += float(hits.sum())
            totals["moving_hits"] += float((hits & moving).sum())
            totals["moving"] += float(moving.sum())
            totals["prior_logp"] += float(prior.gather(-1, actions[..., None]).sum())
    steps = max(len(index) * data.actions.shape[1], 1)
    return {"logp": totals["logp"] / steps, "accuracy": totals["hits"] / steps,
            "accuracy_without_stay": totals["moving_hits"] / max(totals["moving"], 1.0),
            "kl": totals["kl"] / max(len(index), 1), "prior_logp": totals["prior_logp"] / steps}


def team_accuracy(encoder: ChunkEncoder, data: PartnerData, train_index: np.ndarray, held_index: np.ndarray) -> float:
    """How well z tells the pool's teams apart: nearest-centroid accuracy of held-out posterior means.

    The centroids are the teams' mean posterior means on the training chunks.
    """
    def means(index: np.ndarray) -> torch.Tensor:
        with torch.no_grad():
            return torch.cat([encoder(torch.from_numpy(data.obs[index[i : i + 512]]),
                                      torch.from_numpy(data.actions[index[i : i + 512]]))[0]
                              for i in range(0, len(index), 512)])

    teams = np.unique(data.team)
    train_means = means(train_index)
    centroids = torch.stack([train_means[data.team[train_index] == k].mean(0) for k in teams])
    nearest = teams[torch.cdist(means(held_index), centroids).argmin(-1).numpy()]
    return float((nearest == data.team[held_index]).mean())


def fit(data: PartnerData, shape: VaeShape, config: GammaConfig) -> tuple[ChunkEncoder, StackedMLP, dict[str, Any]]:
    """Train by the annealed ELBO; returns the selected epoch's encoder, decoder and the report."""
    torch.manual_seed(config.seed)
    encoder, decoder = ChunkEncoder(shape.obs_size, shape.z_dim, shape.hidden), make_decoder(shape)
    params = [*encoder.parameters(), *decoder.parameters()]
    optimizer = torch.optim.AdamW(params, lr=config.lr, weight_decay=config.weight_decay)
    train_index, held_index = split_episodes(data, config.heldout, config.seed)
    untrained = evaluate_vae(encoder, decoder, data, held_index)
    rng = np.random.default_rng(config.seed)
    generator = torch.Generator().manual_seed(config.seed)
    best: dict[str, Any] | None = None
    history = []
    for epoch in range(config.epochs):
        beta = kl_weight(epoch, config)
        order = rng.permutation(train_index)
        for start in range(0, len(order), config.batch):
            chosen = order[start : start + config.batch]
            logp, kl, _ = _elbo_terms(encoder, decoder, torch.from_numpy(data.obs[chosen]),
                                      torch.from_numpy(data.actions[chosen]), generator)
            loss = (-logp + beta * kl).mean()
            optimizer.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(params, 1.0)
            optimizer.step()
        held = evaluate_vae(encoder, decoder, data, held_index)
        history.append({"epoch": epoch, "beta": beta, **{f"heldout_{k}": v for k, v in held.items()}})
        if held["kl"] <= config.max_kl and (best is None or held["logp"] > best["heldout"]["logp"]):
            best = {"epoch": epoch, "beta": beta, "heldout": held,
                    "state": ({k: v.clone() for k, v in encoder.state_dict().items()},
                              {k: v.clone() for k, v in decoder.state_dict().items()})}
    if best is None:
        raise RuntimeError(f"no epoch had held-out KL <= max_kl={config.max_kl}; raise --max-kl or train longer")
    encoder.load_state_dict(best["state"][0])
    decoder.load_state_dict(best["state"][1])
    report = {"teams": len(np.unique(data.team)), "epochs": config.epochs, "best_epoch": best["epoch"],
              "best_beta": best["beta"],
              "train_chunks": len(train_index), "heldout_chunks": len(held_index),
              "heldout": best["heldout"], "train": evaluate_vae(encoder, decoder, data, train_index),
              "heldout_team_accuracy": team_accuracy(encoder, data, train_index, held_index),
              "untrained_heldout": untrained, "history": history}
    return encoder.eval(), decoder.requires_grad_(False), report


def save_vae(out: Path, encoder: ChunkEncoder, decoder: StackedMLP, meta: dict[str, Any]) -> None:
    out.mkdir(parents=True, exist_ok=True)
    save_file({k: v.contiguous() for k, v in decoder.state_dict().items()}, str(out / "decoder.safetensors"))
    save_file({k: v.contiguous() for k, v in encoder.state_dict().items()}, str(out / "encoder.safetensors"))
    (out / VAE_FILE).write_text(json.dumps(meta, indent=1) + "\n")


def load_decoder(directory: Path, layout: Layout) -> tuple[StackedMLP, dict[str, Any]]:
    """The frozen decoder of a VAE directory, checked against the layout it will play."""
    meta_path = directory / VAE_FILE
    if not meta_path.is_file():
        raise FileNotFoundError(f"{directory}: no {VAE_FILE}; train the VAE with "
                                f"`python -m training.algorithms.gamma --pool-run runs/mep_pool/<layout> --out "
                                f"{directory}`")
    meta = json.loads(meta_path.read_text())
    shape = VaeShape(**meta["shape"])
    if shape.layout != layout.name or shape.n_agents != layout.n_agents or shape.obs_size != vector_size(layout):
        raise ValueError(f"{directory}: VAE trained for {shape.layout!r} ({shape.n_agents} agents, "
                         f"{shape.obs_size} features), asked to play {layout.name!r} ({layout.n_agents} agents, "
                         f"{vector_size(layout)} features)")
    decoder = make_decoder(shape)
    decoder.load_state_dict(load_file(str(directory / "decoder.safetensors")))
    return decoder.requires_grad_(False), meta


def main(config: GammaConfig) -> int:
    torch.set_num_threads(config.threads)
    began = time.perf_counter()
    run = Path(config.pool_run)
    if not (run / "checkpoint.pt").is_file():
        raise FileNotFoundError(f"{run}: no checkpoint.pt; train the MEP pool first (training.algorithms.mappo "
                                f"--mep-lambda)")
    info = json.loads((run / "config.json").read_text())
    layout = get_layout(info["config"]["layout"])
    actors = StackedMLP.from_state_dict(torch.load(run / "checkpoint.pt", weights_only=False)["actors"])
    teams = actors.members // layout.n_agents
    obs, actions, scores = pool_trajectories(actors, layout, teams, config.episodes, config.seed)
    data = make_chunks(obs, actions, config.chunk)
    shape = VaeShape(layout=layout.name, n_agents=layout.n_agents, obs_size=vector_size(layout),
                     z_dim=config.z_dim, hidden=config.hidden)
    encoder, decoder, report = fit(data, shape, config)
    meta = {"layout": layout.name, "pool_run": str(run), "teams": teams, "shape": shape.to_dict(),
            "team_scores": scores.mean(axis=1).tolist(), "config": asdict(config), "report": report,
            "wall_time_s": time.perf_counter() - began}
    save_vae(Path(config.out), encoder, decoder, meta)
    print(json.dumps({k: v for k, v in report.items() if k != "history"}))  # noqa: T201 (the script's result)
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(lambda: main(tyro.cli(GammaConfig))))
