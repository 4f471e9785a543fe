r"""IBTS stage 3b: distil the seat teachers into one shared student and write the deployable bundle.

    python -m training.algorithms.distill --teacher runs/teacher/pipeline/seat0 --teacher runs/teacher/pipeline/seat1 \
        --out agents/zoo/pipeline/ibts

Every teacher plays its seat with pool partners (a pool team drawn uniformly per slot and episode, as
in its training; `--training-partners` adds the partners of its variant, `--training-shuffle` its counter
shuffle) and the frozen predictor giving c_t; each step records (o^i_t, c_t, pi_teacher(. | o, c)) into one
dataset. The student pi(a | o, c) has no seat input and is trained by cross-entropy on the teachers' action
distributions (soft targets: the same minimiser as the sampled actions, less noise). Each teacher's games are
split 0.9/0.1; the report gives the held-out accuracy (student argmax = teacher argmax) overall and per
teacher. The bundle (`agents.ibts`) = student + the teachers' predictor + S(m).
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
import tyro

from agents.checkpoints import save_policy
from agents.networks import StackedMLP
from agents.predictor import PREDICTOR_FILE
from overcooked.env import VectorEnv
from overcooked.layouts import get_layout
from overcooked.observe import vector_size
from overcooked.rules import RulesConfig
from training.algorithms.best_response import (
    BestResponseConfig,
    counter_shuffle,
    make_partners,
    outside_the_paper_by_seat,
    shown_run,
)
from training.algorithms.export import evaluate_partners, model_card_rows, outside_paragraph, policy_meta, with_unstuck
from training.algorithms.ppo import adam
from training.algorithms.rollout import N_ACTIONS, EpisodeTracker, SeatPlay, play
from training.algorithms.steering import Steering
from training.cli import run_cli

TRAINING_PARTNERS_NOTE = "the student distilled from its teachers' games with the partners they trained with"
"""The card's "Outside the paper" line of `--training-partners`."""
TRAINING_SHUFFLE_NOTE = "the student distilled from its teachers' games with their counter shuffle"
"""The card's "Outside the paper" line of `--training-shuffle`."""


@dataclass(frozen=True)
class DistillConfig:
    """Distil steering teachers into one student and write the IBTS bundle."""

    teacher: tyro.conf.UseAppendAction[list[str]] = field(default_factory=list)
    """Teacher run directories (training.algorithms.best_response --predictor), one per seat; repeat the flag."""
    out: str = "agents/zoo/ibts"
    """Bundle directory to write."""
    episodes: int = 4
    """Rollout rounds per teacher; each round plays pool-size * games_per_slot games of a full horizon."""
    hidden: int = 128
    """Width of the student's two hidden layers."""
    epochs: int = 30
    batch: int = 2048
    lr: float = 1e-3
    holdout: float = 0.1
    """Share of games held out for the accuracy report."""
    seed: int = 0
    threads: int = 2
    eval_episodes: int = 5
    """Evaluation episodes per partner and seat for meta.json and the card."""
    command: str = ""
    """The command that reproduces the bundle, recorded in the card."""
    unstuck: bool = False
    """Play the bundle with the unstuck rule (meta.json `unstuck`; `training.algorithms.export.with_unstuck`)."""
    training_partners: bool = False
    """Record each teacher's demonstrations with the partners it trained with after its warm-up: its variant's
    scripted, second-pool and noisy partners besides its pool's teams (not its own copies), so that the student
    sees the states those partners lead to. Off: its pool's teams alone (the paper)."""
    training_shuffle: bool = False
    """Record each teacher's demonstrations with the counter shuffle it trained with (`--counter-shuffle`), so that
    the student sees hand-offs on every cell as its teachers did. Off: items stay where they are put (the paper)."""


@dataclass
class Demonstrations:
    """Teacher data: inputs (N, F + C), teacher probabilities (N, 6), teacher index (N,), game id (N,)."""

    inputs: torch.Tensor
    probs: torch.Tensor
    teacher: torch.Tensor
    game: torch.Tensor


def load_teacher(run: Path) -> tuple[BestResponseConfig, StackedMLP, dict]:
    """A finished steering teacher: its config, actor and run info."""
    info = json.loads((run / "config.json").read_text())
    config = BestResponseConfig(**{k: v for k, v in info["config"].items()
                                   if k in {f.name for f in dataclasses.fields(BestResponseConfig)}})
    if not config.predictor:
        raise ValueError(f"{run}: not a steering teacher (trained without --predictor)")
    actor = StackedMLP.from_state_dict(torch.load(run / "checkpoint.pt", weights_only=False)["actors"])
    return config, actor.requires_grad_(False), info


