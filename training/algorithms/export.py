r"""Export trained actors as deployable policy directories under `agents/zoo/`: `python -m training.algorithms.export`.

    python -m training.algorithms.export --run runs/sp/forced_coordination --team 0 --method sp \
        --out agents/zoo/forced_coordination/sp

A self-play team exports its per-seat actors (`seat0.`, `seat1.`, ...); a best response exports one
seat-agnostic actor (`any.`): which one a run holds, its config.json says (a best response names its
`pool_run`). `--method` is the label meta.json gives the policy (a `training.experiments.methods` name). The
directory gets meta.json (with held-out evaluation scores and the `agents.specs` loader that plays it),
the safetensors weights and a model card. meta.json's "trained_horizons" is the horizon the run's games had
(config.json's "rules"; runs written before it was recorded played `DEFAULT_TRAINED_HORIZONS`).
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
import tyro

from agents.checkpoints import DEFAULT_TRAINED_HORIZONS, save_policy
from agents.networks import StackedMLP
from overcooked.layouts import Layout, get_layout
from overcooked.observe import VECTOR_ENCODER_VERSION, vector_size
from training.algorithms.best_response import outside_the_paper, outside_the_paper_by_seat, shown_run
from training.cli import run_cli
from training.evaluate import evaluate


@dataclass(frozen=True)
class ExportConfig:
    """Write a policy directory from a training run."""

    out: str
    """Policy directory to write, e.g. agents/zoo/forced_coordination/sp."""
    run: str = ""
    """Run directory (holds config.json and checkpoint.pt)."""
    seat_run: tyro.conf.UseAppendAction[list[str]] = field(default_factory=list)
    """Instead of --run: one best response's run per seat, in seat order (repeat the flag). Seat s plays run s's
    learner, so each seat may have its own recipe, as IBTS's teachers do; the card names each run."""
    method: str = "sp"
    """The method that trained the run (`training.experiments.methods`: sp, fcp, mep, gamma, ppo_bc, ...): meta.json's
    label."""
    team: int = 0
    """Which team (self-play) or learner (best response) of the run to export."""
    episodes: int = 5
    """Evaluation episodes per partner for meta.json and the card."""
    command: str = ""
    """The command that reproduces the run, recorded in the card."""
    unstuck: bool = False
    """Play the policy with the unstuck rule (`agents.checkpoints.MLPPolicyAgent`; meta.json `unstuck`), as the
    study's zoo does (outside the paper); its card's evaluation is played with it too."""


UNSTUCK_NOTE = "plays with the unstuck rule (agents.checkpoints): never repeats an action while it stands stuck"
"""How a card lists the unstuck rule among its departures from the paper."""


def with_unstuck(meta: dict[str, Any]) -> dict[str, Any]:
    """The meta.json turning the unstuck rule on, and listing it on the card (`outside_the_paper`)."""
    changes = [change for change in meta.get("outside_the_paper") or [] if change != UNSTUCK_NOTE]
    return {**meta, "unstuck": True, "outside_the_paper": [*changes, UNSTUCK_NOTE]}


def run_actors(run: Path, team: int, n_agents: int) -> dict[str, dict[str, torch.Tensor]]:
    """The actors of one policy of a finished run: a self-play team's per-seat actors, or a best response's one.

    A best response's config.json names its `pool_run`; a population run's (`training.algorithms.mappo`) does not.
    """
    config = json.loads((run / "config.json").read_text())["config"]
    stacked = StackedMLP.from_state_dict(torch.load(run / "checkpoint.pt", weights_only=False)["actors"])
    if "pool_run" in config:
        if not 0 <= team < stacked.members:
            raise ValueError(f"{run}: learner {team}, but the best response has learners 0..{stacked.members - 1}")
        return {"any": stacked.member(team)}
    if not 0 <= team < stacked.members // n_agents:
        raise ValueError(f"{run}: team {team}, but the run has teams 0..{stacked.members // n_agents - 1}")
    return {f"seat{s}": stacked.member(team * n_agents + s) for s in range(n_agents)}


