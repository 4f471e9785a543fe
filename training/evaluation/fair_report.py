r"""Fair comparisons: each method's budget, and the tables over seeds: `python -m training.evaluation.fair_report FILE`.

    python -m training.evaluation.fair_report experiments/fair.toml --out results/fair           # JSON, markdown, PNG
    python -m training.evaluation.fair_report experiments/fair.toml --out results/fair --render  # the stored tables
    python -m training.evaluation.fair_report experiments/fair.toml --out results/fair --page docs/results/fair.md
    # (the last also refills the tables of the fair comparison's page)

Budgets (`method_budgets`, checked by `budget_problems`, which `training.experiments.sweep` runs for a file with
`equal_budgets = true`): a method's best-response stage is its best response (FCP, MEP, GAMMA, PPO_BC),
or for IBTS its seat teachers and the distillation's rollouts together; its pool is the self-play pool it
trains (SP) or trains against (FCP), the MEP pool (MEP, GAMMA) or the IBTS pool, counted per team.

The report reads the `result.json` of every finished node of the settings with seeds. Per setting, rows
are the evaluated policies and columns the held-out partners; a cell is the mean ± standard error over
seeds (`scipy.stats.sem`) of each seed's mean over its games. Beside them: how many seeds finished (a
row with fewer says so; nothing is padded), the env-steps done by the pool (per team) and the
best-response stage, and the training wall time of a seed's whole pipeline. `<out>/<setting>.json` holds
the numbers, and `<out>/<setting>.md` and `<out>/<setting>.png` the table and the figure rendered from that
JSON alone (`render`, `draw`), so they can be checked against the committed files without the runs.

Each seed's evaluation (`evaluation.json`) also gives the score at each of the policy's seats. With the
`greedy` partner, that is issue 16's good-partner target: a best response with greedy cooks at every other
seat should score at least as much as an all-greedy team, which the report plays itself in the same games
(the evaluate stage's seeds and episodes, `all_greedy`), and a second table shows it per seat.

A named variant (`training.experiments.variants`) is a method of its own here: its best-response stage must have the
same budget as the others, and it gets a row, labelled by its name, after the paper's methods, with its
method, flags and description in a note under the table. Its pool is its method's, counted once.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import tyro

from training.evaluate import WORK, defined_mean, work_text
from training.evaluation.pages import page_problem, refill_page
from training.experiments.budgets import method_budgets, stage_nodes
from training.experiments.experiment import RESULT_FILE, Experiment, ExperimentError, Setting, load, scope_id
from training.experiments.methods import METHODS
from training.experiments.variants import describe_flags

EVALUATION_FILE = "evaluation.json"
"""What an evaluate node writes (`training.evaluation.fair_eval`): every game's score, by partner and seat."""
GREEDY = "greedy"
"""The partner of the good-partner target, and the all-greedy team it is measured against."""


def _read(path: Path) -> dict[str, Any] | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _sem(values: list[float]) -> float | None:
    """The standard error of the mean over seeds; None for fewer than two."""
    if len(values) < 2:
        return None
    from scipy.stats import sem  # the study extra's; only the report needs it

    return float(sem(values))


def _summary(values: list[float]) -> dict[str, float | None]:
    return {"mean": float(np.mean(values)) if values else None, "sem": _sem(values), "n": len(values)}


def all_greedy(experiment: Experiment, setting: Setting) -> dict[str, Any]:
    """The all-greedy team's scores in the games the evaluate stage plays (its `seed` + e, e < `episodes`)."""
    from overcooked.layouts import get_layout
    from training.evaluate import evaluate
    from training.experiments.methods import STAGES
    from training.experiments.stages import stage_default

    node = next(n for n in experiment.nodes.values() if n.stage == "evaluate" and n.setting == setting.name)
    seed, episodes = (int(stage_default(STAGES["evaluate"], node.flags, key)) for key in ("seed", "episodes"))
    played = evaluate(setting.layout, [GREEDY] * get_layout(setting.layout).n_agents, episodes, seed)
    return {"spec": GREEDY, "seeds": [seed, seed + episodes - 1], "scores": played.scores, "mean": played.score_mean}


