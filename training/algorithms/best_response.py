"""Best responses to a frozen partner pool (FCP, MEP stage 2): `python -m training.algorithms.best_response`.

The learner is one seat-agnostic actor (ego-first vector observations, no seat index) that plays a
seat drawn uniformly per game and episode; the other seats are filled from one partner team of the
pool. Games are grouped in `slots` of `games_per_slot`; each slot holds one pool entry for an episode
(uniformly drawn, or with MEP's prioritized sampling p ∝ rank(1 / R̄)^α over an EMA of the learner's
returns with each entry), so all partner actors run as one stacked forward pass.

Pools:
* `fcp`: for every self-play team of `pool_run` below `pool_teams`, its initial, middle (the snapshot
  whose score is closest to half of the team's final score) and final weights.
* `mep`: the final actors of every team of an MEP population run (`training.algorithms.mappo --mep-lambda`).
* `gamma`: decoded partners of a GAMMA VAE (`training.algorithms.gamma`, `--gamma-vae`), one z ~ N(0, I) per partner
  seat and episode, in `pool_teams` slots; `--gamma-pool-mix` lets that fraction of the slots play
  teams of the MEP pool `pool_run` instead.

The critic sees the global state and the learner's seat one-hot. The horizon is not bootstrapped
(see `training.algorithms.mappo`).

Steering teachers (IBTS stage 3) are best responses with `--predictor`: a fixed `--seat`, the frozen
trajectory predictor stepping inside the rollout, the actor's input (o_t, c_t), the critic's (global,
seat, c_t), and the reward r_env + alpha * r_steer (`training.algorithms.steering`).

Named extra variants outside the paper (docs/partners.md): `--warmup-env-steps` (random partners first),
`--scripted-partners SPEC --scripted-mix F` (scripted agents in a fraction of the slots) and
`--mix-pool-run RUN --mix-pool-share F` (another pool's teams in a fraction of the slots) and `--self-play-share F`
(the learner's own copies in a fraction of the slots), on any method.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, NamedTuple

import torch
import tyro

from agents.checkpoints import load_actors
from agents.networks import StackedMLP
from overcooked.env import VectorEnv
from overcooked.layouts import Layout, get_layout
from overcooked.observe import global_vector_size, vector_size
from overcooked.rules import RulesConfig
from overcooked.state import CounterShuffle, RandomStarts, hand_off_counters
from training.algorithms.gamma import load_decoder
from training.algorithms.loop import CHECKPOINT_FILE, Iteration, LoopPlan, train_loop
from training.algorithms.partners import (
    GammaPartners,
    LearnerCopy,
    MixedPool,
    PartnerNoise,
    Partners,
    Pool,
    PoolPartners,
    RandomWarmup,
    ScriptedPartners,
    SelfCopy,
    check_scripted_flags,
)
from training.algorithms.ppo import Population, PPOSettings, ValueNorm, adam, update
from training.algorithms.rollout import N_ACTIONS, EpisodeTracker, Rollout, SeatPlay, play
from training.algorithms.steering import Steering
from training.cli import run_cli
from training.tracking import runs_root, write_config

Reward = Literal["team", "own-shaping"]
"""What the learner is trained on (`--reward`)."""


@dataclass(frozen=True, kw_only=True)
class PoolSettings:
    """Who the partners are: the method's pool, and how its teams are drawn into the slots."""

    pool_run: str
    """Population run directory (training.algorithms.mappo) whose teams form the pool."""
    method: str = "fcp"
    """fcp (initial/middle/final snapshots of self-play teams), mep (final MEP population), gamma
    (decoded partners of --gamma-vae) or bc (a behaviour-cloned human model: --pool-run is its policy
    directory, agents/zoo/<layout>/bc, in --pool-teams identical slots; Carroll et al.'s PPO_BC)."""
    pool_teams: int = 3
    """Teams of the pool run used as partners; the rest stay held out for evaluation (gamma: the slots)."""
    games_per_slot: int = 8
    """Games per partner slot; slots = pool size, so num_games = pool size * games_per_slot."""
    prioritized: bool = False
    """MEP's prioritized partner sampling instead of uniform."""
    priority_alpha: float = 1.0
    gamma_vae: str = ""
    """A GAMMA VAE directory (training.algorithms.gamma) whose decoder plays the partners of --method gamma."""
    gamma_pool_mix: float = 0.0
    """gamma: fraction of slots that play a team of the MEP pool pool_run instead, drawn per episode."""