def policy_meta(method: str, layout: Layout, *, preset: str, env_steps: int | None, wall_time_s: float | None,
                seeds: dict[str, int], trained_horizons: list[int], loader: str = "mlp",
                **extra: Any) -> dict[str, Any]:
    """A policy directory's meta.json, less the evaluation (and the actors and digests `save_policy` adds).

    `loader` is the `agents.specs` loader that plays it. `extra` entries (the training config, a bundle's
    predictor, ...) go before "trained_horizons".
    """
    return {"method": method, "loader": loader, "layout": layout.name, "n_agents": layout.n_agents,
            "encoder": {"name": "vector", "version": VECTOR_ENCODER_VERSION, "size": vector_size(layout)},
            "preset": preset, "env_steps": env_steps, "wall_time_s": wall_time_s, "seeds": seeds, **extra,
            "trained_horizons": trained_horizons}


def run_horizons(info: dict) -> list[int]:
    """The game horizons [steps] a run trained at, from its config.json.

    Examples:
        >>> run_horizons({"rules": {"horizon": 60}}), run_horizons({})
        ([60], [400])
    """
    rules = info.get("rules")
    return [int(rules["horizon"])] if rules else list(DEFAULT_TRAINED_HORIZONS)


def _run_files(run: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """A finished run's config.json and its done.json ({} before it finished)."""
    done = json.loads((run / "done.json").read_text()) if (run / "done.json").exists() else {}
    return json.loads((run / "config.json").read_text()), done


def _write(out: Path, actors: dict[str, dict[str, torch.Tensor]], meta: dict[str, Any], config: ExportConfig) -> Path:
    """Write the policy directory, evaluate it with its partners, then write it again with the card."""
    if config.unstuck:
        meta = with_unstuck(meta)
    save_policy(out, actors, meta, card="(evaluating)\n")
    meta["evaluation"] = {"episodes": config.episodes,
                          "partners": evaluate_partners(out, meta["layout"], config.episodes)}
    save_policy(out, actors, meta, card=_card(meta, config.command))
    return out


def export(config: ExportConfig) -> Path:
    if bool(config.run) == bool(config.seat_run):
        raise ValueError("give either --run or one --seat-run per seat")
    if config.seat_run:
        return export_per_seat(config)
    run = Path(config.run)
    info, done = _run_files(run)
    train_config = info["config"]
    layout = get_layout(train_config.get("layout") or info["layout"])  # best responses store it beside
    actors = run_actors(run, config.team, layout.n_agents)
    StackedMLP.from_members(list(actors.values()))  # shape check before anything is written
    meta = policy_meta(config.method, layout, preset=train_config.get("preset", "study"),
                       env_steps=done.get("env_steps"), wall_time_s=done.get("wall_time"),
                       seeds={"train": train_config["seed"], "team": config.team}, trained_horizons=run_horizons(info),
                       git_commit=info.get("git_commit"), train_config=train_config)
    if config.method != "sp":
        meta["outside_the_paper"] = outside_the_paper(train_config)
    if train_config.get("gamma_vae"):  # partners decoded from a GAMMA VAE
        meta["vae"] = _vae_summary(Path(train_config["gamma_vae"]))
    return _write(Path(config.out), actors, meta, config)


def export_per_seat(config: ExportConfig) -> Path:
    """A policy whose seat s is the learner of best response `config.seat_run[s]`, by that run's own recipe.

    A run may have trained at that seat only or at every seat. meta.json keeps each run's config, env-steps, wall
    time, seed and commit in seat order (`seats`); its top-level ones are seat 0's, its budget the runs' sum.
    """
    runs = [Path(run) for run in config.seat_run]
    infos, dones = zip(*(_run_files(run) for run in runs), strict=True)
    configs = [info["config"] for info in infos]
    layout = get_layout(configs[0].get("layout") or infos[0]["layout"])
    if len(runs) != layout.n_agents:
        raise ValueError(f"{layout.name} has {layout.n_agents} seats, but {len(runs)} --seat-run were given")
    if any("pool_run" not in c for c in configs):
        raise ValueError("every --seat-run must be a best response's run (training.algorithms.best_response)")
    if any(get_layout(c.get("layout") or i["layout"]).name != layout.name for c, i in zip(configs, infos, strict=True)):
        raise ValueError(f"the --seat-run runs were trained on different layouts: {[str(r) for r in runs]}")
    actors = {f"seat{s}": run_actors(run, config.team, layout.n_agents)["any"] for s, run in enumerate(runs)}
    StackedMLP.from_members(list(actors.values()))  # shape check before anything is written
    steps: list[int | None] = [d.get("env_steps") for d in dones]
    walls: list[float | None] = [d.get("wall_time") for d in dones]
    seats = [{"run": shown_run(run), "train_config": c, "env_steps": n, "wall_time_s": w, "seed": c["seed"],
              "git_commit": info.get("git_commit")}
             for run, c, n, w, info in zip(runs, configs, steps, walls, infos, strict=True)]
    meta = policy_meta(config.method, layout, preset=configs[0].get("preset", "study"),
                       env_steps=sum(n for n in steps if n is not None) if None not in steps else None,
                       wall_time_s=sum(w for w in walls if w is not None) if None not in walls else None,
                       seeds={"train": configs[0]["seed"], "team": config.team},
                       trained_horizons=sorted({h for info in infos for h in run_horizons(info)}),
                       git_commit=infos[0].get("git_commit"), train_config=configs[0], seats=seats)
    meta["outside_the_paper"] = ["one best response per seat, each with its own recipe",
                                 *outside_the_paper_by_seat(configs)]
    vaes = {c["gamma_vae"] for c in configs if c.get("gamma_vae")}
    if vaes:
        meta["vae"] = _vae_summary(Path(sorted(vaes)[0]))
    return _write(Path(config.out), actors, meta, config)


CARD_PARTNERS = ("itself", "greedy", "random")
"""The partners of a model card's evaluation table, in its order (`itself` is the policy at every seat)."""


def evaluate_partners(policy: Path, layout_name: str, episodes: int,
                      partners: tuple[str, ...] = CARD_PARTNERS) -> dict[str, list[dict[str, float]]]:
    """A policy directory's scores with each of `partners` (of `CARD_PARTNERS`) at every other seat, at every seat."""
    n_agents = get_layout(layout_name).n_agents
    scores = {}
    for name in partners:
        spec = str(policy) if name == "itself" else name
        by_seat = []
        for seat in range(n_agents):
            seats = [spec] * n_agents
            seats[seat] = str(policy)
            result = evaluate(layout_name, seats, episodes)
            by_seat.append({"seat": seat, "score_mean": result.score_mean, "score_std": result.score_std,
                            "deliveries_mean": result.deliveries_mean})
        scores[name] = by_seat
    return scores


def model_card_rows(meta: dict) -> str:
    """The evaluation table's rows of a model card."""
    return "\n".join(
        f"| {partner} | {r['seat']} | {r['score_mean']:.1f} ± {r['score_std']:.1f} | {r['deliveries_mean']:.1f} |"
        for partner, by_seat in meta["evaluation"]["partners"].items() for r in by_seat
    )


def _vae_summary(directory: Path) -> dict:
    """What a GAMMA best response's card says about the VAE its partners were decoded from."""
    vae = json.loads((directory / "vae.json").read_text())
    report = {key: value for key, value in vae["report"].items() if key != "history"}
    return {"dir": str(directory), "pool_run": vae["pool_run"], "shape": vae["shape"],
            "episodes_per_team": vae["config"]["episodes"], "chunk": vae["config"]["chunk"], "report": report}


def _vae_paragraph(meta: dict) -> str:
    if "vae" not in meta:
        return ""
    vae, held = meta["vae"], meta["vae"]["report"]["heldout"]
    mix = meta["train_config"].get("gamma_pool_mix", 0.0)
    return (f"\nPartners: decoded by a GAMMA VAE (`training.algorithms.gamma`, z {vae['shape']['z_dim']}-d, one z ~ "
            f"N(0, I) per "
            f"partner seat and episode{f', {mix:.0%} of the slots MEP pool teams' if mix else ''}) trained on "
            f"{vae['episodes_per_team']} self-play episodes of each team of `{shown_run(vae['pool_run'])}` in "
            f"{vae['chunk']}-step chunks; held-out action log-likelihood {held['logp']:.3f} per step "
            f"(untrained {vae['report']['untrained_heldout']['logp']:.3f}, z from the prior "
            f"{held['prior_logp']:.3f}), accuracy {held['accuracy']:.3f} "
            f"({held['accuracy_without_stay']:.3f} without STAY), KL {held['kl']:.2f} nats per chunk, "
            f"epoch {vae['report']['best_epoch']} of {vae['report']['epochs']}; the posterior mean tells the pool's "
            f"teams apart at {vae['report'].get('heldout_team_accuracy', float('nan')):.2f} (nearest centroid, "
            f"chance 1/{vae['report'].get('teams', '?')}).\n")


def made_by(meta: dict) -> str:
    """The card's first paragraph: which trainer made the policy, with what budget, seed and commit.

    A self-play team (`sp`) comes from `training.algorithms.mappo`; every other exported method is a best response's
    single actor, made by `training.algorithms.best_response` with the method its run was trained with.

    Examples:
        >>> config = {"hidden": 64, "method": "fcp", "pool_run": "runs/sp/pl"}
        >>> meta = {"method": "fcp", "env_steps": 1000, "wall_time_s": 360, "seeds": {"train": 0, "team": 0},
        ...         "git_commit": "abc", "train_config": config}
        >>> print(made_by(meta))
        Made by `training.algorithms.best_response --method fcp` (a PPO best response to partners from `runs/sp/pl`,
        compact vector observations, one 2x64 MLP actor for any seat), 1,000 env-steps, 0.10 h wall time on
        2 CPU cores, seed 0, git abc.
    """
    if meta.get("seats"):  # one best response per seat (`export_per_seat`)
        return "\n".join(f"Seat {s}: " + made_by({**meta, **seat, "seeds": {**meta["seeds"], "train": seat["seed"]},
                                                  "seats": None})
                         for s, seat in enumerate(meta["seats"]))
    config, hours = meta["train_config"], (meta["wall_time_s"] or 0) / 3600
    if meta["method"] == "sp":
        return (f"Made by `training.algorithms.mappo` (MAPPO, compact vector observations, 2x{config['hidden']} "
                f"MLP actors),\n{meta['env_steps'] or 0:,} env-steps per team, {hours:.2f} h wall time on 2 CPU cores "
                f"for the whole run\n({config.get('teams', 1)} team(s) trained together), seed\n"
                f"{meta['seeds']['train']}, team {meta['seeds']['team']}, git {meta['git_commit']}.")
    method = config.get("method", meta["method"])
    partners = f" to partners from `{shown_run(config['pool_run'])}`" if config.get("pool_run") else ""
    where = f"trained at seat {config['seat']}" if config.get("seat", -1) >= 0 else "for any seat"
    return (f"Made by `training.algorithms.best_response --method {method}` (a PPO best response{partners},\n"
            f"compact vector observations, one 2x{config['hidden']} MLP actor {where}), "
            f"{meta['env_steps'] or 0:,} env-steps, {hours:.2f} h wall time on\n"
            f"2 CPU cores, seed {meta['seeds']['train']}, git {meta['git_commit']}.")


def outside_paragraph(meta: dict) -> str:
    """The card's list of how its recipe departs from the paper's ("" for the paper's own recipe)."""
    changes = meta.get("outside_the_paper") or []
    return f"\nOutside the paper: {'; '.join(changes)} (docs/partners.md).\n" if changes else ""


def _card(meta: dict, command: str) -> str:
    rows = model_card_rows(meta)
    return f"""# {meta['method'].upper()} on {meta['layout']} ({meta['n_agents']} agents)

{made_by(meta)}
{_vae_paragraph(meta)}{outside_paragraph(meta)}
Reproduce: `{command or 'see meta.json train_config'}`

Evaluation ({meta['evaluation']['episodes']} episodes per row; score = all sparse + shaped rewards):

| partner | this policy's seat | score | deliveries |
|---|---|---|---|
{rows}
"""


if __name__ == "__main__":
    sys.exit(run_cli(lambda: print(export(tyro.cli(ExportConfig)), file=sys.stderr)))
