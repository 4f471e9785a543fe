r"""One replicate's held-out evaluation of one policy, straight from its run: `python -m training.evaluation.fair_eval`.

    python -m training.evaluation.fair_eval --layout pipeline --policy RUNS/fair/fcp/pipeline/seed1 --method fcp \
        --pool-run RUNS/fair/sp/pipeline/seed1 --heldout-team 3 --heldout-team 4 --partner greedy \
        --partner persona:agreeable --out RUNS/fair/evaluate/pipeline/seed1/fcp/evaluation.json

The node `evaluate/<setting>/seed<k>/<policy>` of a setting with seeds (docs/experiments.md) runs this. It
exports nothing into a zoo: the policy (a self-play team or a best response of a run, or an IBTS bundle as
it is) and the held-out self-play teams of the replicate's own SP pool (`--heldout-team`) are written as
policy directories below the output's folder, so `agents.specs.load_agent` plays them as it plays the zoo.
Every partner then takes every seat but one, which the policy takes, for `episodes` games each; all games
of all partners and seats are played together as one batch (`agents.match.play_games`). A partner is an
agent spec (greedy, random, persona:<name>, a policy directory) or NAME=SPEC, named so in the results. Game
e of every (partner, seat) uses seed `seed + e`, as `training.evaluate` does.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
import tyro

from agents.checkpoints import save_policy
from agents.match import play_games
from agents.specs import AgentSpecError, load_agent
from overcooked.layouts import get_layout
from training.algorithms.export import policy_meta, run_actors, run_horizons
from training.evaluate import WORK, defined_mean, seat_work

HELDOUT_NAME = "sp-heldout-{team}"
"""How a held-out self-play team is named in the results."""


@dataclass(frozen=True)
class EvaluationConfig:
    """Evaluate one trained policy of a replicate with held-out partners."""

    layout: str
    policy: str
    """Run directory (training.algorithms.mappo or training.algorithms.best_response), or an IBTS bundle directory
    (training.algorithms.distill)."""
    method: str = "fcp"
    """The method that trained the policy (`training.experiments.methods`), the results' label. Which actors of the run
    are evaluated, its config.json says (a self-play team's or a best response's); a policy directory (an IBTS
    bundle) is played as it is."""
    team: int = 0
    """Which team (sp) or learner (best response) of the run is evaluated."""
    pool_run: str = ""
    """The replicate's self-play pool (training.algorithms.mappo), whose --heldout-team teams are partners."""
    heldout_team: tyro.conf.UseAppendAction[list[int]] = field(default_factory=list)
    """Teams of --pool-run that play as held-out partners (sp-heldout-<team>); repeat the flag."""
    partner: tyro.conf.UseAppendAction[list[str]] = field(default_factory=list)
    """Other partners: an agent spec (named by itself) or NAME=SPEC; repeat the flag."""
    episodes: int = 5
    """Games per partner and seat of the policy."""
    seed: int = 0
    """Seed of every (partner, seat)'s first game."""
    threads: int = 1
    """torch CPU threads."""
    out: str = "evaluation.json"
    """The results file; the policy directories go beside it (policies/)."""


def write_policy(run: Path, method: str, team: int, out: Path) -> Path:
    """A policy directory of one team (self-play) or learner (best response) of a run, for `load_agent`."""
    info = json.loads((run / "config.json").read_text())
    config = info["config"]
    layout = get_layout(config.get("layout") or info["layout"])  # best responses store it beside the config
    actors = run_actors(run, team, layout.n_agents)
    meta = policy_meta(method, layout, preset=config.get("preset", "study"), env_steps=None, wall_time_s=None,
                       seeds={"train": config["seed"], "team": team}, trained_horizons=run_horizons(info),
                       train_config=config)
    save_policy(out, actors, meta, card=f"An evaluation copy of team {team} of `{run}`, not a zoo policy.\n")
    return out


def partner_specs(config: EvaluationConfig, folder: Path) -> dict[str, str]:
    """{name: agent spec} of every partner: the held-out teams (written below `folder`), then --partner."""
    specs = {}
    for team in config.heldout_team:
        name = HELDOUT_NAME.format(team=team)
        specs[name] = str(write_policy(Path(config.pool_run), "sp", team, folder / name))
    for item in config.partner:
        name, sep, spec = item.partition("=")
        specs[name if sep else item] = spec if sep else item
    return specs


def evaluate_replicate(config: EvaluationConfig) -> dict:
    """Play every partner at every seat but the policy's; the scores per partner and seat, and their means."""
    torch.set_num_threads(config.threads)
    began = time.perf_counter()
    layout = get_layout(config.layout)
    out = Path(config.out)
    folder = out.parent / "policies"
    if (Path(config.policy) / "meta.json").is_file():  # a policy directory already (a distilled bundle)
        policy = config.policy
    else:
        policy = str(write_policy(Path(config.policy), config.method, config.team, folder / "policy"))
    partners = partner_specs(config, folder)
    groups, lineups, seeds = [], [], []
    for name, spec in partners.items():
        for seat in range(layout.n_agents):
            groups.append((name, seat))
            for episode in range(config.episodes):
                lineup = [load_agent(spec) for _ in range(layout.n_agents)]
                lineup[seat] = load_agent(policy)
                lineups.append(lineup)
                seeds.append(config.seed + episode)
    results = play_games(layout, lineups, seeds=seeds)
    measured = seat_work(layout, results)
    scores: dict[str, dict[str, list[int]]] = {name: {} for name in partners}
    work: dict[str, dict[str, dict[str, float | None]]] = {name: {} for name in partners}
    for index, (name, seat) in enumerate(groups):
        games = slice(index * config.episodes, (index + 1) * config.episodes)
        scores[name][str(seat)] = [r.score for r in results[games]]
        work[name][str(seat)] = {measure: defined_mean(measured[measure][games, seat]) for measure in WORK}
    report = {"layout": layout.name, "policy": config.policy, "method": config.method, "team": config.team,
              "config": asdict(config), "partners": {
                  name: {"spec": partners[name], "scores_by_seat": by_seat, "work_by_seat": work[name],
                         "mean": float(np.mean([s for seat in by_seat.values() for s in seat]))}
                  for name, by_seat in scores.items()},
              "games": len(results), "wall_time_s": time.perf_counter() - began}
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".tmp").write_text(json.dumps(report, indent=1) + "\n")
    out.with_suffix(".tmp").replace(out)  # whole or absent: the sweep reads this file as the node's marker
    return report


def main(config: EvaluationConfig) -> int:
    try:
        report = evaluate_replicate(config)
    except (OSError, KeyError, ValueError, AgentSpecError) as error:
        sys.stderr.write(f"error: {error}\n")
        return 2
    for name, partner in report["partners"].items():
        sys.stderr.write(f"{name:24} {partner['mean']:8.1f}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(tyro.cli(EvaluationConfig)))
