"""MAPPO self-play for a population of K teams held as stacked weights: `python -m training.algorithms.mappo`.

CTDE: each seat of each team has its own actor on that seat's ego observation (`encode_vector`, no
seat index); each team has a centralized critic on the global state (`encode_global_vector`) with one
value head per seat. All K teams step together (team k plays its own `num_games` games), and all K*A
actors are one `StackedMLP`, so a forward pass serves the whole population. With `mep_lambda > 0`
every seat-i actor also gets MEP's population-entropy bonus -lambda * log max(mean_k pi_k(a|o), eps).

Reward: r_env of a step is the team total (every agent's sparse + shaped), the same for each agent;
intrinsic terms are per agent and never enter the logged score.

Horizon: episodes end by time limit at 400 steps and are **not bootstrapped**. The observations carry
t / horizon, so the time limit is part of the state and the horizon is a true terminal of that MDP;
bootstrapping from the (reset) next state would leak value across episodes.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch
import tyro

from agents.networks import StackedMLP
from overcooked.env import VectorEnv
from overcooked.layouts import get_layout
from overcooked.observe import global_vector_size, vector_size
from overcooked.rules import RulesConfig
from overcooked.state import State
from training.algorithms.hidden_utility import HiddenUtility, add_hidden_utility, event_names, sample_weights
from training.algorithms.influence import InfluenceConfig, InfluenceModel, labels_for
from training.algorithms.loop import Iteration, LoopPlan, train_loop
from training.algorithms.ppo import Population, PPOSettings, ValueNorm, adam, update
from training.algorithms.rollout import N_ACTIONS, EpisodeTracker, Observer, Rollout, TeamPlay, play, team_scores
from training.cli import run_cli
from training.tracking import write_config


@dataclass(frozen=True, kw_only=True)
class MappoConfig(PPOSettings):
    """MAPPO self-play of a population of teams."""

    layout: str = "forced_coordination"
    """Shipped layout name."""
    teams: int = 1
    """K teams trained side by side as stacked weights."""
    num_games: int = 32
    """Games per team per rollout."""
    mep_lambda: float = 0.0
    """Population-entropy bonus weight (MEP); 0 trains plain self-play."""
    mep_eps: float = 1e-8
    mep_start: int = 0
    """Env-steps per team before the diversity bonus starts (the paper switches it on after its first
    round-robin cycle of 5M env-steps per team; 0: from the first update)."""
    run_dir: str = "runs/mappo"
    """Checkpoints, config.json and metrics.csv go here."""
    snapshot_every: int = 10
    """Updates between weight snapshots kept for FCP (initial and final are always kept)."""
    influence_lambda: float = 0.0
    """IBTS influence-shaping weight λ_inf (paper: 5.0); 0 disables the influence predictors."""
    influence_baseline: Literal["classifier", "marginal"] = "classifier"
    """What q_{i→j} is compared with: classifier (ω_j, the paper) or marginal (sum_a π^i(a|o) q_{i→j}(a))."""
    influence_k: int = 4
    """Look-ahead K of the collaborative event label [steps]."""
    shaping_after_score: float = 0.0
    """Hold each team's intrinsic rewards (λ_inf r_inf, λ_div r_div, the hidden utility) at 0 until a rollout's finished
    episodes of that team average this score (sparse + shaped: one soup, onions to delivery, is 37), then keep
    them on; ω and q train from the start either way. 0: always on, the paper (docs/ibts.md, PL-3)."""
    hidden_utility: float = 0.0
    """HSP-style hidden utilities (`training.algorithms.hidden_utility`): every team draws weights over the engine's
    events (the soup chain's steps, hand-offs by item and by counter cell) from the seed, at this scale, and each agent
    earns r_env plus its own events weighted so, gated by `shaping_after_score` as the other intrinsic rewards
    are; 0 disables them (every pool of the paper's methods)."""
    reseed_dead_at: float = 0.0
    """Pool health: once this share of the budget is spent, every team whose last rollout's episodes average below
    `reseed_below` starts again from fresh weights (a new seed) for the rest of it, once; 0: never (the paper)."""
    reseed_below: float = 20.0
    """The score a team must reach by `reseed_dead_at` to keep its weights (20: one soup delivered)."""
    reward_sharing: Literal["agent", "team"] = "agent"
    """Who earns an agent's intrinsic rewards (influence, diversity): agent (itself; every shipped pool)
    or team (every agent trains on its team's mean reward, the paper's reading in
    docs/paper-readings.md). r_env is shared either way."""

    @property
    def samples_per_update(self) -> int:
        return self.num_games * self.rollout_steps

    @property
    def updates(self) -> int:
        return max(1, self.total_env_steps // self.samples_per_update)


def build_population(config: MappoConfig, n_agents: int, obs_size: int, global_size: int) -> Population:
    torch.manual_seed(config.seed)
    members = config.teams * n_agents
    actors = StackedMLP(members, [obs_size, config.hidden, config.hidden, N_ACTIONS], out_gain=0.01)
    critics = StackedMLP(config.teams, [global_size, config.hidden, config.hidden, n_agents], out_gain=1.0)
    actors.to(config.device)
    critics.to(config.device)
    optimizer = adam([*actors.parameters(), *critics.parameters()], lr=config.lr, eps=1e-5)
    return Population(actors, critics, optimizer, ValueNorm(members, device=config.device))


RESEED_SEED_OFFSET = 7919
"""A re-seeded team's fresh weights come from the run's seed plus this (`reseed_teams`)."""


def reseed_teams(config: MappoConfig, pop: Population, teams: list[int], n_agents: int) -> None:
    """Give `teams` fresh weights: their actors' and critic's rows, Adam moments and value statistics.

    The fresh weights are those of a population built from `config.seed + RESEED_SEED_OFFSET`; the global torch
    generator is left as it was.
    """
    if not teams:
        return
    with torch.random.fork_rng(devices=[]):
        fresh = build_population(dataclasses.replace(config, seed=config.seed + RESEED_SEED_OFFSET), n_agents,
                                 pop.actors.sizes[0], pop.critics.sizes[0])
    members = [k * n_agents + a for k in teams for a in range(n_agents)]
    for net, new, rows in ((pop.actors, fresh.actors, members), (pop.critics, fresh.critics, teams)):
        for param, value in zip(net.parameters(), new.parameters(), strict=True):
            with torch.no_grad():
                param[rows] = value[rows]
            state = pop.optimizer.state.get(param, {})
            for moment in ("exp_avg", "exp_avg_sq"):
                if moment in state:
                    state[moment][rows] = 0.0
    pop.value_norm.reset(members)


def dead_teams(team_scores: list[list[float]], below: float) -> list[int]:
    """The teams whose finished episodes of the last rollout average below `below` (a team with none counts as dead).

    Examples:
        >>> dead_teams([[0.0, 3.0], [40.0], []], below=20.0)
        [0, 2]
    """
    return [k for k, scores in enumerate(team_scores) if not scores or float(np.mean(scores)) < below]


MEP_CHUNK_ROWS = 4096
"""Rows of one team's games per pass of `apply_mep_bonus` (each pass runs every member on every team's rows)."""


def mep_bonus(pop: Population, obs: torch.Tensor, actions: torch.Tensor, teams: int, n_agents: int,
              eps: float) -> torch.Tensor:
    """-log max(mean_k pi_k(a|o), eps) with pi_k the seat's actor of every team k, per member: (M, N).

    `obs` (M, N, F) and `actions` (M, N) are each member's inputs and actions (team-major members).
    """
    b, f = obs.shape[1], obs.shape[2]
    by_seat = obs.reshape(teams, n_agents, b, f).transpose(0, 1).reshape(n_agents, teams * b, f)
    taken = actions.reshape(teams, n_agents, b).transpose(0, 1).reshape(n_agents, teams * b)
    inputs = by_seat.unsqueeze(0).expand(teams, -1, -1, -1).reshape(teams * n_agents, teams * b, f)
    probs = torch.softmax(pop.actors(inputs), dim=-1)  # member (k, seat) on every team's seat obs
    picked = probs.gather(-1, taken.repeat(teams, 1).unsqueeze(-1)).squeeze(-1)
    mean = picked.reshape(teams, n_agents, teams * b).mean(dim=0)  # (A, K*B)
    bonus = -torch.log(mean.clamp(min=eps))
    return bonus.reshape(n_agents, teams, b).transpose(0, 1).reshape(teams * n_agents, b)


def apply_mep_bonus(config: MappoConfig, pop: Population, rollout: Rollout, n_agents: int,
                    shaped: torch.Tensor | None = None) -> None:
    """Add MEP's population-entropy bonus lambda * r_div to every member's rewards of the rollout.

    `shaped` (K,) bool: the teams that earn it (default all). The actors are those that played the rollout.
    """
    t, m, b = rollout.actions.shape
    chunk = max(1, MEP_CHUNK_ROWS // (config.teams * b))  # steps per pass: every member reads every team's games
    parts = []
    with torch.no_grad():
        for start in range(0, t, chunk):
            obs, actions = rollout.obs[start:start + chunk], rollout.actions[start:start + chunk]
            steps = obs.shape[0]
            flat = mep_bonus(pop, obs.transpose(0, 1).reshape(m, steps * b, -1),
                             actions.transpose(0, 1).reshape(m, steps * b), config.teams, n_agents, config.mep_eps)
            parts.append(flat.reshape(m, steps, b).transpose(0, 1))
    bonus = torch.cat(parts)
    if shaped is not None:
        bonus = bonus * shaped.to(torch.float32).repeat_interleave(n_agents)[:, None].to(bonus.device)
    rollout.rewards += config.mep_lambda * bonus


def collect(config: MappoConfig, env: VectorEnv, pop: Population, generator: torch.Generator,
            episodes: EpisodeTracker, timing: dict[str, float], observers: tuple[Observer, ...] = ()) -> Rollout:
    """Play `rollout_steps` steps of every team's games with the current actors (`training.algorithms.rollout.play`)."""
    layout = env.layout
    learner = TeamPlay(pop.actors, config.teams, layout.n_agents, env.num_games // config.teams, pop=pop,
                       obs_size=vector_size(layout), global_size=global_vector_size(layout), device=config.device)
    rollout = play(env, learner, config.rollout_steps, generator, episodes, observers=observers, timing=timing)
    rollout.team_scores = team_scores(rollout, config.teams)
    return rollout


def apply_influence(config: MappoConfig, influence: InfluenceModel, rollout: Rollout, n_agents: int,
                    generator: torch.Generator, pop: Population, shaped: torch.Tensor | None = None,
                    ) -> dict[str, float]:
    """Add λ_inf r_inf to the rollout's per-agent rewards, then train ω and q on it (IBTS stage 1).

    `shaped` (K,) bool: the teams whose rewards get r_inf (default all); ω and q train on every team.
    """
    t, m, b = rollout.rewards.shape
    k = config.teams
    glob = rollout.global_obs.transpose(0, 1).reshape(k, t * b, -1)
    actions = rollout.actions.reshape(t, k, n_agents, b).permute(1, 2, 0, 3).reshape(k, n_agents, t * b)
    assert rollout.effective is not None and rollout.ends is not None
    labels, valid = labels_for(rollout.effective, rollout.ends, k, config.influence_k)
    policy = None
    if config.influence_baseline == "marginal":
        with torch.no_grad():
            obs = rollout.obs.transpose(0, 1).reshape(m, t * b, -1)
            policy = torch.softmax(pop.actors(obs), -1).reshape(k, n_agents, t * b, N_ACTIONS)
    elif config.influence_baseline != "classifier":
        raise ValueError(f"--influence-baseline {config.influence_baseline!r}: use classifier or marginal")
    r_inf = influence.reward(glob, actions, valid, policy)  # (K, A, T*B)
    if shaped is not None:
        r_inf = r_inf * shaped.to(r_inf.dtype)[:, None, None]
    rollout.rewards += config.influence_lambda * r_inf.reshape(k, n_agents, t, b).permute(2, 0, 1, 3).reshape(t, m, b)
    logs = influence.fit(glob, actions, labels, valid, generator)
    mask = valid.unsqueeze(1).float()
    return {**logs, "influence_reward": float((r_inf * mask).sum() / mask.sum().clamp(min=1) / n_agents),
            "event_rate": float((labels * mask).sum() / mask.sum().clamp(min=1) / n_agents)}


def open_shaping_gate(gate: torch.Tensor, team_scores: list[list[float]], threshold: float) -> torch.Tensor:
    """`gate` (K,) or-ed with the teams whose finished episodes in this rollout average at least `threshold`."""
    reached = [bool(scores) and float(np.mean(scores)) >= threshold for scores in team_scores]
    return gate | torch.tensor(reached, dtype=torch.bool)


def team_columns(scores: list[list[float]]) -> dict[str, float]:
    """{score_team<k>: team k's mean finished-episode score in the rollout (nan if none finished)}, for metrics.csv."""
    return {f"score_team{k}": float(np.mean(team)) if team else float("nan") for k, team in enumerate(scores)}


def share_team_reward(rollout: Rollout, teams: int, n_agents: int) -> None:
    """Replace every agent's reward by its team's mean at that step (members are team-major)."""
    t, m, b = rollout.rewards.shape
    mean = rollout.rewards.reshape(t, teams, n_agents, b).mean(dim=2, keepdim=True)
    rollout.rewards = mean.expand(t, teams, n_agents, b).reshape(t, m, b).clone()


@dataclass
class Result:
    """What `train` returns."""

    run_dir: Path
    population: Population
    metrics: list[dict[str, float]]


_ENV_STATE = ("cell", "facing", "held", "counter", "pot_onions", "pot_tick", "t")
"""The `State` fields a checkpoint keeps, so a resumed run continues its games mid-episode."""


def save_snapshot(run_dir: Path, pop: Population, update_index: int, score: float,
                  team_scores: list[float] | None = None) -> None:
    """Keep the actors of this update (for FCP's initial / middle / final partners)."""
    folder = run_dir / "snapshots"
    folder.mkdir(exist_ok=True)
    torch.save({"actors": pop.actors.state_dict(), "update": update_index, "score": score,
                "team_scores": team_scores},
               folder / f"update_{update_index:05d}.pt")


class SelfPlay:
    """One MAPPO update of the population (`training.algorithms.loop.Algorithm`): rollout, MEP and IBTS rewards, PPO."""

    def __init__(self, config: MappoConfig, env: VectorEnv, pop: Population, generator: torch.Generator,
                 influence: InfluenceModel | None) -> None:
        self.config, self.env, self.pop, self.generator, self.influence = config, env, pop, generator, influence
        self.run_dir = Path(config.run_dir)
        self.episodes = EpisodeTracker.zeros(env.num_games)
        self.gated = bool(config.shaping_after_score)
        self.gate = torch.zeros(config.teams, dtype=torch.bool)
        """(K,) the teams whose intrinsic rewards are on (with `shaping_after_score`)."""
        self.team_scores: list[list[float]] = []
        """Each team's finished-episode scores in the last rollout (for its snapshot)."""
        self.hidden = (HiddenUtility(env.layout, sample_weights(env.layout, config.teams, config.seed,
                                                                config.hidden_utility), env.num_games)
                       if config.hidden_utility else None)
        """Each team's weights over the events and every game's hand-offs, with `hidden_utility`."""
        self.reseeded = False
        """Whether `reseed_dead_at` has been acted on (kept in the checkpoint's counters)."""

    def begin_run(self) -> None:
        layout = self.env.layout
        write_config(self.run_dir, self.config, seed=self.config.seed, layout_agents=layout.n_agents,
                     obs_encoder="vector", obs_size=vector_size(layout), rules=self.env.rules.to_dict())
        save_snapshot(self.run_dir, self.pop, 0, float("nan"))
        if self.hidden is not None:
            names = event_names(layout)
            weights = [dict(zip(names, team.tolist(), strict=True)) for team in self.hidden.weights]
            (self.run_dir / "hidden_utility.json").write_text(json.dumps({"teams": weights}, indent=1) + "\n")

    def iterate(self, env_steps: int, entropy: float) -> Iteration:
        config, gated, n_agents = self.config, self.gated, self.env.layout.n_agents
        timing = {"env": 0.0, "inference": 0.0}
        counters: dict[str, float] = {}
        reseeded = self.reseed(env_steps)
        if reseeded is not None:
            counters["reseeded"] = 1.0
        diversity = env_steps >= config.mep_start and (not gated or bool(self.gate.any()))
        hidden = self.hidden
        if hidden is not None:  # its weights are intrinsic rewards: gated as MEP's and IBTS's are
            hidden.begin(config.rollout_steps, self.gate.numpy() if gated else None)
        rollout = collect(config, self.env, self.pop, self.generator, self.episodes, timing,
                          observers=(hidden,) if hidden is not None else ())
        mid = time.perf_counter()
        hidden_columns = {}
        if hidden is not None:
            add_hidden_utility(rollout.rewards, hidden.rewards, config.teams)
            hidden_columns = {"hidden_reward": float(hidden.rewards.mean())}
        if config.mep_lambda and diversity:  # the gate as it stood while the rollout was played
            apply_mep_bonus(config, self.pop, rollout, n_agents, self.gate if gated else None)
        assert rollout.team_scores is not None
        self.team_scores = rollout.team_scores
        if gated:
            self.gate = open_shaping_gate(self.gate, rollout.team_scores, config.shaping_after_score)
            counters.update({f"shaping_on_{k}": float(on) for k, on in enumerate(self.gate.tolist())})
        shaping: dict[str, float] = {}
        if self.influence is not None:
            shaping = apply_influence(config, self.influence, rollout, n_agents, self.generator, self.pop,
                                      self.gate if gated else None)
        if config.reward_sharing == "team":
            share_team_reward(rollout, config.teams, n_agents)
        stats = {**update(config, self.pop, rollout, entropy, self.generator, n_agents, config.teams), **shaping}
        timing["update"] = time.perf_counter() - mid
        shaped = float(self.gate.sum()) if gated else float(config.teams)
        return Iteration(scores=rollout.scores, deliveries=rollout.deliveries,
                         columns={"entropy_coef": entropy, **stats, "shaped_teams": shaped, **hidden_columns,
                                  **team_columns(rollout.team_scores),
                                  **({"reseeded_teams": float(len(reseeded or []))} if config.reseed_dead_at else {})},
                         seconds=timing,
                         counters=counters)

    def reseed(self, env_steps: int) -> list[int] | None:
        """Once `reseed_dead_at` of the budget is spent, re-seed the teams that have not cooked (`dead_teams`).

        Returns the re-seeded teams (possibly none) at the update that decides, else None. The decision needs a
        finished episode of every team in the last rollout, so it waits for one (and a resumed run for a rollout).
        `reseed.json` records it.
        """
        config = self.config
        due = config.reseed_dead_at and env_steps >= config.reseed_dead_at * config.total_env_steps
        if not due or self.reseeded or not self.team_scores or not all(self.team_scores):
            return None
        dead = dead_teams(self.team_scores, config.reseed_below)
        reseed_teams(config, self.pop, dead, self.env.layout.n_agents)
        self.gate[dead] = False  # a fresh team earns its intrinsic rewards again only once it cooks
        self.reseeded = True
        means = [float(np.mean(t)) if t else None for t in self.team_scores]
        (self.run_dir / "reseed.json").write_text(json.dumps(
            {"env_steps": env_steps, "teams": dead, "scores": means, "below": config.reseed_below}) + "\n")
        return dead

    def after_update(self, update_index: int, row: dict[str, float], is_last: bool) -> None:
        if is_last or update_index % self.config.snapshot_every == 0:
            by_team = [float(np.mean(t)) if t else float("nan") for t in self.team_scores]
            save_snapshot(self.run_dir, self.pop, update_index, row["score"], by_team)

    def state_dict(self) -> dict[str, Any]:
        return {"env_state": {name: getattr(self.env.state, name) for name in _ENV_STATE},
                "episodes": (self.episodes.score, self.episodes.deliveries),
                "hand_offs": None if self.hidden is None else self.hidden.hand_offs.putter,
                "influence": None if self.influence is None else self.influence.state_dict()}

    def load_state_dict(self, payload: dict[str, Any]) -> None:
        self.env.state = State(**payload["env_state"])
        self.episodes.score, self.episodes.deliveries = payload["episodes"]
        if self.hidden is not None and payload.get("hand_offs") is not None:
            self.hidden.hand_offs.putter = payload["hand_offs"]
        if self.influence is not None and payload.get("influence"):
            self.influence.load_state_dict(payload["influence"])
        counters = payload["counters"]
        self.reseeded = bool(counters.get("reseeded", 0))
        self.gate = torch.tensor([bool(counters.get(f"shaping_on_{k}", 0)) for k in range(self.config.teams)])


def train(config: MappoConfig) -> Result:
    """Train (or resume, when `run_dir` holds a checkpoint) and return the population."""
    torch.set_num_threads(config.threads)
    if config.reward_sharing not in ("agent", "team"):
        raise ValueError(f"--reward-sharing {config.reward_sharing!r}: use agent or team")
    if not 0 <= config.reseed_dead_at < 1:
        raise ValueError(f"--reseed-dead-at {config.reseed_dead_at}: a share of the budget, 0 <= share < 1")
    if config.shaping_after_score < 0 or config.mep_start < 0:
        raise ValueError(f"--shaping-after-score {config.shaping_after_score} / --mep-start {config.mep_start}: "
                         "must be >= 0")
    if config.device.startswith("cuda") and not torch.cuda.is_available():
        raise ValueError(f"--device {config.device}: CUDA is not available on this machine")
    layout = get_layout(config.layout)
    env = VectorEnv(layout, config.num_games * config.teams, RulesConfig(), encoding="none")
    pop = build_population(config, layout.n_agents, vector_size(layout), global_vector_size(layout))
    generator = torch.Generator(device=config.device).manual_seed(config.seed)
    influence = (InfluenceModel(config.teams, layout.n_agents, global_vector_size(layout),
                                InfluenceConfig(horizon_k=config.influence_k), seed=config.seed)
                 if config.influence_lambda else None)
    plan = LoopPlan(Path(config.run_dir), config.updates, config.samples_per_update, teams=config.teams,
                    desc=f"{config.layout} x{config.teams}")
    metrics = train_loop(config, plan, pop, generator, SelfPlay(config, env, pop, generator, influence))
    return Result(run_dir=plan.run_dir, population=pop, metrics=metrics)


PRESETS = {
    "smoke": ("seconds on CPU; used by tests", MappoConfig(
        layout="cramped_room", num_games=4, rollout_steps=50, total_env_steps=800, hidden=16, minibatch=100,
        epochs=2, run_dir="runs/smoke", progress=False, checkpoint_every=1, snapshot_every=2, threads=1)),
    "study": ("2 CPU cores: compact inputs, 2x64 MLPs, lr 1e-3, 4 epochs of 1024-sample minibatches, "
              "entropy 0.1 -> 0.01 (cramped_room SP reaches ~330 in 1M steps)",
              MappoConfig()),
    "paper": ("the paper's Table 3 literally", MappoConfig(
        lr=1e-4, epochs=6, minibatch=1024, clip=0.15, gamma=0.99, gae_lambda=0.95, entropy_start=0.05,
        entropy_end=0.05, max_grad_norm=0.5, target_kl=0.025, num_games=64, rollout_steps=1024,
        total_env_steps=30_000_000)),
}


if __name__ == "__main__":
    sys.exit(run_cli(lambda: train(tyro.extras.overridable_config_cli(PRESETS))))