def demonstrations(runs: list[Path], episodes: int, seed: int, training_partners: bool = False,
                   training_shuffle: bool = False) -> tuple[Demonstrations, BestResponseConfig]:
    """Roll out every teacher at its seat and record its inputs and distributions.

    Each teacher plays `episodes` whole episodes in one `training.algorithms.rollout.play`, its partners drawn (and
    their returns recorded) per episode as in its training: its pool's teams alone, or (`training_partners`)
    every partner it met after its warm-up but its own copies; with `training_shuffle`, under its counter shuffle.
    """
    parts: dict[str, list[torch.Tensor]] = {"inputs": [], "probs": [], "teacher": [], "game": []}
    first: BestResponseConfig | None = None
    games_so_far = 0
    for index, run in enumerate(runs):
        config, actor, info = load_teacher(run)
        first = first or config
        if (config.predictor, config.pool_run) != (first.predictor, first.pool_run):
            raise ValueError(f"{run}: teachers must share the pool and predictor of {runs[0]}")
        layout = get_layout(info["layout"])
        generator = torch.Generator().manual_seed(seed + index)
        if training_partners:  # what it met after the warm-up, less its own copies (no learner here)
            own = dataclasses.replace(config, warmup_env_steps=0, self_play_share=0.0)
        else:  # its pool: the method's own partners, no variant's
            own = dataclasses.replace(config, warmup_env_steps=0, scripted_partners="", scripted_mix=0.0,
                                      mix_pool_run="", mix_pool_share=0.0, self_play_share=0.0, partner_noise=0.0)
        partners = make_partners(own, layout, generator)
        shuffle = counter_shuffle(config, layout) if training_shuffle else None
        env = VectorEnv(layout, partners.slots * config.games_per_slot, encoding="none", shuffle=shuffle)
        steering = Steering(Path(config.predictor), layout, env.num_games, config.steer_delta)
        teacher = SeatPlay(actor, partners, layout.n_agents, env.num_games, context=steering,
                           obs_size=vector_size(layout))
        steps = episodes * env.rules.horizon
        rollout = play(env, teacher, steps, generator, EpisodeTracker.zeros(env.num_games), partners=partners,
                       observers=(steering,))
        inputs = rollout.obs[:, 0].reshape(steps * env.num_games, -1)  # step-major
        with torch.no_grad():
            parts["probs"].append(torch.softmax(actor(inputs[None])[0], -1))
        episode = torch.arange(steps).repeat_interleave(env.num_games) // env.rules.horizon
        parts["inputs"].append(inputs)
        parts["teacher"].append(torch.full((len(inputs),), index))
        parts["game"].append(games_so_far + episode * env.num_games + torch.arange(env.num_games).repeat(steps))
        games_so_far += episodes * env.num_games
    assert first is not None
    return Demonstrations(**{k: torch.cat(v) for k, v in parts.items()}), first


def fit_student(data: Demonstrations, config: DistillConfig) -> tuple[StackedMLP, dict]:
    """Cross-entropy on the teachers' distributions; returns the student and its held-out report."""
    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    game, teacher = data.game.numpy(), data.teacher.numpy()
    chosen = []
    for t in np.unique(teacher):  # every teacher's share of games, at least one each
        games = np.unique(game[teacher == t])
        chosen.extend(rng.choice(games, max(1, int(len(games) * config.holdout)), replace=False).tolist())
    held = torch.from_numpy(np.isin(game, chosen))
    train_index, test_index = torch.nonzero(~held)[:, 0], torch.nonzero(held)[:, 0]
    student = StackedMLP(1, [data.inputs.shape[1], config.hidden, config.hidden, N_ACTIONS], out_gain=0.01)
    optimizer = adam(student.parameters(), lr=config.lr)
    generator = torch.Generator().manual_seed(config.seed)
    losses = []
    for _ in range(config.epochs):
        order = train_index[torch.randperm(len(train_index), generator=generator)]
        total = 0.0
        for start in range(0, len(order), config.batch):
            batch = order[start : start + config.batch]
            logp = torch.log_softmax(student(data.inputs[batch][None])[0], -1)
            loss = -(data.probs[batch] * logp).sum(-1).mean()
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            total += loss.item() * len(batch)
        losses.append(total / max(len(order), 1))
    with torch.no_grad():
        agree = (student(data.inputs[test_index][None])[0].argmax(-1) == data.probs[test_index].argmax(-1)).float()
    by_teacher = {int(t): float(agree[data.teacher[test_index] == t].mean())
                  for t in torch.unique(data.teacher[test_index])}
    report = {"samples": int(len(data.game)), "train_loss": losses[-1] if losses else float("nan"),
              "heldout_accuracy": float(agree.mean()), "heldout_accuracy_by_teacher": by_teacher,
              "heldout_games": len(chosen)}
    return student.requires_grad_(False), report