@dataclass(frozen=True, kw_only=True)
class SteeringSettings:
    """IBTS stage 3, a steering teacher: its predictor and its steering reward (unused without `predictor`)."""

    predictor: str = ""
    """A trajectory predictor directory (training.algorithms.predictor): train a steering teacher (IBTS stage 3)."""
    steer_alpha: float = 0.5
    """alpha: weight of the steering reward."""
    steer_delta: int = 10
    """Delta: look-ahead of the steering reward [steps]."""
    steer_clamp: bool = True
    """r_steer = max(Q(h_t+Delta) - Q(h_t), 0) (the paper); --no-steer-clamp: the signed difference, which a
    belief swinging up and down does not pay (a named variant outside the paper, docs/partners.md)."""
    steer_in_warmup: bool = True
    """A teacher's steering reward counts while the warm-up's random partners play; --no-steer-in-warmup: only
    with the pool, whose teams the predictor knows (docs/partners.md: on pipeline it keeps the learner from
    learning the task with random partners)."""
    steer_with_strangers: bool = True
    """A teacher's steering reward counts in every slot; --no-steer-with-strangers: not in the slots whose partners
    are strangers to its pool (--mix-pool-run's teams, --scripted-partners, --self-play-share's copies), since the
    predictor knows the pool's teams only and Q there says nothing about the team (docs/partners.md)."""


@dataclass(frozen=True, kw_only=True)
class ExtraPartnerSettings:
    """Named extra variants outside the paper (docs/partners.md): other partners first, or in a share of the slots.

    Every default is the paper's: the method's partners only, from the first env-step to the last.
    """

    warmup_env_steps: int = 0
    """Play the first this many env-steps of the budget with uniformly random partners, then the method's own
    (a named extra variant outside the paper, `training.algorithms.partners.RandomWarmup`; docs/partners.md). 0: the
    paper's."""
    warmup_partners: Literal["random", "self"] = "random"
    """Who plays the warm-up's partner seats: uniformly random actions, or the learner's own current weights
    (self-play first, then the method's partners; `training.algorithms.partners.RandomWarmup`)."""
    scripted_partners: str = ""
    """An agent spec (agents.specs: greedy, persona:agreeable, ...) that plays every partner seat of a
    --scripted-mix of the slots (a named extra variant outside the paper, `partners.ScriptedPartners`;
    docs/partners.md). Empty: the paper's, the method's partners only."""
    scripted_mix: float = 0.0
    """Fraction of the slots that play --scripted-partners instead of the method's partners, drawn per episode
    (rounded half up, at least one slot); needs --scripted-partners."""
    mix_pool_run: str = ""
    """A population run (training.algorithms.mappo) whose final teams play every partner seat of a --mix-pool-share of
    the slots, such as HSP's hidden-utility pool, or the policy directory of a behaviour-cloned human model (the
    train split's `agents/zoo/<layout>/bc`), which then plays them (a named extra variant outside the paper,
    `training.algorithms.partners.MixedPool`; docs/partners.md). Several, separated by commas, join into one pool
    (say three HSP pools of different seeds). Empty: the method's partners only."""
    mix_pool_share: float = 0.0
    """Fraction of the slots that play --mix-pool-run's teams, drawn per episode (rounded half up, at least one)."""
    mix_pool_teams: int = 5
    """How many of each --mix-pool-run's teams are partners (its first ones); a bc model is one entry whatever this
    says."""
    self_play_share: float = 0.0
    """Fraction of the slots whose partner seats the learner's own current weights play, drawn per episode
    (rounded half up, at least one slot): it must cook there, as in self-play (a named extra variant outside the
    paper, `training.algorithms.partners.SelfCopy`; docs/partners.md). 0: the method's partners only."""
    partner_noise: float = 0.0
    """Replace each partner's action by a uniformly random one with this probability at every step, in every slot
    and after the warm-up (a named extra variant outside the paper, `training.algorithms.partners.PartnerNoise`;
    docs/partners.md). 0: the partners' own actions."""


