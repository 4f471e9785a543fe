"""Held-out evaluation of the zoo: `python -m training.heldout --layout L [--layout L ...]`.

Every best response in `agents/zoo/<layout>/` (sp, fcp, mep, gamma, ...) plays with partners it never trained
with - self-play teams of unseen seeds (`sp-heldout-*`), the scripted greedy agent and a random agent -
at every seat. Prints a markdown table (mean ± std over partners' seats and episodes) and writes
`agents/zoo/heldout.json` (merged per layout and method, so evaluating one method keeps the others).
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

PAPER_SP = {"forced_coordination": 287.8, "asymmetric_advantages": 596.0, "pipeline": 112.8}
"""The paper's 2-agent self-play scores (App. C), the target of the training core."""


@dataclass(frozen=True)
class HeldoutConfig:
    """Evaluate zoo policies with held-out partners."""

    layout: tyro.conf.UseAppendAction[list[str]] = field(default_factory=list)
    methods: tuple[str, ...] = ("sp", "fcp", "mep", "gamma", "ibts")
    episodes: int = 5
    """Episodes per partner and seat."""
    zoo: str = "agents/zoo"


def heldout(config: HeldoutConfig) -> dict[str, dict[str, dict[str, list[float]]]]:
    results: dict[str, dict[str, dict[str, list[float]]]] = {}
    for name in config.layout:
        layout = get_layout(name)
        folder = Path(config.zoo) / name
        partners = {p.name: str(p) for p in sorted(folder.glob("sp-heldout-*"))}
        partners.update(greedy="greedy", random="random")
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
            self_play = evaluate(name, [str(policy)] * layout.n_agents, config.episodes).scores
            scores["self-play"] = [float(s) for s in self_play]
            results[name][method] = scores
    return results


def table(results: dict[str, dict[str, dict[str, list[float]]]]) -> str:
    lines = []
    for name, methods in results.items():
        partners = sorted({p for scores in methods.values() for p in scores if p != "self-play"})
        lines.append(f"\n**{name}** (paper SP: {PAPER_SP.get(name, '–')})\n")
        lines.append("| method | self-play | " + " | ".join(partners) + " | held-out mean |")
        lines.append("|---" * (len(partners) + 3) + "|")
        for method, scores in methods.items():
            cells = [f"{np.mean(scores[p]):.0f} ± {np.std(scores[p]):.0f}" for p in partners]
            pooled = np.mean([np.mean(scores[p]) for p in partners])
            lines.append(f"| {method} | {np.mean(scores['self-play']):.0f} | " + " | ".join(cells) +
                         f" | {pooled:.0f} |")
    return "\n".join(lines)


def main(config: HeldoutConfig) -> int:
    results = heldout(config)
    out = Path(config.zoo) / "heldout.json"
    previous = json.loads(out.read_text()) if out.exists() else {}
    merged = {**previous, **{name: {**previous.get(name, {}), **methods} for name, methods in results.items()}}
    out.write_text(json.dumps(merged, indent=1) + "\n")
    print(table(results))
    return 0


if __name__ == "__main__":
    sys.exit(main(tyro.cli(HeldoutConfig)))
