"""PPO shared by every trainer: settings, losses, value normalisation, per-member gradient clipping, the update."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from agents.networks import StackedMLP
from training.algorithms.gae import compute_gae
from training.algorithms.rollout import Rollout


@dataclass(frozen=True, kw_only=True)
class PPOSettings:
    """PPO settings every trainer shares (each trainer's config extends this)."""

    seed: int = 0
    """Seed of initial weights, action sampling and minibatch order."""
    rollout_steps: int = 400
    """Steps collected per game before each update [steps]."""
    total_env_steps: int = 2_000_000
    """Training budget per team or learner [env-steps]."""
    hidden: int = 64
    """Width of each of the two hidden layers of actors and critics."""
    lr: float = 1e-3
    epochs: int = 4
    """PPO epochs per update."""
    minibatch: int = 1024
    """Samples per member per minibatch."""
    clip: float = 0.2
    value_clip: float = 0.2
    gamma: float = 0.99
    gae_lambda: float = 0.95
    entropy_start: float = 0.1
    """Entropy coefficient at the start; decays linearly to `entropy_end`."""
    entropy_end: float = 0.01
    max_grad_norm: float = 0.5
    target_kl: float = 0.02
    """Stop the epochs of an update once the mean approximate KL exceeds this."""
    huber_delta: float = 10.0
    checkpoint_every: int = 10
    """Updates between training checkpoints."""
    device: str = "cpu"
    """cpu or cuda."""
    threads: int = 1
    """torch CPU threads of the update (rollouts always run on one, `training.algorithms.rollout.one_thread`). On an
    idle 2-core machine 2 is 5% faster for one team and about 35% for five; with one busy process beside it, one
    thread is 2.5x faster (docs/speed.md)."""
    progress: bool = True
    """Show a tqdm progress bar."""


def entropy_coef(settings: PPOSettings, update_index: int, updates: int) -> float:
    """The entropy coefficient of update `update_index` (0-based) of `updates`: linear from start to end.

    Examples:
        >>> settings = PPOSettings(entropy_start=0.1, entropy_end=0.0)
        >>> [round(entropy_coef(settings, i, 3), 3) for i in range(3)]
        [0.1, 0.05, 0.0]
    """
    progress = update_index / max(updates - 1, 1)
    return settings.entropy_start + (settings.entropy_end - settings.entropy_start) * progress


def policy_loss(logp: torch.Tensor, old_logp: torch.Tensor, advantages: torch.Tensor, clip: float) -> torch.Tensor:
    """Clipped surrogate objective (to minimise), averaged over the last dimension: (M, N) -> (M,)."""
    ratio = torch.exp(logp - old_logp)
    unclipped = ratio * advantages
    clipped = torch.clamp(ratio, 1.0 - clip, 1.0 + clip) * advantages
    return -torch.minimum(unclipped, clipped).mean(dim=-1)


def value_loss(
    values: torch.Tensor, old_values: torch.Tensor, returns: torch.Tensor, clip: float, huber_delta: float
) -> torch.Tensor:
    """Clipped Huber value loss (MAPPO), averaged over the last dimension: (M, N) -> (M,)."""
    clipped = old_values + torch.clamp(values - old_values, -clip, clip)
    loss = torch.maximum(_huber(returns - values, huber_delta), _huber(returns - clipped, huber_delta))
    return loss.mean(dim=-1)


def _huber(error: torch.Tensor, delta: float) -> torch.Tensor:
    absolute = error.abs()
    return torch.where(absolute <= delta, 0.5 * error**2, delta * (absolute - 0.5 * delta))


def approx_kl(logp: torch.Tensor, old_logp: torch.Tensor) -> torch.Tensor:
    """The low-variance KL estimate E[(r - 1) - log r] per member: (M, N) -> (M,)."""
    log_ratio = logp - old_logp
    return ((torch.exp(log_ratio) - 1.0) - log_ratio).mean(dim=-1)


class ValueNorm:
    """Running mean and variance of returns per member; the critic learns normalised targets (MAPPO).

    The statistics change only in `update`, `reset` and `load_state_dict`; between them (a whole rollout,
    which denormalises every step's values) they are computed once.
    """

    def __init__(self, members: int, beta: float = 0.999, eps: float = 1e-5, device: str = "cpu") -> None:
        self.beta, self.eps = beta, eps
        self.mean = torch.zeros(members, device=device)
        self.mean_sq = torch.zeros(members, device=device)
        self.debias = torch.zeros(members, device=device)
        self._cached: tuple[torch.Tensor, torch.Tensor] | None = None

    def update(self, x: torch.Tensor) -> None:
        """Fold in a batch (M, N)."""
        self.mean = self.beta * self.mean + (1 - self.beta) * x.mean(dim=-1)
        self.mean_sq = self.beta * self.mean_sq + (1 - self.beta) * (x**2).mean(dim=-1)
        self.debias = self.beta * self.debias + (1 - self.beta)
        self._cached = None

    def reset(self, members: torch.Tensor | list[int]) -> None:
        """Forget the statistics of some members (a re-seeded team's), as if they had seen no return."""
        for stat in (self.mean, self.mean_sq, self.debias):
            stat[members] = 0.0
        self._cached = None

    def _stats(self) -> tuple[torch.Tensor, torch.Tensor]:
        if self._cached is None:
            debias = self.debias.clamp(min=self.eps)
            mean = self.mean / debias
            var = (self.mean_sq / debias - mean**2).clamp(min=1e-2)
            self._cached = mean[:, None], var.sqrt()[:, None]
        return self._cached

    def normalize(self, x: torch.Tensor) -> torch.Tensor:
        mean, std = self._stats()
        return (x - mean) / std

    def denormalize(self, x: torch.Tensor) -> torch.Tensor:
        mean, std = self._stats()
        return x * std + mean

    def state_dict(self) -> dict[str, torch.Tensor]:
        return {"mean": self.mean, "mean_sq": self.mean_sq, "debias": self.debias}

    def load_state_dict(self, state: dict[str, torch.Tensor]) -> None:
        self.mean, self.mean_sq, self.debias = state["mean"], state["mean_sq"], state["debias"]
        self._cached = None


def clip_grad_norm_per_member(params: list[torch.Tensor], max_norm: float) -> torch.Tensor:
    """Clip the gradient of each member (leading dimension) to `max_norm` separately; returns the norms (M,).

    Stacked members are independent models, so one global norm would couple them.
    """
    grads = [p.grad for p in params if p.grad is not None]
    norms = torch.stack([g.reshape(g.shape[0], -1).pow(2).sum(dim=1) for g in grads]).sum(dim=0).sqrt()
    scale = (max_norm / (norms + 1e-6)).clamp(max=1.0)
    for g in grads:
        g.mul_(scale.reshape((-1,) + (1,) * (g.dim() - 1)))
    return norms


def adam(params: Iterable[torch.Tensor], lr: float, eps: float = 1e-8) -> torch.optim.Adam:
    """Adam over `params` with the multi-tensor (`foreach`) kernels.

    On CPU torch defaults to one tensor at a time; `foreach` gives the same numbers (a test checks it) at
    two thirds of the time, which is 2% of a PPO update of small MLPs. (`fused` is faster still, but not
    bit for bit the same.)
    """
    return torch.optim.Adam(params, lr=lr, eps=eps, foreach=True)


@dataclass
class Population:
    """Learnable parts: M actors and C critics, their optimiser and one value normaliser per actor.

    A self-play population has K*A actors and K critics (one value head per seat); a best response 1 and 1.
    """

    actors: StackedMLP
    critics: StackedMLP
    optimizer: torch.optim.Optimizer
    value_norm: ValueNorm

    def state_dict(self) -> dict[str, Any]:
        """The checkpoint entries of the learnable parts (keys as in every run's checkpoint.pt)."""
        return {"actors": self.actors.state_dict(), "critics": self.critics.state_dict(),
                "optimizer": self.optimizer.state_dict(), "value_norm": self.value_norm.state_dict()}

    def load_state_dict(self, payload: dict[str, Any]) -> None:
        self.actors.load_state_dict(payload["actors"])
        self.critics.load_state_dict(payload["critics"])
        self.optimizer.load_state_dict(payload["optimizer"])
        self.value_norm.load_state_dict(payload["value_norm"])


def critic_values(pop: Population, global_obs: torch.Tensor, n_agents: int) -> torch.Tensor:
    """Normalised values (C, B, G) -> (M, B): critic k's head a is member k * A + a."""
    v = pop.critics(global_obs)  # (C, B, A)
    return v.permute(0, 2, 1).reshape(-1, v.shape[1])


def update(config: PPOSettings, pop: Population, rollout: Rollout, entropy_coef: float,
           generator: torch.Generator, n_agents: int, teams: int) -> dict[str, float]:
    """PPO epochs over the rollout; every member trains on its own samples with the same minibatch indices.

    `teams` critics each have `n_agents` value heads (a best response: 1 and 1).
    """
    advantages, returns = compute_gae(rollout.rewards, rollout.values, rollout.next_values, rollout.dones,
                                      config.gamma, config.gae_lambda)
    t, m, b = rollout.rewards.shape
    k = teams

    def flat(x: torch.Tensor) -> torch.Tensor:  # (T, M, B, ...) -> (M, T*B, ...)
        return x.transpose(0, 1).reshape(m, t * b, *x.shape[3:])

    obs, actions, old_logp = flat(rollout.obs), flat(rollout.actions), flat(rollout.logp)
    adv, ret = flat(advantages), flat(returns)
    adv = (adv - adv.mean(dim=1, keepdim=True)) / (adv.std(dim=1, keepdim=True) + 1e-8)
    pop.value_norm.update(ret)
    ret_n = pop.value_norm.normalize(ret)
    old_v = pop.value_norm.normalize(flat(rollout.values))
    glob = rollout.global_obs.transpose(0, 1).reshape(k, t * b, -1)
    n = t * b
    size = min(config.minibatch, n)
    stats = {"policy_loss": 0.0, "value_loss": 0.0, "entropy": 0.0, "approx_kl": 0.0}
    batches, epochs_run = 0, 0
    for _ in range(config.epochs):
        epochs_run += 1
        order = torch.randperm(n, generator=generator, device=generator.device)
        kls = []
        for start in range(0, n - size + 1, size):
            idx = order[start : start + size]  # rows by index_select: 4x faster than x[:, idx] on CPU, the same
            logits = pop.actors(obs.index_select(1, idx))
            log_probs = torch.log_softmax(logits, -1)
            logp = log_probs.gather(-1, actions.index_select(1, idx).unsqueeze(-1)).squeeze(-1)
            entropy = -(log_probs.exp() * log_probs).sum(-1).mean(dim=-1)
            values = critic_values(pop, glob.index_select(1, idx), n_agents)
            batch_old_logp = old_logp.index_select(1, idx)
            p_loss = policy_loss(logp, batch_old_logp, adv.index_select(1, idx), config.clip)
            v_loss = value_loss(values, old_v.index_select(1, idx), ret_n.index_select(1, idx), config.value_clip,
                                config.huber_delta)
            loss = (p_loss + 0.5 * v_loss - entropy_coef * entropy).sum()
            pop.optimizer.zero_grad()
            loss.backward()
            clip_grad_norm_per_member(list(pop.actors.parameters()), config.max_grad_norm)
            clip_grad_norm_per_member(list(pop.critics.parameters()), config.max_grad_norm)
            pop.optimizer.step()
            kl = approx_kl(logp.detach(), batch_old_logp).mean().item()
            kls.append(kl)
            stats["policy_loss"] += p_loss.mean().item()
            stats["value_loss"] += v_loss.mean().item()
            stats["entropy"] += entropy.mean().item()
            stats["approx_kl"] += kl
            batches += 1
        if config.target_kl and np.mean(kls) > config.target_kl:
            break
    return {**{key: value / max(batches, 1) for key, value in stats.items()}, "epochs": epochs_run}
