"""IBTS stage 1 influence shaping (paper §3.1, read as in docs/paper-readings.md).

Per ordered pair (i, j): how much does i's action raise j's chance of a collaborative event in the
next K steps?

For every team and seat j, ω_j(y | õ_t) predicts the event label y_{j,t}^(K) from the global state; for
every ordered pair i ≠ j, q_{i→j}(y | õ_t, a^i_t) predicts it from the state and i's action. Both are
small MLPs held as stacked weights (all teams, all seats, all pairs in one pass), trained online by
binary cross-entropy on each rollout (one epoch, batch 2048, lr 1e-4, grad norm 0.5), after the
rollout's influence rewards were computed with the weights as they stood:

    r_inf_{i,t} = mean over j ≠ i of max(q_{i→j}(1 | õ_t, a^i_t) - ω_j(1 | õ_t), 0)

Labels come from the engine's events (`overcooked.features.event_labels`); windows that run past the
rollout or an episode end are masked out of both the loss and the reward.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from agents.networks import StackedMLP
from overcooked.features import event_labels
from training.algorithms.ppo import adam, clip_grad_norm_per_member
from training.algorithms.rollout import N_ACTIONS


@dataclass(frozen=True)
class InfluenceConfig:
    """Settings of the influence predictors (paper: K = 4, lr 1e-4, batch 2048, grad norm 0.5)."""

    horizon_k: int = 4
    """K: the look-ahead of the event label [steps]."""
    hidden: int = 64
    lr: float = 1e-4
    batch: int = 2048
    max_grad_norm: float = 0.5


class InfluenceModel:
    """ω and q for K teams of A seats, with their optimiser."""

    def __init__(self, teams: int, n_agents: int, global_size: int, config: InfluenceConfig, seed: int = 0) -> None:
        torch.manual_seed(seed)
        self.teams, self.n_agents, self.config = teams, n_agents, config
        self.pairs = [(i, j) for i in range(n_agents) for j in range(n_agents) if i != j]
        self.omega = StackedMLP(teams * n_agents, [global_size, config.hidden, config.hidden, 1])
        self.q = StackedMLP(teams * len(self.pairs), [global_size + N_ACTIONS, config.hidden, config.hidden, 1])
        self.optimizer = adam([*self.omega.parameters(), *self.q.parameters()], lr=config.lr)

    def state_dict(self) -> dict[str, dict]:
        """ω, q and their optimiser, for resumable training."""
        return {"omega": self.omega.state_dict(), "q": self.q.state_dict(), "optimizer": self.optimizer.state_dict()}

    def load_state_dict(self, state: dict[str, dict]) -> None:
        self.omega.load_state_dict(state["omega"])
        self.q.load_state_dict(state["q"])
        self.optimizer.load_state_dict(state["optimizer"])

    def _inputs(self, glob: torch.Tensor, actions: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Glob (K, N, G), actions (K, A, N) -> ω inputs (K*A, N, G) and q inputs (K*P, N, G+6)."""
        k, n, g = glob.shape
        omega_in = glob.unsqueeze(1).expand(k, self.n_agents, n, g).reshape(k * self.n_agents, n, g)
        return omega_in, self._q_inputs(glob, actions)

    def _q_inputs(self, glob: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Glob (K, N, G), actions (K, A, N) -> q inputs (K*P, N, G+6): the state and the acting seat's one-hot."""
        k, n, g = glob.shape
        actor = torch.tensor([i for i, _ in self.pairs])
        onehot = torch.nn.functional.one_hot(actions[:, actor], N_ACTIONS).float()  # (K, P, N, 6)
        q_in = torch.cat([glob.unsqueeze(1).expand(k, len(self.pairs), n, g), onehot], dim=-1)
        return q_in.reshape(k * len(self.pairs), n, g + N_ACTIONS)

    def probabilities(self, glob: torch.Tensor, actions: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(ω (K, A, N), q (K, P, N)) event probabilities."""
        omega_in, q_in = self._inputs(glob, actions)
        k, n = glob.shape[:2]
        omega = torch.sigmoid(self.omega(omega_in)).reshape(k, self.n_agents, n)
        q = torch.sigmoid(self.q(q_in)).reshape(k, len(self.pairs), n)
        return omega, q

    def q_probabilities(self, glob: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """The q part (K, P, N) of `probabilities` alone."""
        k, n = glob.shape[:2]
        return torch.sigmoid(self.q(self._q_inputs(glob, actions))).reshape(k, len(self.pairs), n)

    @torch.no_grad()
    def reward(self, glob: torch.Tensor, actions: torch.Tensor, valid: torch.Tensor,
               policy: torch.Tensor | None = None) -> torch.Tensor:
        """r_inf (K, A, N): mean over j ≠ i of max(q_{i→j} - baseline, 0), zero where the label window is invalid.

        The baseline is ω_j(1 | õ) (the paper), or with `policy` (K, A, N, 6), i's action distributions,
        the marginal sum_a π^i(a | o^i) q_{i→j}(1 | õ, a) of q itself: then q - baseline has mean zero
        under i's policy, and the two classifiers' separate estimation errors no longer count as influence.
        """
        k, n = glob.shape[:2]
        if policy is None:
            omega, q = self.probabilities(glob, actions)
            baseline = omega[:, [j for _, j in self.pairs]]
        else:  # q of every action of i (one pass each, on one input whose action columns change); ω is not needed
            g, pairs = glob.shape[-1], len(self.pairs)
            q_in = self._q_inputs(glob, torch.zeros((k, self.n_agents, n), dtype=torch.long))  # (K*P, N, G+6)
            every = []
            for a in range(N_ACTIONS):
                q_in[..., g:] = 0.0
                q_in[..., g + a] = 1.0
                every.append(torch.sigmoid(self.q(q_in)).reshape(k, pairs, n))
            q_all = torch.stack(every, dim=-1)  # (K, P, N, 6)
            actor = torch.tensor([i for i, _ in self.pairs])
            q = q_all.gather(-1, actions[:, actor].unsqueeze(-1)).squeeze(-1)
            baseline = (policy[:, actor] * q_all).sum(-1)
        out = torch.zeros(k, self.n_agents, n)
        for p, (i, _) in enumerate(self.pairs):
            out[:, i] += torch.clamp(q[:, p] - baseline[:, p], min=0.0)
        return out / max(self.n_agents - 1, 1) * valid.unsqueeze(1)

    def fit(self, glob: torch.Tensor, actions: torch.Tensor, labels: torch.Tensor, valid: torch.Tensor,
            generator: torch.Generator) -> dict[str, float]:
        """One epoch of BCE on the valid samples. labels (K, A, N) float, valid (K, N) bool; returns logs."""
        n = glob.shape[1]
        order = torch.randperm(n, generator=generator)
        pair_labels = labels.index_select(1, torch.tensor([j for _, j in self.pairs]))  # (K, P, N): j's events
        total, batches = 0.0, 0
        for start in range(0, n, self.config.batch):
            idx = order[start : start + self.config.batch]  # gathered by index_select: 4x x[:, idx] on CPU
            omega_in, q_in = self._inputs(glob.index_select(1, idx), actions.index_select(2, idx))
            k, m = glob.shape[0], len(idx)
            mask = valid.index_select(1, idx).float()
            omega_logit = self.omega(omega_in).reshape(k, self.n_agents, m)
            q_logit = self.q(q_in).reshape(k, len(self.pairs), m)
            bce = torch.nn.functional.binary_cross_entropy_with_logits
            loss_omega = (bce(omega_logit, labels.index_select(2, idx), reduction="none") * mask[:, None]).sum(-1)
            loss_q = (bce(q_logit, pair_labels.index_select(2, idx), reduction="none") * mask[:, None]).sum(-1)
            count = mask.sum(-1, keepdim=True).clamp(min=1)
            loss = (loss_omega / count).sum() + (loss_q / count).sum()
            self.optimizer.zero_grad()
            loss.backward()
            clip_grad_norm_per_member(list(self.omega.parameters()), self.config.max_grad_norm)
            clip_grad_norm_per_member(list(self.q.parameters()), self.config.max_grad_norm)
            self.optimizer.step()
            total += loss.item() / (self.n_agents + len(self.pairs)) / k
            batches += 1
        return {"influence_bce": total / max(batches, 1)}


def labels_for(
    effective: np.ndarray, ends: np.ndarray, teams: int, horizon_k: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """Event labels and validity from a rollout's events.

    Args:
        effective: (T, K*B, A) bool `Events.effective_interact` of every step.
        ends: (T, K*B) bool, the step ended its episode.
        teams: K.
        horizon_k: K of the label (look-ahead steps).

    Returns:
        labels (K, A, T*B) float and valid (K, T*B) bool, samples ordered (t, b) like the PPO rollout.
    """
    labels, valid = event_labels(effective, ends, horizon_k)
    t, kb, a = labels.shape
    b = kb // teams
    lab = torch.from_numpy(labels.reshape(t, teams, b, a).transpose(1, 3, 0, 2).reshape(teams, a, t * b))
    ok = torch.from_numpy(valid.reshape(t, teams, b).transpose(1, 0, 2).reshape(teams, t * b))
    return lab.float(), ok
