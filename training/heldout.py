"""Held-out evaluation of the zoo: `python -m training.heldout --layout L [--layout L ...]`.

Every best response in `agents/zoo/<layout>/` (sp, fcp, mep, gamma, ...) plays with partners it never trained
with - self-play teams of unseen seeds (`sp-heldout-*`), the scripted greedy agent, a random agent and,
where the layout has one, the human proxy `hproxy` (behaviour cloned from overcooked-ai's test-split human
trials, `training.bc`) - at every seat. Prints a markdown table (mean ± std over partners' seats and
episodes) and writes `agents/zoo/heldout.json`, merged per layout, method and partner, so evaluating one
method or one partner (`--partners hproxy`) keeps the others. The "held-out mean" pools the agent partners
(SP teams, greedy, random) as before; the human proxy has its own column. `--render` prints the tables
from heldout.json without playing; the README's held-out tables are exactly that output (a test checks it).
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import tyro

from overcooked.layouts import get_layout
from training.evaluate import evaluate
from training.methods import METHODS

PAPER_SP = {"forced_coordination": 287.8, "asymmetric_advantages": 596.0, "pipeline": 112.8}
"""The paper's 2-agent self-play scores (App. C), the target of the training core."""


@dataclass(frozen=True)
class HeldoutConfig:
    """Evaluate zoo policies with held-out partners."""

    layout: tyro.conf.UseAppendAction[list[str]] = field(default_factory=list)
    methods: tuple[str, ...] = tuple(METHODS)
    """The zoo policies to evaluate (default every registered method, `training.methods`)."""
    episodes: int = 5
    """Episodes per partner and seat."""
    partners: tuple[str, ...] = ()
    """Evaluate only these partners (e.g. hproxy); default every partner of the layout."""
    zoo: str = "agents/zoo"
    render: bool = False
    """Play nothing: print the tables of `--layout` (default every layout) from heldout.json, as in the README."""


HUMAN_PROXY = "hproxy"


def held_out_partners(folder: Path) -> dict[str, str]:
    """The held-out partners of one layout's zoo folder, name -> agent spec, in table order."""
    partners = {p.name: str(p) for p in sorted(folder.glob("sp-heldout-*"))}
    partners.update(greedy="greedy", random="random")
    if (folder / HUMAN_PROXY).exists():
        partners[HUMAN_PROXY] = str(folder / HUMAN_PROXY)
    return partners


def method_order(method: str) -> int:
    """Sort key of the methods in tables: the registry's order (SP, FCP, MEP, GAMMA, IBTS, PPO_BC), then the rest."""
    order = list(METHODS)
    return order.index(method) if method in order else len(order)


def heldout(config: HeldoutConfig) -> dict[str, dict[str, dict[str, list[float]]]]:
    results: dict[str, dict[str, dict[str, list[float]]]] = {}
    for name in config.layout:
        layout = get_layout(name)
        folder = Path(config.zoo) / name
        partners = held_out_partners(folder)
        if config.partners:
            partners = {name: spec for name, spec in partners.items() if name in config.partners}
        results[name] = {}
        for method in config.methods:
            policy = folder / method
            if not policy.exists():
                continue
            scores: dict[str, list[float]] = {}
            for partner, spec in partners.items():
                scores[partner] = []
                for seat in range(layout.n_agents):
                    seats = [spec] * layout.n_agents
                    seats[seat] = str(policy)
                    scores[partner].extend(float(s) for s in evaluate(name, seats, config.episodes).scores)
            if not config.partners:
                self_play = evaluate(name, [str(policy)] * layout.n_agents, config.episodes).scores
                scores["self-play"] = [float(s) for s in self_play]
            results[name][method] = scores
    return results


def merge(previous: dict[str, dict[str, dict[str, list[float]]]],
          results: dict[str, dict[str, dict[str, list[float]]]]) -> dict[str, dict[str, dict[str, list[float]]]]:
    """Results over previous ones, per layout, method and partner: a new run replaces only what it measured.

    Examples:
        >>> merge({"fc": {"sp": {"greedy": [1.0], "random": [2.0]}}}, {"fc": {"sp": {"hproxy": [3.0]}}})
        {'fc': {'sp': {'greedy': [1.0], 'random': [2.0], 'hproxy': [3.0]}}}
    """
    merged = {name: {method: dict(scores) for method, scores in methods.items()} for name, methods in previous.items()}
    for name, methods in results.items():
        for method, scores in methods.items():
            merged.setdefault(name, {}).setdefault(method, {}).update(scores)
    return merged


def table(results: dict[str, dict[str, dict[str, list[float]]]]) -> str:
    lines = []
    for name, methods in results.items():
        partners = sorted({p for scores in methods.values() for p in scores if p not in ("self-play", HUMAN_PROXY)})
        human = any(HUMAN_PROXY in scores for scores in methods.values())
        lines.append(f"\n**{name}** (paper SP: {PAPER_SP.get(name, '–')})\n")
        extra = f" {HUMAN_PROXY} |" if human else ""
        lines.append("| method | self-play | " + " | ".join(partners) + " | held-out mean |" + extra)
        lines.append("|---" * (len(partners) + 3 + human) + "|")

        def cell(scores: dict[str, list[float]], partner: str) -> str:
            values = scores.get(partner)
            return f"{np.mean(values):.0f} ± {np.std(values):.0f}" if values else "–"

        for method, scores in sorted(methods.items(), key=lambda item: method_order(item[0])):
            means = [np.mean(scores[p]) for p in partners if p in scores]
            pooled = f"{np.mean(means):.0f}" if means else "–"
            self_play = f"{np.mean(scores['self-play']):.0f}" if "self-play" in scores else "–"
            lines.append(f"| {method} | {self_play} | " + " | ".join(cell(scores, p) for p in partners) +
                         f" | {pooled} |" + (f" {cell(scores, HUMAN_PROXY)} |" if human else ""))
    return "\n".join(lines)


def main(config: HeldoutConfig) -> int:
    out = Path(config.zoo) / "heldout.json"
    if config.render:
        stored = json.loads(out.read_text())
        unknown = [name for name in config.layout if name not in stored]
        if unknown:
            print(f"error: no held-out results for {', '.join(unknown)} in {out}", file=sys.stderr)
            return 2
        print(table({name: stored[name] for name in (config.layout or stored)}))
        return 0
    results = heldout(config)
    merged = merge(json.loads(out.read_text()) if out.exists() else {}, results)
    out.write_text(json.dumps(merged, indent=1) + "\n")
    print(table({name: merged[name] for name in results}))
    return 0


if __name__ == "__main__":
    sys.exit(main(tyro.cli(HeldoutConfig)))