def distill(config: DistillConfig) -> Path:
    """Collect, fit and write the bundle (with its evaluation); returns the bundle directory."""
    if not config.teacher:
        raise ValueError("give at least one --teacher run directory")
    torch.set_num_threads(config.threads)
    began = time.perf_counter()
    runs = [Path(t) for t in config.teacher]
    data, teacher_config = demonstrations(runs, config.episodes, config.seed, config.training_partners,
                                          config.training_shuffle)
    student, report = fit_student(data, config)
    predictor_dir = Path(teacher_config.predictor)
    predictor_meta = json.loads((predictor_dir / "predictor.json").read_text())
    layout = get_layout(predictor_meta["layout"])
    out = Path(config.out)
    out.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(predictor_dir / PREDICTOR_FILE, out / PREDICTOR_FILE)
    teachers: list[dict[str, Any]] = [
        json.loads((run / "done.json").read_text()) if (run / "done.json").exists() else {} for run in runs]
    meta = policy_meta(
        "ibts", layout, loader="ibts", preset="study", env_steps=sum(int(t.get("env_steps", 0)) for t in teachers),
        wall_time_s=sum(float(t.get("wall_time", 0.0)) for t in teachers),
        seeds={"train": teacher_config.seed, "team": 0},
        trained_horizons=[RulesConfig().horizon],  # `demonstrations` plays VectorEnv's default rules
        context_size=predictor_meta["shape"]["d_model"],
        predictor={"shape": predictor_meta["shape"], "quality": predictor_meta["quality"],
                   "pool_run": predictor_meta.get("pool_run"), "report": predictor_meta.get("report")},
        distillation={**report, "config": dataclasses.asdict(config), "wall_time_s": time.perf_counter() - began},
        teachers=[str(run) for run in runs],
        outside_the_paper=outside_the_paper_by_seat(
            [json.loads((run / "config.json").read_text())["config"] for run in runs])
        + ([TRAINING_PARTNERS_NOTE] if config.training_partners else [])
        + ([TRAINING_SHUFFLE_NOTE] if config.training_shuffle else []))
    member = student.member(0)
    if config.unstuck:
        meta = with_unstuck(meta)
    save_policy(out, {"any": member}, meta, card="(evaluating)\n", extra_files=(PREDICTOR_FILE,))
    meta["evaluation"] = {"episodes": config.eval_episodes,
                          "partners": evaluate_partners(out, layout.name, config.eval_episodes)}
    save_policy(out, {"any": member}, meta, card=_card(meta, config.command), extra_files=(PREDICTOR_FILE,))
    return out


def _card(meta: dict, command: str) -> str:
    d, p = meta["distillation"], meta["predictor"]["report"] or {}
    return f"""# IBTS on {meta['layout']} ({meta['n_agents']} agents)

The deployable IBTS policy: one shared student pi(a | o, c) distilled from {len(meta['teachers'])} steering
teachers (one per seat), plus the trajectory predictor that gives c_t from the last 20 steps of all
agents, plus the pool's quality scores S(m) = {[round(s, 2) for s in meta['predictor']['quality']]}.

- Pool: `{shown_run(meta['predictor']['pool_run'])}` (influence-shaped MAPPO with the diversity term).
- Predictor: test accuracy {p.get('test_accuracy', float('nan')):.3f} over {len(meta['predictor']['quality'])} teams.
- Teachers: {meta['env_steps']:,} env-steps in all, {meta['wall_time_s'] / 3600:.2f} h on 2 CPU cores.
- Student: {d['samples']:,} teacher steps, held-out accuracy {d['heldout_accuracy']:.3f} against the teachers
  ({', '.join(f'seat {k}: {v:.3f}' for k, v in d['heldout_accuracy_by_teacher'].items())}).

{outside_paragraph(meta)}
Reproduce: `{command or 'see meta.json'}`

Evaluation ({meta['evaluation']['episodes']} episodes per row; score = all sparse + shaped rewards):

| partner | this policy's seat | score | deliveries |
|---|---|---|---|
{model_card_rows(meta)}
"""


def main(config: DistillConfig) -> int:
    sys.stderr.write(f"{distill(config)}\n")
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(lambda: main(tyro.cli(DistillConfig))))
