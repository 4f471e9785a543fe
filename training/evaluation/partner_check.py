"""Are the study's AI partners good teammates? `python -m training.evaluation.partner_check`.

For every layout of every condition of a study config (default `study/configs/paper.toml`), every partner
it deploys (MEP, GAMMA, IBTS: the agent specs of `conditions.<c>.partners`) plays every seat, with three
kinds of teammates in all the other seats:

1. `greedy`: the scripted greedy cook;
2. `personas`: each scripted persona (`agents.personas`), one persona at every other seat, averaged over them;
3. `hproxy`: the layout's human proxy (`agents/zoo/<layout>/hproxy`, cloned from held-out human play), where
   the layout has one.

Each score is set against the greedy cook's in the same seat with the same teammates, over the same game
seeds (`seed`, `seed + 1`, ...): for greedy teammates that is the all-greedy team. A row passes where the
agent reaches `GOALS` of its reference on all three (a missing human proxy does not count against it).

Writes `<out>.json` (every score, the references, and each agent's files' digests, so a test can tell that
the study config still deploys the agents measured) and `<out>.md`, the table docs/results/partner-check.md embeds.
`--render` prints the table from the JSON without playing.
"""

from __future__ import annotations

import hashlib
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import tyro

from agents.match import play_games
from agents.personas import PERSONAS
from agents.specs import load_agent
from overcooked.layouts import get_layout
from overcooked.measures import replay_many
from study.protocol import StudyConfig, load_config
from training.evaluate import defined_mean
from training.evaluation.pages import page_problem, refill_page

GOALS = {"greedy": 0.95, "personas": 0.95, "hproxy": 1.0}
"""The least share of the greedy-in-seat reference that each kind of teammate's score must reach."""
REFERENCE = "greedy"
"""The agent each score is compared with, in the same seat with the same teammates."""


@dataclass(frozen=True)
class PartnerCheckConfig:
    """Play the study's AI partners at every seat with greedy, persona and human-proxy teammates."""

    config: str = "study/configs/paper.toml"
    """The study config whose partners are checked."""
    episodes: int = 5
    """Games per (agent, seat, teammate); game e of each uses seed `seed + e`."""
    seed: int = 900
    human_proxy: str = "agents/zoo/{layout}/hproxy"
    """The human proxy's policy directory; layouts without one get no hproxy column."""
    layouts: tuple[str, ...] = ()
    """Only these layouts of the config (default all). An --out that exists keeps its rows of the other layouts
    (with the same games and seeds; else the check refuses): one layout checked again after its agents changed."""
    replace: tuple[str, ...] = ()
    """LABEL=SPEC ...: play SPEC (`{layout}` is filled in) in the place of the config's partner LABEL, to check a
    candidate before the config deploys it; write such a check to another --out."""
    out: str = "results/partners/study_partners"
    """Writes <out>.json and <out>.md."""
    render: bool = False
    """Print the table of <out>.json and exit, playing nothing."""
    page: str = ""
    """Also write the table into this page's `<!-- partner_check -->` block (docs/results/partner-check.md;
    `training.evaluation.pages`)."""


def digest(spec: str) -> str | None:
    """sha256 over the files of a policy directory (names and bytes), or None for a spec that is not a directory."""
    folder = Path(spec)
    if not folder.is_dir():
        return None
    hasher = hashlib.sha256()
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        hasher.update(path.relative_to(folder).as_posix().encode() + b"\0")
        hasher.update(hashlib.sha256(path.read_bytes()).digest())
    return hasher.hexdigest()


def deployed(study: StudyConfig, layouts: tuple[str, ...] = ()) -> list[dict[str, Any]]:
    """[{layout, condition, label, spec, study_seat}] of every partner a study config deploys, in its order."""
    rows = []
    for name, condition in study.conditions.items():
        for layout in condition.layouts:
            if layouts and layout not in layouts:
                continue
            for label in condition.partners:
                rows.append({"layout": layout, "condition": name, "label": label,
                             "spec": condition.spec(label, layout), "study_seat": condition.seat_of_ai(layout)})
    return rows


def replaced(agents: list[dict[str, Any]], replace: tuple[str, ...]) -> list[dict[str, Any]]:
    """`agents` with the spec of each LABEL=SPEC of `replace` put in the place of that label's."""
    specs = {}
    for item in replace:
        label, sep, spec = item.partition("=")
        if not sep or not spec or label not in {row["label"] for row in agents}:
            raise ValueError(f"--replace {item!r}: expected LABEL=SPEC with a partner label of the config "
                             f"({', '.join(dict.fromkeys(row['label'] for row in agents))})")
        specs[label] = spec
    return [{**row, "spec": specs[row["label"]].replace("{layout}", row["layout"])} if row["label"] in specs
            else row for row in agents]