# The fields stay flat (one CLI flag and one config.json key each), grouped by concern in the bases: PPO's, the pool,
# steering and the extra partners; the learner's own follow.
@dataclass(frozen=True, kw_only=True)
class BestResponseConfig(ExtraPartnerSettings, SteeringSettings, PoolSettings, PPOSettings):
    """Train one seat-agnostic actor against a frozen pool of partner teams."""

    total_env_steps: int = 5_000_000
    run_dir: str = "runs/br"
    seat: int = -1
    """The learner's seat; -1 draws one per game and episode (the seat-agnostic best response)."""
    reward: Reward = "team"
    """team: r_env, every agent's sparse + shaped reward (our reading of the paper); own-shaping: the team's
    sparse reward plus only the learner's own shaped reward (Carroll et al.'s convention, a named extra
    variant: a partner's potting no longer pays a learner that stands aside). Scores are team totals either way."""
    init_from: str = ""
    """A finished best response's run directory whose actor (and critic, where its checkpoint kept one) the learner
    starts from: a fresh run copies their weights, the inputs the source lacked (a teacher's c_t) start at zero, so
    the learner first ignores them (a named extra variant outside the paper, `warm_start`; docs/partners.md).
    A resumed run continues from its own checkpoint."""
    random_starts: float = 0.0
    """Start every episode from a randomised state: each hand, each pot and one hand-off counter per seat holds an
    item with this probability (`overcooked.state.RandomStarts`; a named extra variant outside the paper, so that
    the learner meets items where its partners never left them; docs/partners.md). 0: the paper's standard start."""
    counter_shuffle: float = 0.0
    """After every step, in each game with this probability, move one item lying on a hand-off counter to another
    empty hand-off counter that the same seats reach (`overcooked.state.CounterShuffle`; a named extra variant
    outside the paper, so that the learner finds hand-offs on every cell, not only where its pool puts them;
    docs/partners.md). 0: items stay where they were put."""


def mix_pool_runs(value: str) -> list[str]:
    """The runs a `--mix-pool-run` value names, separated by commas.

    Examples:
        >>> mix_pool_runs("runs/hsp0,runs/hsp1"), mix_pool_runs("")
        (['runs/hsp0', 'runs/hsp1'], [])
    """
    return [part.strip() for part in value.split(",") if part.strip()]


def shown_run(path: str | Path) -> str:
    """A run directory as a card names it: below the runs root where it lies there (`study/hsp_pool/pipeline`).

    Examples:
        >>> shown_run(runs_root() / "study" / "hsp_pool" / "pipeline"), shown_run("/elsewhere/run")
        ('study/hsp_pool/pipeline', '/elsewhere/run')
    """
    run, root = Path(path), runs_root()
    return run.relative_to(root).as_posix() if run.is_relative_to(root) else str(path)


def started_from(run: Path) -> str:
    """What a learner that starts from `run`'s weights (`--init-from`) started from, in a card's words."""
    done = run / "done.json"
    steps = json.loads(done.read_text()).get("env_steps") if done.exists() else None
    info = json.loads((run / "config.json").read_text()) if (run / "config.json").exists() else {}
    source = info.get("config", {}) if isinstance(info, dict) else {}
    if steps and source.get("warmup_env_steps", 0) >= source.get("total_env_steps", steps) > 0:
        who = "its own weights" if source.get("warmup_partners") == "self" else "uniformly random partners"
        return f"started from a warm-up of {steps:,} env-steps with {who} (`{shown_run(run)}`)"
    return f"started from the run `{shown_run(run)}`" + (f" ({steps:,} env-steps)" if steps else "")


def outside_the_paper(config: dict[str, Any]) -> list[str]:
    """How a best response's recorded config departs from the paper's recipe, in words (its model card's list).

    Examples:
        >>> for change in outside_the_paper({"warmup_env_steps": 2_000_000, "predictor": "p", "steer_alpha": 0.05}):
        ...     print(change)
        its first 2,000,000 env-steps with uniformly random partners
        steering weight alpha = 0.05 (the paper: 0.5)
        >>> outside_the_paper({"method": "mep", "pool_run": "runs/mep_pool/pipeline"})
        []
    """
    paper, out = BestResponseConfig(pool_run=""), []
    if config.get("warmup_env_steps"):
        who = "its own current weights" if config.get("warmup_partners") == "self" else "uniformly random partners"
        out.append(f"its first {config['warmup_env_steps']:,} env-steps with {who}")
        if config.get("predictor") and not config.get("steer_in_warmup", True):
            out.append("no steering reward while the warm-up's partners play")
    if config.get("predictor") and not config.get("steer_with_strangers", True):
        out.append("no steering reward in the slots of partners from outside the pool")
    if config.get("init_from"):
        out.append(started_from(Path(config["init_from"])))
    if config.get("predictor") and config.get("steer_alpha", paper.steer_alpha) != paper.steer_alpha:
        out.append(f"steering weight alpha = {config['steer_alpha']} (the paper: {paper.steer_alpha})")
    if config.get("predictor") and not config.get("steer_clamp", True):
        out.append("r_steer not clamped at 0")
    if config.get("reward", paper.reward) != paper.reward:
        out.append(f"reward {config['reward']!r} (the paper: the team's)")
    if config.get("scripted_partners"):
        out.append(f"{config.get('scripted_mix', 0.0):.0%} of its slots with `{config['scripted_partners']}`")
    if config.get("mix_pool_run"):
        runs = ", ".join(f"`{shown_run(run)}`" for run in mix_pool_runs(config["mix_pool_run"]))
        out.append(f"{config.get('mix_pool_share', 0.0):.0%} of its slots with the teams of {runs}")
    if config.get("self_play_share"):
        out.append(f"{config['self_play_share']:.0%} of its slots with copies of itself")
    if config.get("partner_noise"):
        out.append(f"each partner's action uniformly random with probability {config['partner_noise']}")
    if config.get("random_starts"):
        out.append(f"episodes start with items placed at random (probability {config['random_starts']})")
    if config.get("counter_shuffle"):
        out.append(f"items on hand-off counters moved to another free one (probability {config['counter_shuffle']} "
                   "a step)")
    return out


