"""The partners a best response plays with, behind one `Partners` protocol.

Games come in `slots` of `games_per_slot`; for an episode each slot is filled by one partner entry and
the learner takes one seat of every game (`seat`, (B,)). Implementations:
* `PoolPartners`: frozen teams of a pool (FCP snapshots, an MEP population, a behaviour-cloned human
  model), one entry per slot drawn per episode, uniformly or by MEP's prioritized sampling; steering
  teachers play these at a fixed seat;
* `training.gamma.GammaPartners`: partners decoded from a GAMMA VAE, one z per partner seat and episode;
* `RandomWarmup`: uniformly random partners for the first env-steps of the budget, then any of the above
  (`--warmup-env-steps`, a named extra variant outside the paper).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import torch

from agents.networks import StackedMLP
from training.rollout import N_ACTIONS


class Partners(Protocol):
    """Who fills the seats the learner does not, episode by episode."""

    @property
    def slots(self) -> int:
        """Groups of games that share a partner entry for an episode."""

    @property
    def seat(self) -> torch.Tensor:
        """(B,) int64 the learner's seat in every game this episode."""

    @property
    def entries(self) -> list[str]:
        """Names of the partner entries (written to config.json as `pool_entries`)."""

    def draw(self) -> None:
        """Start an episode: new partners for every slot and new learner seats."""

    def act(self, obs: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """Sampled actions (B, A) of the partners at every seat from obs (B, A, F); the learner's get overwritten."""

    def record(self, scores: np.ndarray) -> None:
        """Fold the finished episode's scores (B,) into each entry's running return."""

    def state_dict(self) -> dict[str, Any]:
        """What a checkpoint keeps to continue the episode with the same partners."""

    def load_state_dict(self, state: dict[str, Any]) -> None: ...


@dataclass
class Pool:
    """Frozen partner teams: entry e's seat-a actor is member e * A + a of `actors`."""

    actors: StackedMLP
    entries: list[str]


class PoolPartners:
    """Per-episode assignment of pool entries to slots and of the learner to a seat in every game."""

    def __init__(self, pool: Pool, n_agents: int, *, games_per_slot: int, seat: int, prioritized: bool,
                 priority_alpha: float, generator: torch.Generator) -> None:
        self.pool, self.n_agents, self.generator = pool, n_agents, generator
        self.games_per_slot, self.fixed_seat = games_per_slot, seat
        self.prioritized, self.priority_alpha = prioritized, priority_alpha
        self.slots = len(pool.entries)
        self.returns = np.zeros(self.slots)
        self.seen = np.zeros(self.slots)
        self.draw()

    @property
    def entries(self) -> list[str]:
        return self.pool.entries

    def draw(self) -> None:
        """Draw each slot's entry (every entry once, or MEP's p ∝ rank(1 / R̄)^α) and the learner's seats."""
        e, b = self.slots, self.slots * self.games_per_slot
        if self.prioritized and self.seen.all():
            ranks = np.argsort(np.argsort(-self.returns)) + 1  # rank 1 = best-returning entry
            weights = torch.tensor(ranks.astype(np.float64) ** self.priority_alpha)
            self.entry = torch.multinomial(weights, e, replacement=True, generator=self.generator)
        else:
            self.entry = torch.randperm(e, generator=self.generator)  # every entry once: uniform and balanced
        if self.fixed_seat >= 0:
            self.seat = torch.full((b,), self.fixed_seat, dtype=torch.long)
        else:
            self.seat = torch.randint(0, self.n_agents, (b,), generator=self.generator)

    def act(self, obs: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """Sampled actions (B, A) of every slot's partner team at every seat (the learner's get overwritten)."""
        a = self.n_agents
        grouped = obs.reshape(self.slots, -1, a, obs.shape[-1]).transpose(1, 2)  # (E, A, G, F)
        members = (self.entry[:, None] * a + torch.arange(a)[None]).reshape(-1)
        logits = self.pool.actors.forward_members(members, grouped.reshape(-1, *grouped.shape[2:]))
        actions = torch.multinomial(torch.softmax(logits, -1).reshape(-1, N_ACTIONS), 1, generator=generator)
        return actions.reshape(self.slots, a, -1).transpose(1, 2).reshape(-1, a)

    def record(self, scores: np.ndarray) -> None:
        """Fold finished-episode scores (B,) into each entry's EMA (for prioritized sampling)."""
        per_slot = scores.reshape(self.slots, -1).mean(axis=1)
        for slot, entry in enumerate(self.entry.tolist()):
            self.returns[entry] = per_slot[slot] if not self.seen[entry] else 0.95 * self.returns[entry] + \
                0.05 * per_slot[slot]
            self.seen[entry] = 1

    def state_dict(self) -> dict[str, Any]:
        return {"entry": self.entry, "seat": self.seat, "returns": self.returns, "seen": self.seen}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.entry, self.seat = state["entry"], state["seat"]
        self.returns, self.seen = state["returns"], state["seen"]


class RandomWarmup:
    """Uniformly random partners for the first `env_steps` of training, then `inner` (`--warmup-env-steps`).

    A named extra variant outside the paper (docs/partners.md). A learner that meets competent partners
    before it can cook learns to keep out of their way and never takes up the task; with random partners
    it must do the whole task itself, as a self-play team does at the start. The switch happens at the
    first episode that starts after `env_steps`, so no episode mixes the two (a resumed run starts fresh
    episodes, and so decides again). Warm-up episodes are not recorded into the inner partners' returns
    (MEP's prioritized sampling ranks the real partners only).
    """

    def __init__(self, inner: Partners, env_steps: int, n_agents: int, games: int) -> None:
        if env_steps < 0:
            raise ValueError(f"--warmup-env-steps {env_steps}: must be >= 0")
        self.inner, self.env_steps, self.n_agents, self.games = inner, env_steps, n_agents, games
        self.done = 0
        """Env-steps played so far (warm-up or not)."""
        self.warming = env_steps > 0

    @property
    def slots(self) -> int:
        return self.inner.slots

    @property
    def seat(self) -> torch.Tensor:
        return self.inner.seat

    @property
    def entries(self) -> list[str]:
        return self.inner.entries

    def draw(self) -> None:
        self.warming = self.done < self.env_steps
        self.inner.draw()

    def act(self, obs: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        self.done += self.games
        if self.warming:
            return torch.randint(0, N_ACTIONS, (self.games, self.n_agents), generator=generator)
        return self.inner.act(obs, generator)

    def record(self, scores: np.ndarray) -> None:
        if not self.warming:
            self.inner.record(scores)

    def state_dict(self) -> dict[str, Any]:
        return {"inner": self.inner.state_dict(), "warmup_done": self.done}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.inner.load_state_dict(state["inner"])
        self.done = state["warmup_done"]
        self.warming = self.done < self.env_steps  # the resumed run's games start a new episode