def teammates(layout: str, human_proxy: str) -> dict[str, list[str]]:
    """{kind: [teammate spec, ...]} of one layout: greedy, every persona, and the human proxy if it exists."""
    kinds = {"greedy": ["greedy"], "personas": [f"persona:{name}" for name in PERSONAS]}
    proxy = human_proxy.replace("{layout}", layout)
    if (Path(proxy) / "meta.json").is_file():
        kinds["hproxy"] = [proxy]
    return kinds


def check(config: PartnerCheckConfig) -> dict[str, Any]:
    """Play every line-up of every layout (one batch per layout) and return the JSON document."""
    if config.episodes < 1:
        raise ValueError(f"--episodes {config.episodes}: play at least one game per cell")
    study = load_config(Path(config.config))
    agents = replaced(deployed(study, config.layouts), config.replace)
    unknown = sorted(set(config.layouts) - {row["layout"] for row in agents})
    if unknown:
        raise ValueError(f"--layouts {', '.join(unknown)}: not a layout of {config.config}")
    seeds = [config.seed + e for e in range(config.episodes)]
    results: list[dict[str, Any]] = []
    for layout_name in dict.fromkeys(row["layout"] for row in agents):
        layout = get_layout(layout_name)
        kinds = teammates(layout_name, config.human_proxy)
        mine = [row for row in agents if row["layout"] == layout_name]
        specs = [REFERENCE] + [row["spec"] for row in mine]
        line_ups: dict[tuple[str, ...], None] = {}
        for spec in specs:
            for seat in range(layout.n_agents):
                for mates in kinds.values():
                    for mate in mates:
                        line_ups[tuple(spec if s == seat else mate for s in range(layout.n_agents))] = None
        order = list(line_ups)
        games = play_games(layout, [[load_agent(spec) for spec in line_up] for line_up in order for _ in seeds],
                           seeds=seeds * len(order))
        scores = {line_up: [g.score for g in games[k * len(seeds):(k + 1) * len(seeds)]]
                  for k, line_up in enumerate(order)}
        measured = replay_many(layout, [g.history.actions for g in games])
        seat_work = {line_up: {name: measured[name][k * len(seeds):(k + 1) * len(seeds)] for name in ("share", "idle")}
                     for k, line_up in enumerate(order)}

        n = layout.n_agents
        for row in mine:
            for seat in range(n):
                entry = {**row, "seat": seat, "digest": digest(row["spec"]), "scores": {}, "reference": {},
                         "work": {}, "reference_work": {}}
                for kind, mates in kinds.items():
                    for field, spec in (("scores", row["spec"]), ("reference", REFERENCE)):
                        entry[field][kind] = {mate: scores[tuple(spec if s == seat else mate for s in range(n))]
                                              for mate in mates}
                    for field, spec in (("work", row["spec"]), ("reference_work", REFERENCE)):
                        seated = [tuple(spec if s == seat else mate for s in range(n)) for mate in mates]
                        entry[field][kind] = {name: _mean([seat_work[u][name][:, seat] for u in seated])
                                              for name in ("share", "idle")}
                results.append(entry)
    command = " ".join(["python -m training.evaluation.partner_check", *sys.argv[1:]])
    return {"command": command, "config": config.config, "episodes": config.episodes,
            "seeds": seeds, "goals": GOALS, "reference": REFERENCE, "rows": results}


def _mean(values: list[np.ndarray]) -> float | None:
    """The mean of the defined values of several games' arrays (`training.evaluate.defined_mean`)."""
    return defined_mean(np.concatenate(values))


def work_cell(row: dict[str, Any], kind: str = "greedy") -> str:
    """'share s / s_ref · idle i / i_ref' of the seat with `kind` teammates.

    Its part of the team's soup chain and its idle share, beside the greedy cook's in the same seat ('–' in results
    made before they were measured).
    """
    if kind not in row.get("work", {}):
        return "–"

    def fmt(value: float | None) -> str:
        return "–" if value is None else f"{value:.2f}"

    mine, ref = row["work"][kind], row["reference_work"][kind]
    return f"{fmt(mine['share'])} / {fmt(ref['share'])} · {fmt(mine['idle'])} / {fmt(ref['idle'])}"


def kind_mean(scores: dict[str, list[int]]) -> float:
    """The mean over a kind's teammates of each teammate's mean score (each persona weighs the same)."""
    return float(np.mean([np.mean(values) for values in scores.values()]))