def outside_the_paper_by_seat(configs: list[dict[str, Any]]) -> list[str]:
    """`outside_the_paper` of one run per seat (IBTS's teachers, a per-seat policy), named by seat where they differ.

    Where every seat's run departs alike, the one list; else each seat's departures, prefixed with its seat.

    Examples:
        >>> outside_the_paper_by_seat([{"mix_pool_run": "runs/hsp", "mix_pool_share": 0.5}, {}])
        ['seat 0: 50% of its slots with the teams of `runs/hsp`']
    """
    changes = [outside_the_paper(config) for config in configs]
    if all(change == changes[0] for change in changes):
        return changes[0]
    return [f"seat {seat}: {change}" for seat, seat_changes in enumerate(changes) for change in seat_changes]


def warm_start(target: StackedMLP, source: dict[str, torch.Tensor], what: str) -> None:
    """Copy a single-member network's weights `source` (a state dict) into `target`.

    `target`'s first layer may take more inputs, at the end: their rows stay zero, so the copy first computes what
    the source did.

    Raises:
        ValueError: the networks differ in anything but the first layer's extra inputs (the message names it).
    """
    layers = len(target.weights)
    if sum(key.startswith("weights.") for key in source) != layers:
        raise ValueError(f"--init-from: the {what} has {layers} layers, the source a different number")
    with torch.no_grad():
        for i, (weight, bias) in enumerate(zip(target.weights, target.biases, strict=True)):
            given, given_bias = source[f"weights.{i}"], source[f"biases.{i}"]
            inputs = given.shape[1]
            if given.shape[0] != 1 or given.shape[2] != weight.shape[2] or inputs > weight.shape[1] or (
                    i > 0 and inputs != weight.shape[1]):
                raise ValueError(f"--init-from: the {what}'s layer {i} is {tuple(weight.shape)}, the source's "
                                 f"{tuple(given.shape)}")
            weight.zero_()
            weight[:, :inputs] = given
            bias.copy_(given_bias)


def _check_teams(run: Path, actors: dict[str, torch.Tensor], teams: int, n_agents: int) -> None:
    available = actors["weights.0"].shape[0] // n_agents
    if teams > available:
        raise ValueError(f"{run}: pool_teams={teams} but the run has {available} teams")


_LABEL_ORDER = {"initial": 0, "middle": 1, "final": 2}


def fcp_middle(snapshots: list[dict[str, Any]], team: int) -> int:
    """The index of a team's middle FCP partner among a run's snapshots, which are in update order.

    It is the snapshot between the first and the last whose score is closest to half the final score (the
    first such), or the last when there are only two.

    Examples:
        >>> snaps = [{"score": 0.0, "update": 0}, {"score": 40.0, "update": 10}, {"score": 90.0, "update": 20},
        ...          {"score": 100.0, "update": 30}]
        >>> fcp_middle(snaps, team=0)
        1
    """
    def score(snap: dict[str, Any]) -> float:
        by_team = snap.get("team_scores")  # older runs logged the population mean only
        return by_team[team] if by_team else snap["score"]

    if len(snapshots) < 3:
        return len(snapshots) - 1
    half = score(snapshots[-1]) / 2
    return min(range(1, len(snapshots) - 1), key=lambda i: abs(score(snapshots[i]) - half))