def collect(experiment: Experiment, setting: Setting, stored: dict[str, Any] | None = None) -> dict[str, Any]:
    """The aggregated results of one setting with seeds, from the result.json of its finished nodes.

    A seed of a policy that has not finished in the runs root but is in `stored` (the setting's JSON as
    committed) is carried over from it, marked `"stored": true`: runs lost with a machine lose no result.
    """
    budgets = method_budgets(experiment)
    rows: dict[str, Any] = {}
    for policy, method in setting.policies.items():
        variant = policy if policy in setting.variants else None
        per_seed: dict[str, Any] = {}
        kept = ((stored or {}).get("policies", {}).get(policy) or {}).get("per_seed", {})
        for seed in setting.seeds:
            scope = scope_id(setting.name, seed)
            result = _read(experiment.runs / f"evaluate/{scope}/{policy}" / RESULT_FILE)
            if result is None:
                if str(seed) in kept:
                    per_seed[str(seed)] = {**kept[str(seed)], "stored": True}
                continue
            record = METHODS[method]
            trained = {node_id: _read(experiment.runs / node_id / RESULT_FILE) or {} for stage in record.pipeline
                       for node_id in stage_nodes(experiment, stage, scope,
                                                   variant if stage in record.best_response else None)}
            budget = budgets[scope][variant or method]
            games = (_read(experiment.runs / f"evaluate/{scope}/{policy}" / EVALUATION_FILE) or {}).get("partners", {})
            per_seed[str(seed)] = {
                "partners": {p: result["scores"].get(p) for p in setting.partners},
                "by_seat": {p: {seat: float(np.mean(values)) for seat, values in games[p]["scores_by_seat"].items()}
                            for p in setting.partners if p in games},
                "work_with_greedy": (games.get(GREEDY) or {}).get("work_by_seat"),  # None: evaluated before it was kept
                "pool_env_steps": (trained.get(budget.pool) or {}).get("env_steps") if budget.pool else None,
                "stage_env_steps": sum(int(trained[n].get("env_steps") or 0) for n in budget.stage) or None,
                "wall_time_s": sum(float(r.get("wall_time_s") or 0.0) for r in trained.values()),
                "stage_wall_time_s": sum(float(trained[n].get("wall_time_s") or 0.0) for n in budget.stage),
                "git_commits": sorted({str(r.get("git_commit")) for r in [result, *trained.values()]}),
            }
        finished = list(per_seed.values())
        means = {p: _summary([s["partners"][p] for s in finished if s["partners"].get(p) is not None])
                 for p in setting.partners}
        overall = [float(np.mean([v for v in s["partners"].values() if v is not None])) for s in finished
                   if any(v is not None for v in s["partners"].values())]
        seats = sorted({seat for s in finished for by_seat in s["by_seat"].values() for seat in by_seat}, key=int)
        by_seat = {p: {seat: _summary([s["by_seat"][p][seat] for s in finished if seat in s["by_seat"].get(p, {})])
                       for seat in seats} for p in setting.partners}
        work = {seat: {measure: defined_mean([w[seat][measure] for s in finished
                                              if (w := s.get("work_with_greedy")) and w.get(seat)
                                              and w[seat][measure] is not None] or [np.nan])
                       for measure in WORK} for seat in seats}
        budget = budgets[scope_id(setting.name, setting.seeds[0])][variant or method]
        rows[policy] = {"method": method, "seeds_finished": [int(s) for s in per_seed], "per_seed": per_seed,
                        "partners": means, "mean_over_partners": _summary(overall), "by_seat": by_seat,
                        "work_with_greedy": work,
                        "budget": {"pool_per_team": budget.pool_env_steps, "stage": budget.total},
                        "wall_time_s": _summary([s["wall_time_s"] for s in finished])}
    summary = {"experiment": experiment.name, "file": experiment.file.name, "setting": setting.name,
               "layout": setting.layout, "seeds": list(setting.seeds), "partners": list(setting.partners),
               "policies": rows}
    if GREEDY in setting.partners:
        summary["all_greedy"] = all_greedy(experiment, setting)
    if setting.variants:  # only where there are any: the JSON of a file without variants stays as it was
        summary["variants"] = {name: {"method": v.method, "description": v.description, "flags": v.flags}
                               for name, v in setting.variants.items()}
    return summary


