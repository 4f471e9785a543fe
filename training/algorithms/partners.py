"""The partners a best response plays with, behind one `Partners` protocol.

Games come in `slots` of `games_per_slot`; for an episode each slot is filled by one partner entry and
the learner takes one seat of every game (`seat`, (B,)). Implementations:
* `PoolPartners`: frozen teams of a pool (FCP snapshots, an MEP population, a behaviour-cloned human
  model), one entry per slot drawn per episode, uniformly or by MEP's prioritized sampling; steering
  teachers play these at a fixed seat;
* `GammaPartners`: partners decoded from a GAMMA VAE (`training.algorithms.gamma`), one z per partner seat and episode,
  and optionally pool teams in a fraction of the slots;
* `ScriptedPartners`: scripted agents (greedy, a persona: an `agents.specs` spec) at the partner seats of a
  fraction of the slots, the others' partners as above (`--scripted-partners`, `--scripted-mix`);
* `MixedPool`: the final teams of another pool (such as HSP's hidden-utility teams) at the partner seats of a
  fraction of the slots (`--mix-pool-run`, `--mix-pool-share`);
* `SelfCopy`: the learner's own current weights at the partner seats of a fraction of the slots
  (`--self-play-share`);
* `PartnerNoise`: any of the above, each partner's action replaced by a uniformly random one with a probability at
  every step (`--partner-noise`);
* `RandomWarmup`: uniformly random partners for the first env-steps of the budget, then any of the above
  (`--warmup-env-steps`). Warm-up wraps the scripted partners, not the other way round: during warm-up every
  slot plays random partners.
The last five are named extra variants outside the paper (docs/partners.md). The first two share
`SlotPartners`: the learner's seat draw, the running return of each entry, and the pool's forward pass.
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
from training.algorithms.gamma import decode_logits
from training.algorithms.rollout import N_ACTIONS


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

    @property
    def warming(self) -> bool:
        """This episode's partners are a warm-up's uniformly random ones (`RandomWarmup`), not the method's."""

    @property
    def own(self) -> torch.Tensor:
        """(slots,) bool: the slots whose partners this episode are the method's own.

        The others play strangers to its pool: a second pool's teams, scripted agents, the learner's copies, whom a
        steering teacher's predictor never saw.
        """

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


def running_return(old: float, new: float, seen: bool) -> float:
    """An entry's running return after an episode that scored `new`: the score itself first, then an EMA.

    The EMA keeps 0.95 of the old value; MEP's prioritized sampling ranks entries by it.

    Examples:
        >>> running_return(0.0, 100.0, seen=False), running_return(100.0, 0.0, seen=True)
        (100.0, 95.0)
    """
    return new if not seen else 0.95 * old + 0.05 * new


def pool_actions(actors: StackedMLP, entry: torch.Tensor, obs: torch.Tensor,
                 generator: torch.Generator) -> torch.Tensor:
    """Sampled actions (S, G, A) of pool team `entry[s]` at every seat of slot s's G games, from obs (S, G, A, F)."""
    s, g, a, f = obs.shape
    grouped = obs.transpose(1, 2)  # (S, A, G, F): member entry * A + seat reads its seat of every game
    members = (entry[:, None] * a + torch.arange(a)[None]).reshape(-1)
    logits = actors.forward_members(members, grouped.reshape(-1, g, f))
    actions = torch.multinomial(torch.softmax(logits, -1).reshape(-1, N_ACTIONS), 1, generator=generator)
    return actions.reshape(s, a, g).transpose(1, 2)


class SlotPartners:
    """What the partners that fill slots themselves share: the learner's seat draw and each entry's running return.

    `returns` and `seen` (one per entry of `entries`) hold the learner's running score with each entry.
    """

    warming = False

    @property
    def own(self) -> torch.Tensor:
        return torch.ones(self.slots, dtype=torch.bool)

    def __init__(self, entries: list[str], *, slots: int, games_per_slot: int, n_agents: int, seat: int,
                 generator: torch.Generator) -> None:
        self.entries, self.slots, self.games_per_slot = entries, slots, games_per_slot
        self.n_agents, self.fixed_seat, self.generator = n_agents, seat, generator
        self.returns = np.zeros(len(entries))
        self.seen = np.zeros(len(entries))

    def draw_seats(self) -> None:
        """The learner's seat in every game this episode: the fixed seat, or one drawn uniformly per game."""
        b = self.slots * self.games_per_slot
        if self.fixed_seat >= 0:
            self.seat = torch.full((b,), self.fixed_seat, dtype=torch.long)
        else:
            self.seat = torch.randint(0, self.n_agents, (b,), generator=self.generator)

    def fold(self, entry: int, score: float) -> None:
        """Fold one episode's mean score with `entry` into its running return."""
        self.returns[entry] = running_return(self.returns[entry], score, bool(self.seen[entry]))
        self.seen[entry] = 1

    def observe(self, joint: torch.Tensor, state: State) -> None:
        """Nothing: these partners act from the observation alone."""