def _stacked_pool(sources: list[tuple[dict[str, torch.Tensor], str, int]], n_agents: int) -> Pool:
    """A pool of (actors state, label, team) sources, ordered initial < middle < final."""
    members: list[dict[str, torch.Tensor]] = []
    entries: list[str] = []
    for state, label, team in sorted(sources, key=lambda source: _LABEL_ORDER[source[1].split("@")[0]]):
        stacked = StackedMLP.from_state_dict(state)
        members.extend(stacked.member(team * n_agents + a) for a in range(n_agents))
        entries.append(f"team{team}:{label}")
    return Pool(StackedMLP.from_members(members).requires_grad_(False), entries)


def final_pool(run: Path, teams: int, n_agents: int) -> Pool:
    """The final actors of the first `teams` teams of a population run (MEP's partners)."""
    final = torch.load(run / "checkpoint.pt", weights_only=False)["actors"]
    _check_teams(run, final, teams, n_agents)
    return _stacked_pool([(final, "final", team) for team in range(teams)], n_agents)


def fcp_pool(run: Path, teams: int, n_agents: int) -> Pool:
    """Each of the first `teams` self-play teams at its initial, middle (`fcp_middle`) and final weights."""
    snaps = sorted((run / "snapshots").glob("update_*.pt"))
    if len(snaps) < 2:
        raise FileNotFoundError(f"{run}: FCP needs at least the initial and a later snapshot")
    loaded = [torch.load(p, weights_only=False) for p in snaps]
    _check_teams(run, loaded[0]["actors"], teams, n_agents)
    sources = []
    for team in range(teams):
        middle = loaded[fcp_middle(loaded, team)]
        sources += [(loaded[0]["actors"], "initial", team), (middle["actors"], f"middle@{middle['update']}", team),
                    (loaded[-1]["actors"], "final", team)]
    return _stacked_pool(sources, n_agents)


def load_pool(run: Path, method: str, teams: int, n_agents: int) -> Pool:
    """The partner pool `--method` names (`POOLS`) of a population run, or of a policy directory for bc."""
    if method not in POOLS:
        raise ValueError(f"unknown pool method {method!r}; use {', '.join(POOLS)}")
    return POOLS[method](run, teams, n_agents)


def is_policy_directory(path: Path) -> bool:
    """Whether a partner source is a policy directory (a bc model: meta.json), not a population run."""
    return (path / "meta.json").is_file()


def source_layout(path: Path) -> str:
    """The layout a partner source was made on: a policy directory's meta.json, or a population run's config.json."""
    if is_policy_directory(path):
        return json.loads((path / "meta.json").read_text())["layout"]
    return json.loads((path / "config.json").read_text())["config"]["layout"]


def bc_pool(directory: Path, copies: int, n_agents: int) -> Pool:
    """A behaviour-cloned human model (`training.algorithms.bc`) at every partner seat, in `copies` identical entries.

    The model was trained with the time features masked; zeroing their rows of its first layer masks them
    here too, so the pool's stacked forward pass sees what `agents.bc` feeds it. (The unstuck rule of
    `agents.bc` is not applied in training.)
    """
    meta, actors = load_actors(directory)
    if meta.get("method") not in ("bc", "hproxy"):
        raise ValueError(f"{directory}: method {meta.get('method')!r} is not a behaviour-cloned model")
    if meta.get("method") == "hproxy":
        raise ValueError(f"{directory}: hproxy is for evaluation only; train against the train split's bc")
    member = actors["any"].member(0)
    member["weight_0"][list(meta["encoder"]["masked"])] = 0.0
    pool = StackedMLP.from_members([member] * (copies * n_agents)).requires_grad_(False)
    return Pool(pool, [f"bc#{k}" for k in range(copies)])


