"""The one rollout loop (`play`), the buffer it fills, and the running episode scores it reports.

Every trainer and data collector plays through `play`: MAPPO self-play, best responses and steering
teachers, the distillation's demonstrations, and the self-play datasets of GAMMA's VAE and IBTS's
predictor. What differs between them is who acts where (a `Learner`: `TeamPlay` for a population that
plays every seat of its teams' games, `SeatPlay` for one actor at one seat of every game beside
`Partners`), and what else watches each step (`Observer`s: the steering predictor, a dataset's
features). Rewards that depend on the whole rollout (MEP's bonus, IBTS's influence and steering terms)
are added afterwards by their own functions.

Shapes: T steps, M members that act (K*A actors of a self-play population, team-major; 1 for a best
response), C critics (K teams; 1 for a best response; 0 where nothing is valued), B games in the env,
Bm games per member, F actor inputs, G critic inputs.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal, Protocol

import numpy as np
import torch

from agents.networks import StackedMLP
from overcooked.enums import Action
from overcooked.env import Transition, VectorEnv
from overcooked.observe import encode_global_vector, encode_vector
from overcooked.rewards import Rewards
from overcooked.state import State

if TYPE_CHECKING:
    from training.algorithms.partners import Partners
    from training.algorithms.ppo import Population

N_ACTIONS = len(Action)
"""Size of every policy's action distribution (the six `Action`s)."""


@dataclass
class Rollout:
    """One rollout, preallocated by `empty` and filled one step at a time by `store`."""

    obs: torch.Tensor
    """(T, M, B, F) float32 actor inputs."""
    global_obs: torch.Tensor
    """(T, C, B, G) float32 critic inputs."""
    actions: torch.Tensor
    """(T, M, B) int64 sampled actions."""
    logp: torch.Tensor
    """(T, M, B) float32 log-probabilities of the sampled actions."""
    values: torch.Tensor
    """(T, M, B) float32 denormalised value estimates."""
    rewards: torch.Tensor
    """(T, M, B) float32 rewards, intrinsic terms included once they are added."""
    dones: torch.Tensor
    """(T, M, B) float32, 1.0 where the step ended its episode (nothing is bootstrapped across it)."""
    next_values: torch.Tensor
    """(M, B) denormalised values of the state after the last step."""
    scores: list[float]
    """Team scores of the episodes that finished in this rollout."""
    deliveries: list[float]
    """Soups delivered in those episodes."""
    team_scores: list[list[float]] | None = None
    """Finished-episode scores of each team (self-play populations only)."""
    effective: np.ndarray | None = None
    """(T, B, A) bool effective interacts (the events behind IBTS labels)."""
    ends: np.ndarray | None = None
    """(T, B) bool: the step ended its episode."""
    score_games: list[int] | None = None
    """The game (0..B-1) of each entry of `scores`."""
    warming: torch.Tensor | None = None
    """(T,) bool: the step's partners were a warm-up's random ones (`Partners.warming`)."""
    own: torch.Tensor | None = None
    """(T, B) bool: the step's partners in each game were the method's own, not strangers (`Partners.own`)."""

    @classmethod
    def empty(cls, steps: int, members: int, games: int, obs_size: int, critics: int, global_size: int, *,
              device: str = "cpu") -> Rollout:
        """Zeroed tensors for `steps` steps; `next_values` is set once the rollout is played."""
        def zeros(*shape: int, dtype: torch.dtype = torch.float32) -> torch.Tensor:
            return torch.zeros(shape, dtype=dtype, device=device)

        return cls(obs=zeros(steps, members, games, obs_size), global_obs=zeros(steps, critics, games, global_size),
                   actions=zeros(steps, members, games, dtype=torch.int64), logp=zeros(steps, members, games),
                   values=zeros(steps, members, games), rewards=zeros(steps, members, games),
                   dones=zeros(steps, members, games), next_values=zeros(members, games), scores=[], deliveries=[])

    def store(self, t: int, *, obs: torch.Tensor, global_obs: torch.Tensor | None, actions: torch.Tensor,
              logp: torch.Tensor, values: torch.Tensor | None, rewards: torch.Tensor, dones: torch.Tensor) -> None:
        """Write step `t`: each argument is one step of the field of its name, (M, B, ...) or (C, B, G).

        Without a critic `global_obs` and `values` are None, and their fields stay zero.
        """
        self.obs[t] = obs
        if global_obs is not None:
            self.global_obs[t] = global_obs
        self.actions[t] = actions
        self.logp[t] = logp
        if values is not None:
            self.values[t] = values
        self.rewards[t] = rewards
        self.dones[t] = dones