def _cell(summary: dict[str, Any]) -> str:
    if summary["mean"] is None:
        return "–"
    return f"{summary['mean']:.1f} ± {summary['sem']:.1f}" if summary["sem"] is not None else f"{summary['mean']:.1f}"


def _steps(done: list[int | None], planned: int | None) -> str:
    """Env-steps done (one value, or a range where seeds differ), else the planned budget marked as such.

    Examples:
        >>> _steps([4_992_000, 4_992_000], 5_000_000), _steps([1, 3, 2], 5), _steps([], 5), _steps([None], None)
        ('4,992,000', '1–3', '(5 planned)', '–')
    """
    values = sorted({v for v in done if v is not None})
    if not values:
        return "–" if planned is None else f"({planned:,} planned)"
    return f"{values[0]:,}" if len(values) == 1 else f"{values[0]:,}–{values[-1]:,}"


def render(summary: dict[str, Any]) -> str:
    """The markdown table of one setting, from its aggregated JSON alone."""
    partners, seeds = summary["partners"], summary["seeds"]
    lines = [f"**{summary['setting']}** ({len(seeds)} seeds planned: {', '.join(map(str, seeds))})", "",
             "| method | seeds | pool env-steps/team | BR-stage env-steps | train h/seed | " + " | ".join(partners)
             + " | mean |", "|---" * (len(partners) + 6) + "|"]
    partial = False
    for policy, row in summary["policies"].items():
        done = len(row["seeds_finished"])
        partial |= done < len(seeds)
        finished = row["per_seed"].values()
        wall = row["wall_time_s"]["mean"]
        lines.append(
            f"| {policy} | {done}/{len(seeds)}{'' if done == len(seeds) else ' (partial)'} | "
            f"{_steps([s['pool_env_steps'] for s in finished], row['budget']['pool_per_team'])} | "
            f"{_steps([s['stage_env_steps'] for s in finished], row['budget']['stage'])} | "
            f"{'–' if wall is None else f'{wall / 3600:.2f}'} | "
            + " | ".join(_cell(row["partners"][p]) for p in partners) + f" | {_cell(row['mean_over_partners'])} |")
    lines += ["", "Mean ± standard error over seeds of each seed's mean score over its games (every partner at "
              "every seat but the policy's); `mean`: over the partner columns. Env-steps are those done (whole "
              "updates), the same for every seed unless a range is shown; train h: the wall time of one seed's "
              "pipeline from its pool on, on 1 core."]
    if partial:
        lines.append("Rows marked partial hold only the seeds that finished; nothing is padded.")
    lines += _seat_table(summary)
    variants = summary.get("variants", {})
    if variants:
        lines += ["", "Named variants, outside the paper (each a method of the paper with extra flags on its "
                  "best-response stage, on the same pools and seeds):", ""]
        lines += [f"* {name}: {v['method']} with {describe_flags(v['flags'])}"
                  + (f". {v['description']}" if v["description"] else "") for name, v in variants.items()]
    return "\n".join(lines) + "\n"


