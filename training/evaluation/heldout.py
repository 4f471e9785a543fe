"""Held-out evaluation of the zoo: `python -m training.evaluation.heldout --layout L [--layout L ...]`.

Every best response in `agents/zoo/<layout>/` (sp, fcp, mep, gamma, ...) plays with partners it never trained
with - self-play teams of unseen seeds (`sp-heldout-*`), the scripted greedy agent, a random agent and,
where the layout has one, the human proxy `hproxy` (behaviour cloned from overcooked-ai's test-split human
trials, `training.algorithms.bc`) - at every seat. Prints a markdown table (mean ± std over partners' seats and
episodes) and writes `agents/zoo/heldout.json`, merged per layout, method and partner, so evaluating one
method or one partner (`--partners hproxy`) keeps the others. The "held-out mean" pools the agent partners
(SP teams, greedy, random) as before; the human proxy has its own column. `--render` prints the tables
from heldout.json without playing; the held-out tables of docs/results/zoo.md are exactly that output (a test
checks it).

How the policy worked goes beside its scores, in `agents/zoo/heldout_work.json` (merged the same way): for every
partner, the policy's share of the team's soup chain and its share of idle steps at each seat it played
(`training.evaluate.seat_work`). The tables show them with greedy (and with the human proxy): a bystander that
scores what greedy scores alone has a chain share near 0 there.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import tyro

from overcooked.layouts import get_layout
from training.evaluate import WORK, defined_mean, evaluate, work_text
from training.evaluation.pages import page_problem, refill_page
from training.experiments.methods import METHODS

PAPER_SP = {"forced_coordination": 287.8, "asymmetric_advantages": 596.0, "pipeline": 112.8}
"""The paper's 2-agent self-play scores (App. C), the target of the training core."""


@dataclass(frozen=True)
class HeldoutConfig:
    """Evaluate zoo policies with held-out partners."""

    layout: tyro.conf.UseAppendAction[list[str]] = field(default_factory=list)
    methods: tuple[str, ...] = tuple(METHODS)
    """The zoo policies to evaluate (default every registered method, `training.experiments.methods`)."""
    episodes: int = 5
    """Episodes per partner and seat."""
    partners: tuple[str, ...] = ()
    """Evaluate only these partners (e.g. hproxy); default every partner of the layout."""
    zoo: str = "agents/zoo"
    render: bool = False
    """Play nothing: print the tables of `--layout` (default every layout) from heldout.json, as the zoo's results
    page shows them (docs/results/zoo.md)."""
    page: str = ""
    """Also write the tables into this page's blocks, `<!-- heldout:2 -->` for the 2-agent layouts and `<!-- heldout:3
    -->` for the 3-agent ones, every layout of heldout.json in each (docs/results/zoo.md;
    `training.evaluation.pages`)."""


HUMAN_PROXY = "hproxy"
WORK_SHOWN = ("greedy", HUMAN_PROXY)
"""The partners whose games' work (chain share · idle) the tables show."""
Results = dict[str, dict[str, dict[str, list[float]]]]
"""layout -> method -> partner -> values: the scores of heldout.json."""
Work = dict[str, dict[str, dict[str, dict[str, list[float | None]]]]]
"""layout -> method -> partner -> {share, idle} -> the policy's mean at each seat it played: heldout_work.json."""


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


def heldout(config: HeldoutConfig) -> tuple[Results, Work]:
    """The scores of every zoo method with every held-out partner at every seat, and how the method worked there."""
    results: Results = {}
    work: Work = {}
    for name in config.layout:
        layout = get_layout(name)
        folder = Path(config.zoo) / name
        partners = held_out_partners(folder)
        if config.partners:
            partners = {name: spec for name, spec in partners.items() if name in config.partners}
        results[name], work[name] = {}, {}
        for method in config.methods:
            policy = folder / method
            if not policy.exists():
                continue
            scores: dict[str, list[float]] = {}
            worked: dict[str, dict[str, list[float | None]]] = {}
            for partner, spec in partners.items():
                scores[partner], worked[partner] = [], {measure: [] for measure in WORK}
                for seat in range(layout.n_agents):
                    seats = [spec] * layout.n_agents
                    seats[seat] = str(policy)
                    played = evaluate(name, seats, config.episodes)
                    scores[partner].extend(float(s) for s in played.scores)
                    for measure in WORK:
                        worked[partner][measure].append(getattr(played, measure)[seat])
            if not config.partners:
                self_play = evaluate(name, [str(policy)] * layout.n_agents, config.episodes).scores
                scores["self-play"] = [float(s) for s in self_play]
            results[name][method], work[name][method] = scores, worked
    return results, work