@dataclass
class EpisodeTracker:
    """Running team score and deliveries of every game, to report finished episodes."""

    score: np.ndarray
    """(B,) float64 team score of each game's episode so far."""
    deliveries: np.ndarray
    """(B,) float64 soups delivered in it."""

    @classmethod
    def zeros(cls, games: int) -> EpisodeTracker:
        return cls(np.zeros(games), np.zeros(games))

    def step(self, team_reward: np.ndarray, delivered: np.ndarray, ended: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Add one step of every game; return the score and deliveries (E,) of the E games that `ended`.

        Args:
            team_reward: (B,) the step's team reward.
            delivered: (B,) soups delivered in the step.
            ended: (B,) bool, the step ended the game's episode: its counts restart at 0.
        """
        self.score += team_reward
        self.deliveries += delivered
        finished = self.score[ended], self.deliveries[ended]
        self.score[ended] = 0
        self.deliveries[ended] = 0
        return finished


class Learner(Protocol):
    """Who acts at which seats in a rollout, what it sees, how its critic values that, and what it earns."""

    actors: StackedMLP
    """M members, each acting at one seat of each of its Bm games (`place` says where)."""
    members: int
    games: int
    """Bm, games per member."""
    actor_size: int
    critics: int
    critic_size: int
    """0 for a learner without a critic (a data collector)."""

    def actor_inputs(self, obs: torch.Tensor) -> torch.Tensor:
        """(M, Bm, F) actor inputs from every seat's ego observation (B, A, F) of the current state."""

    def critic_inputs(self, env: VectorEnv) -> torch.Tensor | None:
        """(C, Bm, G) critic inputs of the current state, or None without a critic."""

    def values(self, critic_inputs: torch.Tensor | None) -> torch.Tensor | None:
        """(M, Bm) denormalised values, or None without a critic."""

    def rewards(self, out: Transition, team: torch.Tensor) -> torch.Tensor:
        """(M, Bm) float32 rewards of the step; `team` (B,) is every game's team reward."""

    def spread(self, per_game: torch.Tensor) -> torch.Tensor:
        """(M, Bm): each member's view of a per-game quantity (B,), game by game as it plays them."""

    def place(self, actions: torch.Tensor, joint: torch.Tensor | None) -> torch.Tensor:
        """The joint actions (B, A): the learner's (M, Bm) at its cells of the partners' `joint` (None: no partners)."""


class Observer(Protocol):
    """Something that sees every step of a rollout: the steering predictor, a dataset's features."""

    def observe(self, before: State, joint: np.ndarray, out: Transition) -> None:
        """See the pre-step state, the joint actions (B, A) and the step's transition."""


class TeamPlay:
    """K teams of A seats, every seat played by its own actor: member k*A + a at seat a of team k's games.

    Team k's games are games k*Bm .. (k+1)*Bm - 1 of the env. With a `pop`ulation, team k's critic sees the
    global state (`encode_global_vector`) and gives one value per seat; without one nothing is valued (the
    self-play datasets of `training.algorithms.gamma` and `training.algorithms.predictor`). Every seat earns its team's
    reward.
    """

    def __init__(self, actors: StackedMLP, teams: int, n_agents: int, games: int, *,
                 pop: Population | None = None, obs_size: int = 0, global_size: int = 0, device: str = "cpu") -> None:
        self.actors, self.teams, self.n_agents, self.games = actors, teams, n_agents, games
        self.pop, self.device = pop, device
        self.members = teams * n_agents
        self.actor_size = obs_size
        self.critics, self.critic_size = (teams, global_size) if pop is not None else (0, 0)

    def actor_inputs(self, obs: torch.Tensor) -> torch.Tensor:
        return self._by_member(obs).to(self.device)

    def _by_member(self, x: torch.Tensor) -> torch.Tensor:
        """(K*Bm, A, ...) -> (K*A, Bm, ...): member k*A + a's row b is game k*Bm + b's seat a."""
        k, a = self.teams, self.n_agents
        return x.reshape(k, -1, a, *x.shape[2:]).transpose(1, 2).reshape(k * a, -1, *x.shape[2:])

    def critic_inputs(self, env: VectorEnv) -> torch.Tensor | None:
        if self.pop is None:
            return None
        glob = encode_global_vector(env.layout, env.state, env.rules)
        return torch.from_numpy(glob.reshape(self.teams, -1, glob.shape[-1])).to(self.device)

    def values(self, critic_inputs: torch.Tensor | None) -> torch.Tensor | None:
        if self.pop is None or critic_inputs is None:
            return None
        from training.algorithms.ppo import critic_values

        return self.pop.value_norm.denormalize(critic_values(self.pop, critic_inputs, self.n_agents))

    def rewards(self, out: Transition, team: torch.Tensor) -> torch.Tensor:
        return self.spread(team)

    def spread(self, per_game: torch.Tensor) -> torch.Tensor:
        k, a = self.teams, self.n_agents
        return per_game.reshape(k, 1, -1).expand(k, a, -1).reshape(k * a, -1).to(self.device)

    def place(self, actions: torch.Tensor, joint: torch.Tensor | None) -> torch.Tensor:
        if joint is not None:
            raise ValueError("a TeamPlay population plays every seat: it takes no partners")
        k, a = self.teams, self.n_agents
        return actions.cpu().reshape(k, a, -1).transpose(1, 2).reshape(-1, a)


class Context(Protocol):
    """Extra inputs of a steering teacher: c_t (B, C) of every game, as it stands before acting."""

    context: torch.Tensor

    @property
    def context_size(self) -> int: ...


class SeatPlay:
    """One actor at one seat of every game, the seat `partners` drew for it (`partners.seat`), partners elsewhere.

    Its input is its seat's ego observation, and a teacher's context c_t after it (`context`, the steering
    predictor). With a `pop`ulation, the critic sees the global state, the seat's one-hot and c_t. It earns
    the team reward, or with `reward = "own-shaping"` the sparse reward and its own seat's shaping only.
    """

    members = 1

    def __init__(self, actors: StackedMLP, partners: Partners, n_agents: int, games: int, *,
                 pop: Population | None = None, context: Context | None = None, obs_size: int = 0,
                 global_size: int = 0, reward: Literal["team", "own-shaping"] = "team") -> None:
        self.actors, self.partners, self.n_agents, self.games = actors, partners, n_agents, games
        self.pop, self.context, self.reward = pop, context, reward
        extra = context.context_size if context is not None else 0
        self.actor_size = obs_size + extra
        self.critics, self.critic_size = (1, global_size + n_agents + extra) if pop is not None else (0, 0)
        self._games = torch.arange(games)[None]

    def actor_inputs(self, obs: torch.Tensor) -> torch.Tensor:
        own = obs[self._games[0], self.partners.seat]
        return (torch.cat([own, self.context.context], dim=1) if self.context is not None else own)[None]

    def critic_inputs(self, env: VectorEnv) -> torch.Tensor | None:
        if self.pop is None:
            return None
        glob = torch.from_numpy(encode_global_vector(env.layout, env.state, env.rules))
        parts = [glob, torch.nn.functional.one_hot(self.partners.seat, self.n_agents).float()]
        return torch.cat(parts + ([self.context.context] if self.context is not None else []), dim=1)[None]

    def values(self, critic_inputs: torch.Tensor | None) -> torch.Tensor | None:
        if self.pop is None or critic_inputs is None:
            return None
        return self.pop.value_norm.denormalize(self.pop.critics(critic_inputs)[..., 0])

    def rewards(self, out: Transition, team: torch.Tensor) -> torch.Tensor:
        if self.reward == "team":
            return team[None]
        return torch.from_numpy(learner_reward(out.rewards, self.partners.seat.numpy()))[None]

    def spread(self, per_game: torch.Tensor) -> torch.Tensor:
        return per_game[None]

    def place(self, actions: torch.Tensor, joint: torch.Tensor | None) -> torch.Tensor:
        if joint is None:
            raise ValueError("a SeatPlay learner plays one seat of every game: it needs partners at the others")
        joint[self._games[0], self.partners.seat] = actions[0]
        return joint


def learner_reward(rewards: Rewards, seat: np.ndarray) -> np.ndarray:
    """(B,) float32: each game's sparse reward (every agent's) plus the shaped reward of the learner's seat only.

    Examples:
        >>> r = Rewards(sparse=np.array([[0, 20], [0, 0]]), shaped=np.array([[3, 5], [0, 3]]))
        >>> learner_reward(r, np.array([0, 0])).tolist()
        [23.0, 0.0]
    """
    games = np.arange(rewards.sparse.shape[0])
    return (rewards.sparse.sum(axis=1) + rewards.shaped[games, seat]).astype(np.float32)


@contextmanager
def one_thread() -> Iterator[None]:
    """Run torch's CPU ops on one intra-op thread inside the block, then restore the thread count.

    A rollout's forward passes are a few thousand rows each: a second thread saves almost nothing on a
    quiet machine and, spinning while it waits, costs a machine that runs anything else most of its speed
    (benchmarks.training, docs/methods.md).
    """
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)