def _seat_table(summary: dict[str, Any]) -> list[str]:
    """The good-partner table: each policy's score with greedy at every other seat, by its seat; [] without one.

    A cell is bold where its mean over seeds is at least the all-greedy team's mean in the same games; the
    count under it is over the best responses (every row but SP's; the paper's methods apart from the variants and
    the methods outside the paper).
    """
    reference = summary.get("all_greedy")
    rows = {p: r for p, r in summary["policies"].items() if r["by_seat"].get(GREEDY)}
    if reference is None or not rows:
        return []
    seats = sorted({seat for r in rows.values() for seat in r["by_seat"][GREEDY]}, key=int)
    first, last = reference["seeds"]
    kept = any(w["share"] is not None for r in rows.values() for w in (r.get("work_with_greedy") or {}).values())
    lines = ["", f"**With greedy cooks at every other seat**, by the policy's seat (mean ± s.e. over seeds): issue "
             f"16's good-partner target is an all-greedy team's **{reference['mean']:.1f}** in the same games "
             f"(seeds {first}–{last}); bold cells reach it." + (
                 " In brackets, where the evaluation kept it: the policy's share of the team's soup chain · its share "
                 "of idle steps at that seat (`overcooked.measures`, mean over seeds); a bystander's is near 0."
                 if kept else ""), "",
             "| method | " + " | ".join(f"seat {seat}" for seat in seats) + " |", "|---" * (len(seats) + 1) + "|"]
    met = {False: [0, 0], True: [0, 0]}  # outside the paper or not: [cells at the target, cells]
    for policy, row in rows.items():
        cells = []
        for seat in seats:
            cell = row["by_seat"][GREEDY].get(seat)
            if cell is None or cell["mean"] is None:
                cells.append("–")
                continue
            reached = cell["mean"] >= reference["mean"]
            worked = (row.get("work_with_greedy") or {}).get(seat) or {}
            shown = f" ({work_text(worked['share'], worked['idle'])})" if worked.get("share") is not None else ""
            cells.append((f"**{_cell(cell)}**" if reached else _cell(cell)) + shown)
            if row["method"] not in METHODS or METHODS[row["method"]].best_response:  # a best response
                outside = policy in summary.get("variants", {}) or (
                    row["method"] in METHODS and not METHODS[row["method"]].in_paper)
                tally = met[outside]
                tally[0] += reached
                tally[1] += 1
        lines.append(f"| {policy} | " + " | ".join(cells) + " |")
    labels = ((False, "the paper's methods"), (True, "the variants and methods outside the paper"))
    counts = [f"{label} {met[v][0]} of {met[v][1]}" for v, label in labels if met[v][1]]
    if counts:
        lines += ["", f"(Best response, seat) pairs at the target: {', '.join(counts)}."]
    return lines


OTHER_COLOUR = "#17becf"
"""The colour of a row whose method the registry does not hold (a method's own is `Method.colour`; a named
variant has its method's, hatched)."""


def draw(summary: dict[str, Any]) -> Any:
    """The figure of one setting, from its aggregated JSON alone: a matplotlib Figure.

    Groups are the partner columns and the mean over them; in each, one bar per policy (the mean over
    its finished seeds, ± the standard error where two or more finished) and a dot per seed. None when no
    policy has a finished seed.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = {policy: row for policy, row in summary["policies"].items() if row["seeds_finished"]}
    if not rows:
        return None
    groups = [*summary["partners"], "mean"]
    fig, ax = plt.subplots(figsize=(max(8.0, 1.5 * len(groups) + 2), 4.6))
    width = 0.84 / len(rows)
    for k, (policy, row) in enumerate(rows.items()):
        cells = [*(row["partners"][p] for p in summary["partners"]), row["mean_over_partners"]]
        seeds = [[s["partners"].get(p) for s in row["per_seed"].values()] for p in summary["partners"]]
        seeds.append([float(np.mean([v for v in s["partners"].values() if v is not None]))
                      for s in row["per_seed"].values()])
        xs = np.arange(len(groups)) + (k - (len(rows) - 1) / 2) * width
        means = [np.nan if c["mean"] is None else c["mean"] for c in cells]
        errors = [0.0 if c["sem"] is None else c["sem"] for c in cells]
        variant = policy in summary.get("variants", {})
        colour = METHODS[row["method"]].colour if row["method"] in METHODS else OTHER_COLOUR
        ax.bar(xs, means, width, yerr=errors, capsize=1.5, color=colour,
               hatch="///" if variant else None, edgecolor="white" if variant else None, linewidth=0,
               label=policy, error_kw={"elinewidth": 0.8})
        for x, values in zip(xs, seeds, strict=True):
            finite = [v for v in values if v is not None]
            ax.plot([x] * len(finite), finite, "k.", markersize=2.5)
    done = sorted({len(r["seeds_finished"]) for r in rows.values()})
    shown = f"{done[0]}" if len(done) == 1 else f"{done[0]}–{done[-1]}"
    ax.set_xticks(range(len(groups)), groups, fontsize=8)
    ax.set(ylabel="team score per 400 steps", xlim=(-0.5, len(groups) - 0.5),
           title=f"{summary['setting']}: mean over seeds ± s.e., dots the seeds ({shown} of "
                 f"{len(summary['seeds'])} seeds finished); hatched: variants outside the paper")
    ax.title.set_fontsize(9)
    ax.legend(ncol=min(len(rows), 9), fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.1), frameon=False)
    fig.tight_layout()
    return fig


@dataclass(frozen=True)
class ReportConfig:
    """The tables of a fair comparison over seeds, from the finished nodes' result.json files."""

    file: tyro.conf.Positional[Annotated[str, tyro.conf.arg(metavar="FILE")]]
    """The experiments file, e.g. experiments/fair.toml."""
    out: str = "results/fair"
    """Where <setting>.json and <setting>.md go."""
    render: bool = False
    """Collect nothing: print the tables from the JSON files in --out."""
    page: str = ""
    """Also write each setting's table into this page's `<!-- fair:<setting> -->` block (docs/results/fair.md;
    `training.evaluation.pages`)."""
    fresh: bool = False
    """Collect from the runs alone: drop the seeds the stored JSON holds whose runs are gone."""


