"""The partners a best response plays with, behind one `Partners` protocol.

Games come in `slots` of `games_per_slot`; for an episode each slot is filled by one partner entry and
the learner takes one seat of every game (`seat`, (B,)). Implementations:
* `PoolPartners`: frozen teams of a pool (FCP snapshots, an MEP population, a behaviour-cloned human
  model), one entry per slot drawn per episode, uniformly or by MEP's prioritized sampling; steering
  teachers play these at a fixed seat;
* `training.gamma.GammaPartners`: partners decoded from a GAMMA VAE, one z per partner seat and episode;
* `ScriptedPartners`: scripted agents (greedy, a persona: an `agents.specs` spec) at the partner seats of a
  fraction of the slots, the others' partners as above (`--scripted-partners`, `--scripted-mix`);
* `RandomWarmup`: uniformly random partners for the first env-steps of the budget, then any of the above
  (`--warmup-env-steps`). Warm-up wraps the scripted partners, not the other way round: during warm-up every
  slot plays random partners.
The last two are named extra variants outside the paper (docs/partners.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import torch

from agents.match import agent_seed, extend_histories, start_histories
from agents.networks import StackedMLP
from agents.policy import Agent, History, act_many
from agents.specs import AgentSpecError, load_agent
from overcooked.layouts import Layout
from overcooked.rules import RulesConfig
from overcooked.state import State, reset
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

    def observe(self, joint: torch.Tensor, state: State) -> None:
        """See the joint actions (B, A) every game played, the learner's included, and the state (after autoreset)."""

    def record(self, scores: np.ndarray, played: np.ndarray | None = None) -> None:
        """Fold the finished episode's scores (B,) into each entry's running return.

        `played` (slots,) bool: the slots whose games these partners played (None: all); a wrapper that
        filled the other slots with partners of its own keeps their scores out.
        """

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

    def observe(self, joint: torch.Tensor, state: State) -> None:
        """Nothing: pool teams act from the observation alone."""

    def record(self, scores: np.ndarray, played: np.ndarray | None = None) -> None:
        """Fold finished-episode scores (B,) of the `played` slots into each entry's EMA (for prioritized sampling)."""
        per_slot = np.asarray(scores).reshape(self.slots, -1).mean(axis=1)
        for slot, entry in enumerate(self.entry.tolist()):
            if played is not None and not played[slot]:
                continue
            self.returns[entry] = per_slot[slot] if not self.seen[entry] else 0.95 * self.returns[entry] + \
                0.05 * per_slot[slot]
            self.seen[entry] = 1

    def state_dict(self) -> dict[str, Any]:
        return {"entry": self.entry, "seat": self.seat, "returns": self.returns, "seen": self.seen}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.entry, self.seat = state["entry"], state["seat"]
        self.returns, self.seen = state["returns"], state["seen"]


class _Wrapper:
    """Partners that change some of another `Partners`' episodes: its slots, seats and entries are theirs."""

    inner: Partners

    @property
    def slots(self) -> int:
        return self.inner.slots

    @property
    def seat(self) -> torch.Tensor:
        return self.inner.seat

    @property
    def entries(self) -> list[str]:
        return self.inner.entries