def play(env: VectorEnv, learner: Learner, steps: int, generator: torch.Generator, episodes: EpisodeTracker, *,
         partners: Partners | None = None, observers: tuple[Observer, ...] = (),
         timing: dict[str, float] | None = None) -> Rollout:
    """Play `steps` steps of every game of `env`: the learner at its cells, `partners` at every other seat.

    Each step: every seat's ego observation, the learner's actions sampled from its actors (then the
    partners', from the same generator), the joint step, the partners and `observers` shown it, and the
    learner's rewards stored. When every game's episode ends at once (the partners' games start together),
    the partners record the scores and draw the next episode's partners and seats. `timing` gets the
    seconds spent in the env (`env`) and in the forward passes (`inference`).

    Without partners the learner must act at every seat (`TeamPlay`). It runs on one torch thread
    (`one_thread`), whatever the trainer's `threads`.
    """
    with one_thread():
        return _play(env, learner, steps, generator, episodes, partners, observers, timing)


def _play(env: VectorEnv, learner: Learner, steps: int, generator: torch.Generator, episodes: EpisodeTracker,
          partners: Partners | None, observers: tuple[Observer, ...], timing: dict[str, float] | None) -> Rollout:
    layout, b, a = env.layout, env.num_games, env.layout.n_agents
    m, games = learner.members, learner.games
    device = learner.actors.weights[0].device
    rollout = Rollout.empty(steps, m, games, learner.actor_size, learner.critics, learner.critic_size,
                            device=str(device))
    rollout.effective = np.zeros((steps, b, a), dtype=bool)
    rollout.ends = np.zeros((steps, b), dtype=bool)
    rollout.score_games, rollout.warming = [], torch.zeros(steps, dtype=torch.bool)
    rollout.own = torch.ones(steps, b, dtype=torch.bool)
    own = partners.own.repeat_interleave(b // partners.slots) if partners is not None else rollout.own[0]
    """(B,) whether each game's partners are the method's own this episode (they change only at a draw)."""
    timing = timing if timing is not None else {}
    timing.setdefault("env", 0.0)
    timing.setdefault("inference", 0.0)
    for t in range(steps):
        began = time.perf_counter()
        if partners is not None:
            rollout.warming[t] = partners.warming
            rollout.own[t] = own
        obs = torch.from_numpy(encode_vector(layout, env.state, env.rules))  # (B, A, F)
        inputs = learner.actor_inputs(obs)
        critic_inputs = learner.critic_inputs(env)
        mid = time.perf_counter()
        with torch.no_grad():
            logits = learner.actors(inputs)
            actions = torch.multinomial(torch.softmax(logits, -1).reshape(-1, N_ACTIONS), 1, generator=generator)
            actions = actions.reshape(logits.shape[:2])  # (M, Bm)
            logp = torch.log_softmax(logits, -1).gather(-1, actions.unsqueeze(-1)).squeeze(-1)
            values = learner.values(critic_inputs)
            joint = learner.place(actions, partners.act(obs, generator) if partners is not None else None)
        after = time.perf_counter()
        before, joint_np = env.state, joint.numpy()
        out = env.step(joint_np)
        if partners is not None:
            partners.observe(joint, env.state)
        for observer in observers:
            observer.observe(before, joint_np, out)
        done_at = time.perf_counter()
        team = out.rewards.team_total.astype(np.float32)  # (B,)
        scores, deliveries = episodes.step(team, out.events.soup_delivered.sum(axis=1), out.truncated)
        rollout.scores.extend(scores.tolist())
        rollout.deliveries.extend(deliveries.tolist())
        rollout.score_games.extend(np.flatnonzero(out.truncated).tolist())
        dones = learner.spread(torch.from_numpy(out.truncated.astype(np.float32))).to(device)
        rollout.store(t, obs=inputs, global_obs=critic_inputs, actions=actions, logp=logp, values=values,
                      rewards=learner.rewards(out, torch.from_numpy(team)), dones=dones)
        rollout.effective[t] = out.events.effective_interact
        rollout.ends[t] = out.truncated
        if partners is not None and out.truncated.all():
            partners.record(scores)
            partners.draw()  # a new episode: new partners and seats
            own = partners.own.repeat_interleave(b // partners.slots)
        timing["env"] += (mid - began) + (done_at - after)
        timing["inference"] += after - mid
    with torch.no_grad():
        next_values = learner.values(learner.critic_inputs(env))
    if next_values is not None:
        rollout.next_values = next_values
    return rollout


def team_scores(rollout: Rollout, teams: int) -> list[list[float]]:
    """The finished-episode scores of each of `teams` teams, whose games are consecutive equal blocks of the env."""
    assert rollout.score_games is not None and rollout.ends is not None
    per_team = rollout.ends.shape[1] // teams
    by_team: list[list[float]] = [[] for _ in range(teams)]
    for game, score in zip(rollout.score_games, rollout.scores, strict=True):
        by_team[game // per_team].append(score)
    return by_team


def episode_scores(rollout: Rollout) -> np.ndarray:
    """(B,) the score of every game's one finished episode, in game order (a rollout of exactly one horizon)."""
    assert rollout.score_games is not None
    scores = np.full(len(rollout.score_games), np.nan)
    scores[rollout.score_games] = rollout.scores
    return scores