def make_partners(config: BestResponseConfig, layout: Layout, generator: torch.Generator,
                  learner: LearnerCopy | None = None) -> Partners:
    """The partners a best response (or a teacher, or a distillation rollout) plays with.

    Wrappers, inside out: the method's partners, a second pool's teams in part of the slots, the scripted ones in
    part of the slots, the learner's copies in part of the slots (`learner`, bound by the trainer once its actor
    exists), the partners' action noise, then the warm-up.
    """
    check_scripted_flags(config.scripted_partners, config.scripted_mix)  # before any pool is loaded
    if bool(config.mix_pool_run) != bool(config.mix_pool_share):
        raise ValueError(f"--mix-pool-run {config.mix_pool_run!r} and --mix-pool-share {config.mix_pool_share} go "
                         "together: a population run and the fraction of slots its teams play")
    if config.method not in PARTNER_SOURCES:
        raise ValueError(f"--method {config.method!r}: partners come from one of {', '.join(PARTNER_SOURCES)}")
    partners = PARTNER_SOURCES[config.method](config, layout, generator)
    if config.mix_pool_run:
        pool = mixed_pool(config, layout)
        partners = MixedPool(partners, pool, config.mix_pool_share, n_agents=layout.n_agents,
                             games_per_slot=config.games_per_slot, generator=generator)
    if config.scripted_partners:  # plays the rules of `train`'s VectorEnv, the defaults
        partners = ScriptedPartners(partners, config.scripted_partners, config.scripted_mix, layout=layout,
                                    rules=RulesConfig(), games_per_slot=config.games_per_slot, generator=generator)
    if config.self_play_share:
        if learner is None:
            raise ValueError(f"--self-play-share {config.self_play_share}: only a trainer's own partners can hold "
                             "copies of its learner")
        partners = SelfCopy(partners, learner, config.self_play_share, n_agents=layout.n_agents,
                            games_per_slot=config.games_per_slot, generator=generator)
    if config.partner_noise:
        partners = PartnerNoise(partners, config.partner_noise)
    if config.warmup_env_steps:
        if config.warmup_partners == "self" and learner is None:
            raise ValueError("--warmup-partners self: only a trainer's own partners can hold copies of its learner")
        return RandomWarmup(partners, config.warmup_env_steps, layout.n_agents,
                            partners.slots * config.games_per_slot,
                            learner if config.warmup_partners == "self" else None)
    return partners


def mixed_pool(config: BestResponseConfig, layout: Layout) -> Pool:
    """`--mix-pool-run`'s partners: each run's first `mix_pool_teams` teams (a bc directory: one entry), in order.

    With several runs, each entry is named by its run's place in the list (`run1/team0:final`).
    """
    runs = [Path(run) for run in mix_pool_runs(config.mix_pool_run)]
    pools = []
    for run in runs:
        if (made_on := source_layout(run)) != layout.name:
            raise ValueError(f"--mix-pool-run {run}: made on {made_on!r}, the pool plays {layout.name!r}")
        pools.append(bc_pool(run, 1, layout.n_agents) if is_policy_directory(run) else
                     final_pool(run, config.mix_pool_teams, layout.n_agents))
    if len(pools) == 1:
        return pools[0]
    shapes = {run: [tuple(w.shape[1:]) for w in pool.actors.weights] for run, pool in zip(runs, pools, strict=True)}
    if len(set(map(tuple, shapes.values()))) > 1:
        raise ValueError("--mix-pool-run: its runs' networks differ in shape and cannot play as one pool: " +
                         "; ".join(f"{run}: {' -> '.join(str(s[0]) for s in shape)} -> {shape[-1][1]}"
                                   for run, shape in shapes.items()))
    members = [pool.actors.member(k) for pool in pools for k in range(pool.actors.members)]
    entries = [f"run{i}/{entry}" for i, pool in enumerate(pools) for entry in pool.entries]
    return Pool(StackedMLP.from_members(members).requires_grad_(False), entries)


def pool_partners(config: BestResponseConfig, layout: Layout, generator: torch.Generator) -> PoolPartners:
    """The frozen teams of the pool `--method` names (`POOLS`), one per slot and episode."""
    pool = load_pool(Path(config.pool_run), config.method, config.pool_teams, layout.n_agents)
    return PoolPartners(pool, layout.n_agents, games_per_slot=config.games_per_slot, seat=config.seat,
                        prioritized=config.prioritized, priority_alpha=config.priority_alpha, generator=generator)


def gamma_partners(config: BestResponseConfig, layout: Layout, generator: torch.Generator) -> GammaPartners:
    """The decoded partners of `--method gamma` (and MEP pool teams in a `gamma_pool_mix` of the slots)."""
    layout_name, n_agents = layout.name, layout.n_agents
    if not config.gamma_vae:
        raise ValueError("--method gamma needs --gamma-vae DIR (a VAE from training.algorithms.gamma)")
    if config.predictor:
        raise ValueError("--predictor (a steering teacher) plays pool teams, not --method gamma")
    decoder, meta = load_decoder(Path(config.gamma_vae), get_layout(layout_name))
    pool = load_pool(Path(config.pool_run), "mep", config.pool_teams, n_agents) if config.gamma_pool_mix > 0 else None
    return GammaPartners(decoder, meta["shape"]["z_dim"], slots=config.pool_teams,
                         games_per_slot=config.games_per_slot, n_agents=n_agents, seat=config.seat,
                         generator=generator, pool=pool, pool_mix=config.gamma_pool_mix)