def carried(summary: dict[str, Any]) -> list[str]:
    """The (policy, seed) pairs a summary carried over from the stored JSON, as `fcp seed 2`."""
    return [f"{policy} seed {seed}" for policy, row in summary["policies"].items()
            for seed, entry in row["per_seed"].items() if entry.get("stored")]


def main(config: ReportConfig) -> int:
    try:
        experiment = load(config.file)
    except ExperimentError as error:
        sys.stderr.write(f"error: {error}\n")
        return 2
    settings = [s for s in experiment.settings.values() if s.seeds]
    if not settings:
        sys.stderr.write(f"error: {config.file}: no setting has seeds = [...]: nothing to report over seeds\n")
        return 2
    out = Path(config.out)
    if problem := page_problem(config.page):
        sys.stderr.write(f"error: {problem}\n")
        return 2
    page = Path(config.page) if config.page else None
    tables: dict[str, str] = {}
    for setting in settings:
        path = out / f"{setting.name}.json"
        if config.render:
            stored = _read(path)
            if stored is None:
                sys.stderr.write(f"error: {path}: missing or not JSON; run the report without --render first\n")
                return 2
            tables[setting.name] = render(stored)
            sys.stdout.write(tables[setting.name] + "\n")
            continue
        summary = collect(experiment, setting, None if config.fresh else _read(path))
        old = carried(summary)
        if old:
            shown = ", ".join(old[:4]) + (f" and {len(old) - 4} more" if len(old) > 4 else "")
            sys.stderr.write(f"{path}: {len(old)} finished seed(s) whose runs {experiment.runs} lacks are kept as "
                             f"stored ({shown}); --fresh drops them\n")
        out.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(summary, indent=1, allow_nan=False) + "\n")
        stored = json.loads(path.read_text())
        table = tables[setting.name] = render(stored)
        (out / f"{setting.name}.md").write_text(table)
        fig = draw(stored)
        if fig is not None:
            import matplotlib.pyplot as plt

            fig.savefig(out / f"{setting.name}.png", dpi=110, metadata={"Software": None})
            plt.close(fig)
        sys.stdout.write(table + "\n")
    if page is not None:  # a setting with nothing finished yet has no table to show
        stored_of = {name: _read(out / f"{name}.json") or {"policies": {}} for name in tables}
        refill_page(page, {f"fair:{name}": table for name, table in tables.items()
                           if any(row["seeds_finished"] for row in stored_of[name]["policies"].values())})
    return 0


if __name__ == "__main__":
    sys.exit(main(tyro.cli(ReportConfig)))