def merge(previous: dict[str, dict[str, dict[str, Any]]],
          results: dict[str, dict[str, dict[str, Any]]]) -> dict[str, dict[str, dict[str, Any]]]:
    """Results (or work) over previous ones, per layout, method and partner: a new run replaces only what it measured.

    Examples:
        >>> merge({"fc": {"sp": {"greedy": [1.0], "random": [2.0]}}}, {"fc": {"sp": {"hproxy": [3.0]}}})
        {'fc': {'sp': {'greedy': [1.0], 'random': [2.0], 'hproxy': [3.0]}}}
    """
    merged = {name: {method: dict(scores) for method, scores in methods.items()} for name, methods in previous.items()}
    for name, methods in results.items():
        for method, scores in methods.items():
            merged.setdefault(name, {}).setdefault(method, {}).update(scores)
    return merged


def table(results: Results, work: Work | None = None) -> str:
    """The markdown tables of some layouts' results, with the policy's chain share · idle beside greedy and hproxy."""
    work = work or {}
    lines = []
    for name, methods in results.items():
        partners = sorted({p for scores in methods.values() for p in scores if p not in ("self-play", HUMAN_PROXY)})
        human = any(HUMAN_PROXY in scores for scores in methods.values())
        shown = [p for p in WORK_SHOWN if p in partners or (p == HUMAN_PROXY and human)]
        lines.append(f"\n**{name}** (paper SP: {PAPER_SP.get(name, '–')})\n")
        extra = f" {HUMAN_PROXY} |" if human else ""
        lines.append("| method | self-play | " + " | ".join(partners) + " | held-out mean |" + extra +
                     "".join(f" with {p}: share · idle |" for p in shown))
        lines.append("|---" * (len(partners) + 3 + human + len(shown)) + "|")

        def cell(scores: dict[str, list[float]], partner: str) -> str:
            values = scores.get(partner)
            return f"{np.mean(values):.0f} ± {np.std(values):.0f}" if values else "–"

        def work_cell(method: str, partner: str, name: str = name) -> str:
            by_field = work.get(name, {}).get(method, {}).get(partner)
            if not by_field:
                return "–"
            return work_text(*(defined_mean([v for v in by_field[f] if v is not None] or [np.nan]) for f in WORK))

        for method, scores in sorted(methods.items(), key=lambda item: method_order(item[0])):
            means = [np.mean(scores[p]) for p in partners if p in scores]
            pooled = f"{np.mean(means):.0f}" if means else "–"
            self_play = f"{np.mean(scores['self-play']):.0f}" if "self-play" in scores else "–"
            lines.append(f"| {method} | {self_play} | " + " | ".join(cell(scores, p) for p in partners) +
                         f" | {pooled} |" + (f" {cell(scores, HUMAN_PROXY)} |" if human else "") +
                         "".join(f" {work_cell(method, p)} |" for p in shown))
    return "\n".join(lines)


def page_blocks(results: Results, work: Work) -> dict[str, str]:
    """The results page's blocks: `heldout:<n>` holds the tables of every layout with n agents, in stored order."""
    blocks: dict[str, Results] = {}
    for name, methods in results.items():
        blocks.setdefault(f"heldout:{get_layout(name).n_agents}", {})[name] = methods
    return {block: table(layouts, work) for block, layouts in blocks.items()}


def main(config: HeldoutConfig) -> int:
    out, work_out = Path(config.zoo) / "heldout.json", Path(config.zoo) / "heldout_work.json"
    stored_work = json.loads(work_out.read_text()) if work_out.exists() else {}
    if problem := page_problem(config.page):
        print(f"error: {problem}", file=sys.stderr)
        return 2
    if config.render:
        stored = json.loads(out.read_text())
        unknown = [name for name in config.layout if name not in stored]
        if unknown:
            print(f"error: no held-out results for {', '.join(unknown)} in {out}", file=sys.stderr)
            return 2
        print(table({name: stored[name] for name in (config.layout or stored)}, stored_work))
        if config.page:
            refill_page(Path(config.page), page_blocks(stored, stored_work))
        return 0
    results, work = heldout(config)
    merged = merge(json.loads(out.read_text()) if out.exists() else {}, results)
    merged_work = merge(stored_work, work)
    out.write_text(json.dumps(merged, indent=1) + "\n")
    work_out.write_text(json.dumps(merged_work, indent=1) + "\n")
    print(table({name: merged[name] for name in results}, merged_work))
    if config.page:
        refill_page(Path(config.page), page_blocks(merged, merged_work))
    return 0


if __name__ == "__main__":
    sys.exit(main(tyro.cli(HeldoutConfig)))