POOLS: dict[str, Callable[[Path, int, int], Pool]] = {"fcp": fcp_pool, "mep": final_pool, "bc": bc_pool}
"""Pools of frozen partner teams by `--method`: (run or policy directory, teams, seats) -> pool."""
PARTNER_SOURCES: dict[str, Callable[[BestResponseConfig, Layout, torch.Generator], Partners]] = {
    **{method: pool_partners for method in POOLS}, "gamma": gamma_partners}
"""Where a best response's partners come from, by `--method`: a new kind of partner is one entry here."""


def collect(config: BestResponseConfig, env: VectorEnv, pop: Population, partners: Partners,
            generator: torch.Generator, episodes: EpisodeTracker, steering: Steering | None = None) -> Rollout:
    """Play `rollout_steps` steps of every game (`rollout.play`): the learner at its seat, partners elsewhere.

    A teacher's rewards are r_env + alpha * r_steer.
    """
    layout = env.layout
    learner = SeatPlay(pop.actors, partners, layout.n_agents, env.num_games, pop=pop, context=steering,
                       obs_size=vector_size(layout), global_size=global_vector_size(layout), reward=config.reward)
    if steering:
        steering.begin()
    rollout = play(env, learner, config.rollout_steps, generator, episodes, partners=partners,
                   observers=(steering,) if steering else ())
    if steering:
        add_steering(config, steering, rollout, env.rules.horizon)
    return rollout


def add_steering(config: BestResponseConfig, steering: Steering, rollout: Rollout, horizon: int) -> None:
    """Add alpha * r_steer of the rollout since `steering.begin()` to its rewards.

    With `--no-steer-in-warmup` the warm-up's steps earn none; with `--no-steer-with-strangers` neither do the games
    whose partners are not the pool's (`Partners.own`).
    """
    steer = steering.rewards(horizon, config.steer_clamp)
    if not config.steer_in_warmup and rollout.warming is not None:
        steer = steer * ~rollout.warming[:, None]
    if not config.steer_with_strangers and rollout.own is not None:
        steer = steer * rollout.own
    steering.last_mean = float(steer.mean())
    rollout.rewards += config.steer_alpha * steer[:, None]


class BestResponse:
    """One PPO update of the learner against its partners (`training.algorithms.loop.Algorithm`)."""

    def __init__(self, config: BestResponseConfig, env: VectorEnv, pop: Population, partners: Partners,
                 generator: torch.Generator, steering: Steering | None) -> None:
        self.config, self.env, self.pop, self.partners = config, env, pop, partners
        self.generator, self.steering = generator, steering
        self.episodes = EpisodeTracker.zeros(env.num_games)

    def begin_run(self) -> None:
        write_config(Path(self.config.run_dir), self.config, layout=self.env.layout.name,
                     pool_entries=self.partners.entries, rules=self.env.rules.to_dict())

    def iterate(self, env_steps: int, entropy: float) -> Iteration:
        rollout = collect(self.config, self.env, self.pop, self.partners, self.generator, self.episodes, self.steering)
        stats = update(self.config, self.pop, rollout, entropy, self.generator, n_agents=1, teams=1)
        steering = self.steering
        late = {"steer_reward": steering.last_mean, "predictor_seconds": steering.seconds} if steering else {}
        return Iteration(scores=rollout.scores, deliveries=rollout.deliveries, columns=stats, late_columns=late)

    def after_update(self, update_index: int, row: dict[str, float], is_last: bool) -> None:
        """Nothing: a best response keeps no snapshots."""

    def state_dict(self) -> dict[str, Any]:
        # The games themselves are not kept: a resumed best response starts fresh episodes.
        starts, shuffle = self.env.starts, self.env.shuffle
        return {"partners": self.partners.state_dict(),
                "steering": self.steering.state_dict() if self.steering else None,
                **({"starts": starts.state_dict()} if isinstance(starts, RandomStarts) else {}),
                **({"shuffle": shuffle.state_dict()} if isinstance(shuffle, CounterShuffle) else {})}

    def load_state_dict(self, payload: dict[str, Any]) -> None:
        self.partners.load_state_dict(payload["partners"])
        if self.steering:
            self.steering.load_state_dict(payload["steering"])
        if isinstance(self.env.shuffle, CounterShuffle) and "shuffle" in payload:
            self.env.shuffle.load_state_dict(payload["shuffle"])
        if isinstance(self.env.starts, RandomStarts) and "starts" in payload:
            self.env.starts.load_state_dict(payload["starts"])
            self.env.reset()  # the resumed run's fresh episodes start from the restored draws


