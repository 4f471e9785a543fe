"""Session 23: turn the unstuck rule on for every trained policy of the shipped zoo, without training again.

experiments/study.toml's export and distill stages now pass `--unstuck`; this gives the zoo shipped before it
the same: meta.json gets `unstuck` and the rule in `outside_the_paper`, the card its "Outside the paper" line.
Weights and hashes are untouched. Then `python -m training.evaluation.cards --partners itself greedy random`
plays every card's table again.

    python results/partners/candidates/scripts/s23-unstuck-zoo.py agents/zoo
"""

import json
import sys
from pathlib import Path

from training.algorithms.export import outside_paragraph, with_unstuck

zoo = Path(sys.argv[1])
for meta_file in sorted(zoo.glob("*/*/meta.json")):
    meta = json.loads(meta_file.read_text())
    if meta["method"] in ("bc", "hproxy") or meta.get("unstuck"):
        continue
    meta = with_unstuck(meta)
    meta_file.write_text(json.dumps(meta, indent=2) + "\n")
    card_file = meta_file.with_name("README.md")
    lines = card_file.read_text().split("\n")
    line = outside_paragraph(meta).strip()
    at = [i for i, text in enumerate(lines) if text.startswith("Outside the paper: ")]
    if at:
        lines[at[0]] = line
    else:
        reproduce = next(i for i, text in enumerate(lines) if text.startswith("Reproduce: "))
        lines[reproduce:reproduce] = [line, ""]
    card_file.write_text("\n".join(lines))
    sys.stdout.write(f"{meta_file.parent}\n")
