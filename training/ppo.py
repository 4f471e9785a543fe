"""PPO pieces shared by every trainer: settings, losses, value normalisation, per-member gradient clipping."""

from __future__ import annotations

from dataclasses import dataclass

import torch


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
    threads: int = 2
    """torch CPU threads."""
    progress: bool = True
    """Show a tqdm progress bar."""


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
    """Running mean and variance of returns per member; the critic learns normalised targets (MAPPO)."""

    def __init__(self, members: int, beta: float = 0.999, eps: float = 1e-5, device: str = "cpu") -> None:
        self.beta, self.eps = beta, eps
        self.mean = torch.zeros(members, device=device)
        self.mean_sq = torch.zeros(members, device=device)
        self.debias = torch.zeros(members, device=device)

    def update(self, x: torch.Tensor) -> None:
        """Fold in a batch (M, N)."""
        self.mean = self.beta * self.mean + (1 - self.beta) * x.mean(dim=-1)
        self.mean_sq = self.beta * self.mean_sq + (1 - self.beta) * (x**2).mean(dim=-1)
        self.debias = self.beta * self.debias + (1 - self.beta)

    def _stats(self) -> tuple[torch.Tensor, torch.Tensor]:
        debias = self.debias.clamp(min=self.eps)
        mean = self.mean / debias
        var = (self.mean_sq / debias - mean**2).clamp(min=1e-2)
        return mean[:, None], var.sqrt()[:, None]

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