class Result(NamedTuple):
    """What `train` returns (a tuple, so `run_dir, actors, metrics = train(config)` reads as before)."""

    run_dir: Path
    actors: StackedMLP
    metrics: list[dict[str, float]]


def start_sampler(config: BestResponseConfig, layout: Layout) -> RandomStarts | None:
    """`--random-starts`'s sampler, seeded from the run's seed apart from the training generator; None: standard."""
    if not config.random_starts:
        return None
    if not 0.0 < config.random_starts <= 1.0:
        raise ValueError(f"--random-starts {config.random_starts}: a probability, in (0, 1] (0: the standard start)")
    if config.scripted_partners:
        raise ValueError(f"--random-starts {config.random_starts} with --scripted-partners: scripted partners follow "
                         "their games from the standard start; use one or the other")
    return RandomStarts(layout, config.random_starts, cook_time=RulesConfig().cook_time, seed=config.seed + 7919)


def counter_shuffle(config: BestResponseConfig, layout: Layout) -> CounterShuffle | None:
    """`--counter-shuffle`'s mover, seeded from the run's seed apart from the training generator; None: off."""
    if not config.counter_shuffle:
        return None
    if not 0.0 < config.counter_shuffle <= 1.0:
        raise ValueError(f"--counter-shuffle {config.counter_shuffle}: a probability a step, in (0, 1] (0: off)")
    if not len(hand_off_counters(layout)):
        raise ValueError(f"--counter-shuffle {config.counter_shuffle}: {layout.name} has no hand-off counters")
    return CounterShuffle(layout, config.counter_shuffle, seed=config.seed + 104729)


def train(config: BestResponseConfig) -> Result:
    """Train the best response; resumes from `run_dir/checkpoint.pt` when present."""
    torch.set_num_threads(config.threads)
    if config.device != "cpu":
        raise ValueError(f"--device {config.device}: best responses run on the CPU only for now")
    layout = get_layout(source_layout(Path(config.pool_run)))
    if config.rollout_steps % RulesConfig().horizon and RulesConfig().horizon % config.rollout_steps:
        raise ValueError("rollout_steps must divide the horizon or be a multiple of it")
    a = layout.n_agents
    if config.seat >= a:
        raise ValueError(f"--seat {config.seat}: {layout.name} has seats 0..{a - 1} (or -1 for any seat)")
    if config.predictor and config.seat < 0:
        raise ValueError("--predictor (a steering teacher) needs a fixed --seat")
    generator = torch.Generator().manual_seed(config.seed)
    torch.manual_seed(config.seed)
    starts = start_sampler(config, layout)  # before any pool is loaded: a bad flag fails fast
    shuffle = counter_shuffle(config, layout)
    copy = LearnerCopy()
    partners = make_partners(config, layout, generator, copy)
    env = VectorEnv(layout, partners.slots * config.games_per_slot, encoding="none", starts=starts,
                    shuffle=shuffle)
    steering = Steering(Path(config.predictor), layout, env.num_games, config.steer_delta) if config.predictor else None
    context = steering.context_size if steering else 0
    actors = StackedMLP(1, [vector_size(layout) + context, config.hidden, config.hidden, N_ACTIONS], out_gain=0.01)
    critics = StackedMLP(1, [global_vector_size(layout) + a + context, config.hidden, config.hidden, 1])
    copy.actors, copy.context = actors, steering
    if config.init_from and not (Path(config.run_dir) / CHECKPOINT_FILE).exists():
        source = torch.load(Path(config.init_from) / CHECKPOINT_FILE, weights_only=False)
        warm_start(actors, source["actors"], "actor")
        if "critics" in source:  # an archived run keeps its actors only: the critic then starts fresh
            warm_start(critics, source["critics"], "critic")
    optimizer = adam([*actors.parameters(), *critics.parameters()], lr=config.lr, eps=1e-5)
    pop = Population(actors, critics, optimizer, ValueNorm(1))
    samples = env.num_games * config.rollout_steps
    plan = LoopPlan(Path(config.run_dir), max(1, config.total_env_steps // samples), samples,
                    desc=f"{config.method} BR")
    metrics = train_loop(config, plan, pop, generator, BestResponse(config, env, pop, partners, generator, steering))
    return Result(plan.run_dir, actors, metrics)


if __name__ == "__main__":
    sys.exit(run_cli(lambda: train(tyro.cli(BestResponseConfig))))