def verdicts(row: dict[str, Any]) -> dict[str, tuple[float, float, bool]]:
    """{kind: (score, reference, meets its goal)} of one row."""
    out = {}
    for kind, scores in row["scores"].items():
        score, reference = kind_mean(scores), kind_mean(row["reference"][kind])
        out[kind] = (score, reference, score >= GOALS[kind] * reference)
    return out


def _cell(verdict: tuple[float, float, bool] | None) -> str:
    """'score / reference (ratio)', bold where it meets its goal; '–' where the layout has no such teammate."""
    if verdict is None:
        return "–"
    score, reference, ok = verdict
    ratio = score / reference if reference else float("inf")
    text = f"{score:.0f} / {reference:.0f} ({ratio:.2f})"
    return f"**{text}**" if ok else text


def table(document: dict[str, Any]) -> str:
    """The markdown table: one row per (layout, partner, seat), each kind as 'score / reference'."""
    lines = ["| layout | partner | seat | greedy (≥ 0.95×) | personas (≥ 0.95×) | hproxy (≥ 1×) | all three "
             "| with greedy: chain share · idle |",
             "|---|---|---|---|---|---|---|---|"]
    met = 0
    for row in document["rows"]:
        result = verdicts(row)
        ok = all(passed for _, _, passed in result.values())
        met += ok
        seat = f"{row['seat']}{' (study)' if row['seat'] == row['study_seat'] else ''}"
        cells = " | ".join(_cell(result.get(kind)) for kind in GOALS)
        lines.append(f"| {row['layout']} | {row['label']} | {seat} | {cells} | {'yes' if ok else 'no'} "
                     f"| {work_cell(row)} |")
    return (f"{met} of {len(document['rows'])} (partner, seat) rows meet all three goals. Each cell is the "
            f"partner's mean score / the greedy cook's in the same seat with the same teammates "
            f"({document['episodes']} games each, seeds {document['seeds'][0]}–{document['seeds'][-1]}); "
            "bold where it meets its goal. The last column is what the seat did with greedy teammates "
            "(`overcooked.measures`): its share of the team's soup-chain sub-tasks and the share of steps it was "
            "idle, each / the greedy cook's in that seat; a bystander shows a share near 0.\n\n"
            + "\n".join(lines) + "\n")


def merge(old: dict[str, Any], new: dict[str, Any], layouts: tuple[str, ...]) -> dict[str, Any]:
    """`new`'s rows for `layouts` in place of `old`'s, and `old`'s rows of every other layout.

    It is one layout checked again after its agents changed. The two must have the same config, games, seeds and
    goals.

    Raises:
        ValueError: they differ in any of these (the message names which); then check every layout again.
    """
    differ = [key for key in ("config", "episodes", "seeds", "goals", "reference") if old.get(key) != new[key]]
    if differ:
        raise ValueError(f"--layouts: the stored check differs in {', '.join(differ)}; run every layout again "
                         "(without --layouts)")
    order = dict.fromkeys([row["layout"] for row in old["rows"]] + [row["layout"] for row in new["rows"]])
    rows = [row for layout in order for row in (new if layout in layouts else old)["rows"] if row["layout"] == layout]
    return {**new, "command": old["command"], "updated_by": [*old.get("updated_by", []), new["command"]],
            "rows": rows}


PAGE_BLOCK = "partner_check"
"""The results page's block that holds the table."""


def main(config: PartnerCheckConfig) -> int:
    out = Path(config.out)
    if problem := page_problem(config.page):
        print(f"error: {problem}", file=sys.stderr)
        return 2
    if config.render:
        if not out.with_suffix(".json").is_file():
            print(f"error: {out.with_suffix('.json')} does not exist; run without --render first", file=sys.stderr)
            return 2
        print(table(json.loads(out.with_suffix(".json").read_text())), end="")
        if config.page:
            refill_page(Path(config.page), {PAGE_BLOCK: table(json.loads(out.with_suffix(".json").read_text()))})
        return 0
    try:
        document = check(config)
        if config.layouts and out.with_suffix(".json").is_file():  # the other layouts' rows stay as they were
            document = merge(json.loads(out.with_suffix(".json").read_text()), document, config.layouts)
    except (ValueError, FileNotFoundError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps(document, indent=1) + "\n")
    made = "; ".join([document["command"], *document.get("updated_by", [])])
    out.with_suffix(".md").write_text(f"<!-- made by: {made} -->\n\n" + table(document))
    print(table(document), end="")
    if config.page:
        refill_page(Path(config.page), {PAGE_BLOCK: table(document)})
    return 0


if __name__ == "__main__":
    sys.exit(main(tyro.cli(PartnerCheckConfig)))