class RandomWarmup(_Wrapper):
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

    def draw(self) -> None:
        self.warming = self.done < self.env_steps
        self.inner.draw()

    def act(self, obs: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        self.done += self.games
        if self.warming:
            return torch.randint(0, N_ACTIONS, (self.games, self.n_agents), generator=generator)
        return self.inner.act(obs, generator)

    def observe(self, joint: torch.Tensor, state: State) -> None:
        if not self.warming:  # the inner partners' episode starts after the warm-up
            self.inner.observe(joint, state)

    def record(self, scores: np.ndarray, played: np.ndarray | None = None) -> None:
        if not self.warming:
            self.inner.record(scores, played)

    def state_dict(self) -> dict[str, Any]:
        return {"inner": self.inner.state_dict(), "warmup_done": self.done}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.inner.load_state_dict(state["inner"])
        self.done = state["warmup_done"]
        self.warming = self.done < self.env_steps  # the resumed run's games start a new episode


def check_scripted_flags(spec: str, mix: float) -> None:
    """Refuse `--scripted-partners` / `--scripted-mix` that do not go together, naming the flags."""
    if not 0 <= mix <= 1:
        raise ValueError(f"--scripted-mix {mix}: must be in [0, 1] (the fraction of slots the scripted partners play)")
    if spec and not mix:
        raise ValueError(f"--scripted-partners {spec!r} needs --scripted-mix in (0, 1]: the fraction of slots it plays")
    if mix and not spec:
        raise ValueError(f"--scripted-mix {mix} needs --scripted-partners SPEC, the agent spec that plays those slots "
                         "(greedy, persona:agreeable, ...)")


def scripted_slot_count(mix: float, slots: int) -> int:
    """How many of `slots` play the scripted partners each episode: `mix * slots` rounded half up, at least 1.

    Examples:
        >>> [scripted_slot_count(mix, 9) for mix in (0.01, 0.5, 1.0)]
        [1, 5, 9]
    """
    return min(slots, max(1, math.floor(mix * slots + 0.5)))


class ScriptedPartners(_Wrapper):
    """Scripted agents at every partner seat of a `mix` of the slots, `inner`'s partners in the others.

    A named extra variant outside the paper (`--scripted-partners SPEC --scripted-mix F`, docs/partners.md):
    the learner also meets partners that cook, as a study's participants might. Each episode
    `scripted_slot_count(mix, slots)` slots, drawn uniformly with the training generator, play one agent of
    `spec` (an `agents.specs` spec) per partner seat and game instead of the inner entry drawn for them; the
    learner keeps the seat `inner` drew. The agents act from their game's `agents.policy.History`, kept with
    `agents.match`'s lockstep functions from the joint actions and states `observe` is given; every episode
    starts at the standard start (`overcooked.state.reset`, where `VectorEnv` starts and autoresets). Each
    agent is reset per episode with `agents.match.agent_seed` of a game seed drawn from the training
    generator. The scripted slots' scores go into the scripted entry's own running return, never into the
    inner partners' (MEP's prioritized sampling ranks the method's entries only).
    """

    def __init__(self, inner: Partners, spec: str, mix: float, *, layout: Layout, rules: RulesConfig,
                 games_per_slot: int, generator: torch.Generator) -> None:
        check_scripted_flags(spec, mix)
        self.inner, self.spec, self.layout, self.rules = inner, spec, layout, rules
        self.games_per_slot, self.generator = games_per_slot, generator
        self.count = scripted_slot_count(mix, inner.slots)
        games = inner.slots * games_per_slot
        try:  # one object per game and seat: an agent keeps its game's state
            self.agents: list[list[Agent]] = [[load_agent(spec) for _ in range(layout.n_agents)] for _ in range(games)]
        except AgentSpecError as error:
            raise ValueError(f"--scripted-partners: {error}") from error
        self.start = reset(layout, games)
        self.returns, self.seen = 0.0, False
        """The learner's running score with the scripted partners (EMA, as the inner entries')."""
        self._start_episode()

    @property
    def entries(self) -> list[str]:
        return [*self.inner.entries, f"scripted:{self.spec}"]

    def draw(self) -> None:
        """A new episode: the inner partners' draw, then which slots play scripted agents and their seeds."""
        self.inner.draw()
        self._start_episode()

    def _start_episode(self) -> None:
        chosen = torch.randperm(self.slots, generator=self.generator)[: self.count]
        self.scripted = torch.zeros(self.slots, dtype=torch.bool)
        """(slots,) bool: the slots playing scripted agents this episode."""
        self.scripted[chosen] = True
        self.seeds = torch.randint(0, 2**31 - 1, (self.count * self.games_per_slot,), generator=self.generator)
        """A seed per game of the scripted slots, in game order."""
        self._reset_agents()

    def _reset_agents(self) -> None:
        """Reset every scripted agent of this episode and start its game's History."""
        a, per = self.layout.n_agents, self.games_per_slot
        self.games = [slot * per + k for slot in torch.nonzero(self.scripted)[:, 0].tolist() for k in range(per)]
        self.histories = start_histories(self.layout, self.start, self.rules, self.games)
        self.seated: list[tuple[int, int]] = []
        """The (game, seat) of every scripted agent playing this episode, in `self.games` order."""
        seated_histories: list[History] = []
        for g, seed, history in zip(self.games, self.seeds.tolist(), self.histories, strict=True):
            for seat in range(a):
                if seat != int(self.seat[g]):
                    self.agents[g][seat].reset(layout=self.layout, seat=seat, n_agents=a, seed=agent_seed(seed, seat),
                                               rules=self.rules)
                    self.seated.append((g, seat))
                    seated_histories.append(history)
        self.seated_histories = seated_histories
        self.index = torch.tensor(self.seated, dtype=torch.long).reshape(-1, 2).T  # (2, N): games, seats

    def act(self, obs: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """The inner partners' actions (B, A), with the scripted agents' actions at their seats."""
        actions = self.inner.act(obs, generator)
        if self.seated:
            chosen = act_many([self.agents[g][seat] for g, seat in self.seated], self.seated_histories)
            actions[self.index[0], self.index[1]] = torch.tensor(chosen, dtype=actions.dtype)
        return actions

    def observe(self, joint: torch.Tensor, state: State) -> None:
        extend_histories(self.histories, self.layout, state, self.rules, joint.numpy(), self.games)
        self.inner.observe(joint, state)

    def record(self, scores: np.ndarray, played: np.ndarray | None = None) -> None:
        """The scripted slots' scores into the scripted entry's EMA; the others' into the inner partners'."""
        scores = np.asarray(scores)
        played = np.ones(self.slots, dtype=bool) if played is None else played
        mine = self.scripted.numpy() & played
        if mine.any():
            mean = float(scores.reshape(self.slots, -1)[mine].mean())
            self.returns = 0.95 * self.returns + 0.05 * mean if self.seen else mean
            self.seen = True
        self.inner.record(scores, played & ~self.scripted.numpy())

    def state_dict(self) -> dict[str, Any]:
        return {"inner": self.inner.state_dict(), "scripted": self.scripted, "scripted_seeds": self.seeds,
                "scripted_return": self.returns, "scripted_seen": self.seen}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.inner.load_state_dict(state["inner"])
        self.scripted, self.seeds = state["scripted"], state["scripted_seeds"]
        self.returns, self.seen = state["scripted_return"], state["scripted_seen"]
        self._reset_agents()  # the resumed run's games start a new episode, with the same partners and seeds
