"""Play a zoo's model cards again: `python -m training.evaluation.cards`.

Every policy directory's card (meta.json's `evaluation` and the README's last table) states seeded scores with
scripted partners: itself, the greedy cook and the random agent (`training.algorithms.export`,
`training.algorithms.distill`), or for a behaviour-cloned model "greedy, seat k" rows (`training.algorithms.bc`).
When a scripted partner changes, the weights and the provenance of every card still stand but those rows do not.
This plays the rows of the named partners again with the same seeds and episodes, and rewrites both files:
meta.json's `evaluation` (its `replayed` list says at which commit and for which partners) and the README's table.
Nothing else in a directory is touched: weights, hashes and the rest of the card stay as training wrote them.

    python -m training.evaluation.cards                       # every card's greedy rows, written back
    python -m training.evaluation.cards --check               # only say which cards differ (exit 1 if any)
    python -m training.evaluation.cards --layouts pipeline --partners greedy random

`tests/agents/test_zoo.py` replays each card's first greedy row, so a card that was not played again fails there.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tyro

from training.algorithms import bc
from training.algorithms.export import CARD_PARTNERS, evaluate_partners, model_card_rows
from training.tracking import git_commit


@dataclass(frozen=True)
class CardsConfig:
    """Play the named partners' rows of every model card of a zoo again, and write them back."""

    zoo: str = "agents/zoo"
    layouts: list[str] = field(default_factory=list)
    """Only the cards of these layouts (default: every layout folder of the zoo)."""
    partners: list[str] = field(default_factory=lambda: ["greedy"])
    """The rows to play again: any of itself, greedy, random."""
    check: bool = False
    """Write nothing: print which cards differ and exit 1 if any does."""


def card_policies(zoo: Path, layouts: list[str]) -> list[Path]:
    """The zoo's policy directories (a meta.json with an `evaluation`), of `layouts` if given, sorted."""
    found = sorted(meta.parent for meta in zoo.glob("*/*/meta.json"))
    missing = sorted(set(layouts) - {path.parent.name for path in found})
    if missing:
        raise ValueError(f"{zoo}: no policy directory of layout(s) {missing}")
    return [path for path in found if (not layouts or path.parent.name in layouts)
            and "evaluation" in json.loads((path / "meta.json").read_text())]


def replay(policy: Path, meta: dict[str, Any], partners: tuple[str, ...]) -> dict[str, Any]:
    """The card's `evaluation` with the rows of `partners` played again (both card formats)."""
    evaluation = dict(meta["evaluation"])
    if "partners" in evaluation:  # export's and distill's cards: {partner: [one row per seat]}
        chosen = tuple(name for name in partners if name in evaluation["partners"])
        played = evaluate_partners(policy, meta["layout"], evaluation["episodes"], chosen)
        evaluation["partners"] = {name: played.get(name, rows) for name, rows in evaluation["partners"].items()}
        return evaluation
    # bc's cards: {"itself" | "<partner>, seat <k>": row}
    rows = bc.evaluate_bc(policy, meta["layout"], meta["train_config"]["episodes"], partners)
    return {key: rows.get(key, row) for key, row in evaluation.items()}


def card_rows(meta: dict[str, Any]) -> list[str]:
    """The rows of the card's evaluation table for meta's `evaluation`."""
    return (model_card_rows(meta) if "partners" in meta["evaluation"] else bc.card_rows(meta)).splitlines()


def with_rows(card: str, rows: list[str]) -> str:
    """The card with its last table's body replaced by `rows` (the evaluation table ends every card)."""
    lines = card.rstrip("\n").split("\n")
    start = len(lines)
    while start > 0 and lines[start - 1].startswith("|"):
        start -= 1
    if len(lines) - start < 2 or not set(lines[start + 1]) <= set("|-: "):
        raise ValueError("the card does not end with a table")
    return "\n".join([*lines[: start + 2], *rows]) + "\n"


def refresh(policy: Path, partners: tuple[str, ...], write: bool) -> bool:
    """Play `policy`'s rows of `partners` again; True where they differ from its card (written back if `write`)."""
    meta = json.loads((policy / "meta.json").read_text())
    evaluation = replay(policy, meta, partners)
    stated = {key: value for key, value in meta["evaluation"].items() if key != "replayed"}
    new = {key: value for key, value in evaluation.items() if key != "replayed"}
    if new == stated:
        return False
    if write:
        evaluation["replayed"] = [*meta["evaluation"].get("replayed", []),
                                  {"git_commit": git_commit(), "partners": list(partners)}]
        meta["evaluation"] = evaluation
        card = with_rows((policy / "README.md").read_text(), card_rows(meta))
        (policy / "meta.json").write_text(json.dumps(meta, indent=2) + "\n")
        (policy / "README.md").write_text(card)
    return True


def main(config: CardsConfig) -> int:
    unknown = sorted(set(config.partners) - set(CARD_PARTNERS))
    if unknown:
        print(f"cards: unknown partner(s) {unknown}; a card's rows are {', '.join(CARD_PARTNERS)}", file=sys.stderr)
        return 2
    zoo = Path(config.zoo)
    if not zoo.is_dir():
        print(f"cards: {zoo} is not a directory", file=sys.stderr)
        return 2
    try:
        policies = card_policies(zoo, config.layouts)
    except ValueError as error:
        print(f"cards: {error}", file=sys.stderr)
        return 2
    changed = [policy for policy in policies if refresh(policy, tuple(config.partners), write=not config.check)]
    verb = "differ from their cards" if config.check else "played again and written"
    print(f"{len(changed)} of {len(policies)} cards {verb}" + "".join(f"\n  {path}" for path in changed))
    return 1 if config.check and changed else 0


if __name__ == "__main__":
    sys.exit(main(tyro.cli(CardsConfig)))