class PoolPartners(SlotPartners):
    """Per-episode assignment of pool entries to slots and of the learner to a seat in every game."""

    def __init__(self, pool: Pool, n_agents: int, *, games_per_slot: int, seat: int, prioritized: bool,
                 priority_alpha: float, generator: torch.Generator) -> None:
        super().__init__(pool.entries, slots=len(pool.entries), games_per_slot=games_per_slot, n_agents=n_agents,
                         seat=seat, generator=generator)
        self.pool = pool
        self.prioritized, self.priority_alpha = prioritized, priority_alpha
        self.draw()

    def draw(self) -> None:
        """Draw each slot's entry (every entry once, or MEP's p ∝ rank(1 / R̄)^α) and the learner's seats."""
        e = self.slots
        if self.prioritized and self.seen.all():
            ranks = np.argsort(np.argsort(-self.returns)) + 1  # rank 1 = best-returning entry
            weights = torch.tensor(ranks.astype(np.float64) ** self.priority_alpha)
            self.entry = torch.multinomial(weights, e, replacement=True, generator=self.generator)
        else:
            self.entry = torch.randperm(e, generator=self.generator)  # every entry once: uniform and balanced
        self.draw_seats()

    def act(self, obs: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """Sampled actions (B, A) of every slot's partner team at every seat (the learner's get overwritten)."""
        by_slot = obs.reshape(self.slots, -1, self.n_agents, obs.shape[-1])
        return pool_actions(self.pool.actors, self.entry, by_slot, generator).reshape(-1, self.n_agents)

    def record(self, scores: np.ndarray, played: np.ndarray | None = None) -> None:
        """Fold finished-episode scores (B,) of the `played` slots into each entry's EMA (for prioritized sampling)."""
        per_slot = np.asarray(scores).reshape(self.slots, -1).mean(axis=1)
        for slot, entry in enumerate(self.entry.tolist()):
            if played is None or played[slot]:
                self.fold(entry, per_slot[slot])

    def state_dict(self) -> dict[str, Any]:
        return {"entry": self.entry, "seat": self.seat, "returns": self.returns, "seen": self.seen}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.entry, self.seat = state["entry"], state["seat"]
        self.returns, self.seen = state["returns"], state["seen"]


class GammaPartners(SlotPartners):
    """Decoded partners for a best response: one z ~ N(0, I) per partner seat of every game, held per episode.

    `entry` (slots,) is -1 for a slot of decoded partners, or the index of the `pool` team that fills it (a
    `pool_mix` fraction of the slots, drawn per episode). Its entries are the decoded partners, then the pool's.
    """

    def __init__(self, decoder: StackedMLP, z_dim: int, *, slots: int, games_per_slot: int, n_agents: int,
                 seat: int, generator: torch.Generator, pool: Pool | None = None, pool_mix: float = 0.0) -> None:
        if pool_mix > 0 and pool is None:
            raise ValueError("pool_mix > 0 needs the pool's actors")
        entries = ["gamma:z~N(0,I)"] + (pool.entries if pool is not None and pool_mix > 0 else [])
        super().__init__(entries, slots=slots, games_per_slot=games_per_slot, n_agents=n_agents, seat=seat,
                         generator=generator)
        self.decoder, self.z_dim = decoder, z_dim
        self.pool, self.pool_mix = pool, pool_mix
        self.draw()

    def draw(self) -> None:
        """A new episode: a z per game and seat, the learner's seats, and which slots play pool teams."""
        b = self.slots * self.games_per_slot
        self.z = torch.randn(b, self.n_agents, self.z_dim, generator=self.generator)
        self.draw_seats()
        self.entry = torch.full((self.slots,), -1, dtype=torch.long)
        if self.pool_mix > 0 and self.pool is not None:
            teams = self.pool.actors.members // self.n_agents
            is_pool = torch.rand(self.slots, generator=self.generator) < self.pool_mix
            picks = torch.randint(0, teams, (self.slots,), generator=self.generator)
            self.entry = torch.where(is_pool, picks, self.entry)

    def act(self, obs: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """Sampled actions (B, A) of every game's partners at every seat (the learner's get overwritten)."""
        a = self.n_agents
        probs = torch.softmax(decode_logits(self.decoder, obs, self.z), -1)  # (B, A, 6)
        actions = torch.multinomial(probs.reshape(-1, N_ACTIONS), 1, generator=generator).reshape(-1, a)
        pooled = self.entry >= 0
        if self.pool is not None and bool(pooled.any()):
            by_slot = obs.reshape(self.slots, -1, a, obs.shape[-1])[pooled]
            actions.view(self.slots, -1, a)[pooled] = pool_actions(self.pool.actors, self.entry[pooled], by_slot,
                                                                   generator)
        return actions

    def record(self, scores: np.ndarray, played: np.ndarray | None = None) -> None:
        """Fold finished-episode scores (B,) of the `played` slots into the EMA of decoded partners and pool teams."""
        per_slot = np.asarray(scores).reshape(self.slots, -1).mean(axis=1)
        kept = np.ones(self.slots, dtype=bool) if played is None else played
        index = self.entry.numpy() + 1  # 0 = decoded partners, e + 1 = pool team e
        for entry in np.unique(index[kept]):
            self.fold(int(entry), float(per_slot[(index == entry) & kept].mean()))

    def state_dict(self) -> dict[str, Any]:
        return {"z": self.z, "seat": self.seat, "entry": self.entry, "returns": self.returns, "seen": self.seen}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.z, self.seat, self.entry = state["z"], state["seat"], state["entry"]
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

    @property
    def warming(self) -> bool:
        return self.inner.warming

    @property
    def own(self) -> torch.Tensor:
        return self.inner.own


@dataclass
class LearnerCopy:
    """The learner's own actor as a partner (`SelfCopy`): bound once the trainer has built the actor.

    `context` is a steering teacher's `training.algorithms.steering.Steering` (its c_t per game), or None.
    """

    actors: StackedMLP | None = None
    context: Any = None

    def logits(self, rows: torch.Tensor, games: torch.Tensor) -> torch.Tensor:
        """(N, actions) logits of the learner's current weights on ego observations (N, F) of `games` (N,)."""
        if self.actors is None:
            raise RuntimeError("SelfCopy acted before the trainer bound the learner's actor (LearnerCopy.actors)")
        if self.context is not None:
            rows = torch.cat([rows, self.context.context[games]], dim=1)
        return self.actors(rows[None])[0]

    def act(self, obs: torch.Tensor, games: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """(G, A) actions sampled from the learner's current weights at every seat of `games` (G,) of obs (B, A, F)."""
        a = obs.shape[1]
        with torch.no_grad():
            logits = self.logits(obs[games].reshape(-1, obs.shape[-1]), games.repeat_interleave(a))
        return torch.multinomial(torch.softmax(logits, -1), 1, generator=generator).reshape(-1, a)


class RandomWarmup(_Wrapper):
    """Uniformly random partners for the first `env_steps` of training, then `inner` (`--warmup-env-steps`).

    A named extra variant outside the paper (docs/partners.md). A learner that meets competent partners
    before it can cook learns to keep out of their way and never takes up the task; with random partners
    it must do the whole task itself, as a self-play team does at the start. With a `learner`
    (`--warmup-partners self`) the warm-up's partners are the learner's own current weights instead: self-play
    first. The switch happens at the first episode that starts after `env_steps`, so no episode mixes the two
    (a resumed run starts fresh episodes, and so decides again). Warm-up episodes are not recorded into the
    inner partners' returns (MEP's prioritized sampling ranks the real partners only).
    """

    def __init__(self, inner: Partners, env_steps: int, n_agents: int, games: int,
                 learner: LearnerCopy | None = None) -> None:
        if env_steps < 0:
            raise ValueError(f"--warmup-env-steps {env_steps}: must be >= 0")
        self.inner, self.env_steps, self.n_agents, self.games = inner, env_steps, n_agents, games
        self.learner = learner
        """With a learner, the warm-up's partners are its own current weights (`--warmup-partners self`)."""
        self._all = torch.arange(games)
        self.done = 0
        """Env-steps played so far (warm-up or not)."""
        self._warming = env_steps > 0

    @property
    def warming(self) -> bool:
        return self._warming

    def draw(self) -> None:
        self._warming = self.done < self.env_steps
        self.inner.draw()

    def act(self, obs: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        self.done += self.games
        if self.warming:
            if self.learner is not None:
                return self.learner.act(obs, self._all, generator)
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
        self._warming = self.done < self.env_steps  # the resumed run's games start a new episode


def drawn_slots(slots: int, count: int, generator: torch.Generator) -> torch.Tensor:
    """(slots,) bool: `count` of the slots, drawn uniformly with `generator` (one `randperm`, as before)."""
    chosen = torch.zeros(slots, dtype=torch.bool)
    chosen[torch.randperm(slots, generator=generator)[:count]] = True
    return chosen


class MixedPool(_Wrapper):
    """The teams of a second `pool` at every partner seat of a `share` of the slots, `inner`'s partners elsewhere.

    A named extra variant outside the paper (`--mix-pool-run RUN --mix-pool-share F`, docs/partners.md): a
    method's learner also meets partners of other conventions, such as HSP's hidden-utility teams. Each episode
    `scripted_slot_count(share, slots)` slots, drawn uniformly with the training generator, each play one team of
    the pool, drawn uniformly; the learner keeps the seat `inner` drew. Their scores go into those teams' own
    running returns, never into the inner partners' (MEP's prioritized sampling ranks the method's entries only).
    """

    def __init__(self, inner: Partners, pool: Pool, share: float, *, n_agents: int, games_per_slot: int,
                 generator: torch.Generator) -> None:
        if not 0 < share <= 1:
            raise ValueError(f"--mix-pool-share {share}: must be in (0, 1] (the fraction of slots the pool plays)")
        self.inner, self.pool, self.n_agents, self.generator = inner, pool, n_agents, generator
        self.games_per_slot = games_per_slot
        self.count = scripted_slot_count(share, inner.slots)
        self.returns, self.seen = np.zeros(len(pool.entries)), np.zeros(len(pool.entries))
        self._start_episode()

    @property
    def entries(self) -> list[str]:
        return [*self.inner.entries, *(f"mixed:{entry}" for entry in self.pool.entries)]

    @property
    def own(self) -> torch.Tensor:
        return self.inner.own & ~self.mixed

    def draw(self) -> None:
        self.inner.draw()
        self._start_episode()

    def _start_episode(self) -> None:
        self.mixed = drawn_slots(self.slots, self.count, self.generator)
        """(slots,) bool: the slots playing the second pool's teams this episode."""
        self.team = torch.randint(0, len(self.pool.entries), (self.count,), generator=self.generator)
        """The pool team of each mixed slot, in slot order."""

    def act(self, obs: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        actions = self.inner.act(obs, generator).reshape(self.slots, -1, self.n_agents).clone()
        by_slot = obs.reshape(self.slots, -1, self.n_agents, obs.shape[-1])
        slots = torch.nonzero(self.mixed)[:, 0]
        actions[slots] = pool_actions(self.pool.actors, self.team, by_slot[slots], generator).to(actions.dtype)
        return actions.reshape(-1, self.n_agents)

    def observe(self, joint: torch.Tensor, state: State) -> None:
        self.inner.observe(joint, state)

    def record(self, scores: np.ndarray, played: np.ndarray | None = None) -> None:
        per_slot = np.asarray(scores).reshape(self.slots, -1).mean(axis=1)
        played = np.ones(self.slots, dtype=bool) if played is None else played
        for slot, team in zip(torch.nonzero(self.mixed)[:, 0].tolist(), self.team.tolist(), strict=True):
            if played[slot]:
                self.returns[team] = running_return(self.returns[team], per_slot[slot], bool(self.seen[team]))
                self.seen[team] = 1
        self.inner.record(scores, played & ~self.mixed.numpy())

    def state_dict(self) -> dict[str, Any]:
        return {"inner": self.inner.state_dict(), "mixed": self.mixed, "mixed_team": self.team,
                "mixed_returns": self.returns, "mixed_seen": self.seen}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.inner.load_state_dict(state["inner"])
        self.mixed, self.team = state["mixed"], state["mixed_team"]
        self.returns, self.seen = state["mixed_returns"], state["mixed_seen"]


class SelfCopy(_Wrapper):
    """The learner's current weights at every partner seat of a `share` of the slots, `inner`'s partners elsewhere.

    A named extra variant outside the paper (`--self-play-share F`, docs/partners.md). In those slots the learner
    plays with copies of itself, as a self-play team does: nobody cooks unless it does, while the other slots are
    the method's partners. (On pipeline, measured, this alone does not make MEP's learner cook; self-play first,
    `RandomWarmup` with a learner, does.) The copies share the learner's weights at every step (no gradient flows
    through them; the learner trains at its own seat only). Each episode
    `scripted_slot_count(share, slots)` slots are drawn uniformly with the training generator; their scores stay
    out of the inner partners' running returns.
    """

    def __init__(self, inner: Partners, learner: LearnerCopy, share: float, *, n_agents: int, games_per_slot: int,
                 generator: torch.Generator) -> None:
        if not 0 < share <= 1:
            raise ValueError(f"--self-play-share {share}: must be in (0, 1] (the fraction of slots the learner's "
                             "copies play)")
        self.inner, self.learner, self.n_agents, self.generator = inner, learner, n_agents, generator
        self.games_per_slot = games_per_slot
        self.count = scripted_slot_count(share, inner.slots)
        self._start_episode()

    @property
    def entries(self) -> list[str]:
        return [*self.inner.entries, "self"]

    @property
    def own(self) -> torch.Tensor:
        return self.inner.own & ~self.copied

    def draw(self) -> None:
        self.inner.draw()
        self._start_episode()

    def _start_episode(self) -> None:
        self.copied = drawn_slots(self.slots, self.count, self.generator)
        """(slots,) bool: the slots whose partner seats the learner's copies play this episode."""

    def act(self, obs: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        actions = self.inner.act(obs, generator).clone()
        games = torch.nonzero(self.copied.repeat_interleave(self.games_per_slot))[:, 0]
        actions[games] = self.learner.act(obs, games, generator).to(actions.dtype)
        return actions

    def observe(self, joint: torch.Tensor, state: State) -> None:
        self.inner.observe(joint, state)

    def record(self, scores: np.ndarray, played: np.ndarray | None = None) -> None:
        played = np.ones(self.slots, dtype=bool) if played is None else played
        self.inner.record(scores, played & ~self.copied.numpy())

    def state_dict(self) -> dict[str, Any]:
        return {"inner": self.inner.state_dict(), "copied": self.copied}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.inner.load_state_dict(state["inner"])
        self.copied = state["copied"]


class PartnerNoise(_Wrapper):
    """`inner`'s partners, each partner's action replaced by a uniformly random one with probability `prob` a step.

    A named extra variant outside the paper (`--partner-noise P`, docs/partners.md): partners who now and then
    wander, wait or turn away, as people do, so that the learner meets a full hand-off counter, an onion left
    lying and a partner late to a pot, and does not learn to wait on a convention. Every partner seat of every
    slot is noised alike, whoever plays it; the draws come from the training generator after the inner partners'
    (so a checkpoint of that generator resumes them). Scores and running returns are the inner partners' own.
    """

    def __init__(self, inner: Partners, prob: float) -> None:
        if not 0 < prob <= 1:
            raise ValueError(f"--partner-noise {prob}: a probability in (0, 1] (0: the partners' own actions)")
        self.inner, self.prob = inner, prob

    def draw(self) -> None:
        self.inner.draw()

    def act(self, obs: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        actions = self.inner.act(obs, generator)
        noised = torch.rand(actions.shape, generator=generator) < self.prob
        random = torch.randint(0, N_ACTIONS, actions.shape, generator=generator, dtype=actions.dtype)
        return torch.where(noised, random, actions)

    def observe(self, joint: torch.Tensor, state: State) -> None:
        self.inner.observe(joint, state)

    def record(self, scores: np.ndarray, played: np.ndarray | None = None) -> None:
        self.inner.record(scores, played)

    def state_dict(self) -> dict[str, Any]:
        return self.inner.state_dict()

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.inner.load_state_dict(state)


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

    @property
    def own(self) -> torch.Tensor:
        return self.inner.own & ~self.scripted

    def draw(self) -> None:
        """A new episode: the inner partners' draw, then which slots play scripted agents and their seeds."""
        self.inner.draw()
        self._start_episode()

    def _start_episode(self) -> None:
        self.scripted = drawn_slots(self.slots, self.count, self.generator)
        """(slots,) bool: the slots playing scripted agents this episode."""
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
            self.returns = running_return(self.returns, mean, self.seen)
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
