r"""The paper's evaluations as commands: its Figure 3 (simulated partners) and Figure 4 (synthetic partners).

    python -m training.evaluation.paper_eval simulated                      # every method x the six study settings
    python -m training.evaluation.paper_eval synthetic --partners personas  # the scripted personas (offline)
    python -m training.evaluation.paper_eval synthetic --partners llm       # LLM partners (IBTS_LLM_* settings)
    python -m training.evaluation.paper_eval render                         # figures and tables again from the JSON

* **simulated**: each method's shipped policy (`agents/zoo/<setting>/<method>`: SP, FCP, MEP, GAMMA, IBTS)
  plays every seat of every study setting with held-out partners in the other seats: the self-play teams of
  unseen seeds (`sp-heldout-*`), the scripted greedy cook, a random agent and, where the setting has one,
  the human proxy (`hproxy`). A cell is the mean over partners of each partner's mean score, with the
  standard error of that mean (the partners' standard errors over their games, combined).
* **synthetic**: the same policies with the three personality partners (agreeable, extraverted, neurotic)
  in the other seats: the scripted personas of `agents.personas`, or LLM partners (`llm:<persona>`). A
  cell is the mean over seats and episodes, with its standard error. Figure 4 is, per persona, the
  relative improvement of IBTS over FCP, MEP and GAMMA per setting; the table ends with each method's mean
  over the whole synthetic evaluation, beside the paper's.

Every game of one setting is played in one batch (`agents.match.play_games`), in `--workers` processes
over settings. Episode e has seed `seed + e`, as `training.evaluate` and `training.evaluation.heldout`, so a cell
equals what those commands report for the same seats. Results are written to `--out` (default
`results/paper_eval/`): `<name>.json` (every game's score, the command, the git commit, wall time), `<name>.md`
and `<name>.png`; `render` rebuilds the last two from the first. A method missing from a setting's zoo
is listed in the JSON's `missing` and left blank in the figures.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import tyro
from scipy import stats

from overcooked.rules import RulesConfig
from training.evaluate import WORK, defined_mean, seat_work, work_text
from training.evaluation.heldout import HUMAN_PROXY, held_out_partners, method_order
from training.evaluation.pages import page_problem, refill_page
from training.experiments.methods import paper_methods
from training.tracking import dirty_paths, head, toplevel

SETTINGS = ("forced_coordination", "pipeline", "asymmetric_advantages",
            "forced_coordination_3", "pipeline_3", "asymmetric_advantages_3")
"""The paper's six study settings (layout and team size)."""
SHORT = {"forced_coordination": "FC-2", "pipeline": "PL-2", "asymmetric_advantages": "AA-2",
         "forced_coordination_3": "FC-3", "pipeline_3": "PL-3", "asymmetric_advantages_3": "AA-3"}
METHODS = paper_methods()
BASELINES = ("fcp", "mep", "gamma")
"""The methods Figure 4 compares IBTS with."""
PERSONAS = ("agreeable", "extraverted", "neurotic")
PAPER_SYNTHETIC_MEAN = {"ibts": 186.9, "gamma": 158.6, "mep": 133.7, "fcp": 110.6}
"""The paper's mean score per method over its synthetic (GPT-5-mini persona) evaluation."""
PAPER_IN_DISTRIBUTION = {("pipeline", "ibts"): 231.7, ("pipeline", "mep"): 198.8, ("pipeline_3", "ibts"): 148.3,
                         ("pipeline_3", "mep"): 126.6, ("asymmetric_advantages", "sp"): 800.9,
                         ("asymmetric_advantages", "ibts"): 775.7}
"""The in-distribution scores the paper's text quotes from its Figure 3 (mean over 3 seeds)."""


Work = dict[str, dict[str, dict[str, list[float | None]]]]
"""method -> partner -> {share, idle} -> the method's seat in each game, as `scores` (None: its team did no chain)."""

@dataclass(frozen=True)
class Common:
    """Options of both evaluations."""

    episodes: int = 5
    """Episodes per partner and seat."""
    seed: int = 0
    """Seed of the first episode."""
    settings: tuple[str, ...] = SETTINGS
    methods: tuple[str, ...] = METHODS
    zoo: str = "agents/zoo"
    out: str = "results/paper_eval"
    workers: int = min(2, os.cpu_count() or 1)
    """Processes, one setting at a time each."""
    batch: int = 96
    """Games played together at most (memory grows with it: every game keeps its history)."""
    page: str = ""
    """Also write each result's table into this page's `<!-- paper_eval:<name> -->` block
    (docs/results/paper-evaluations.md; `training.evaluation.pages`)."""


@dataclass(frozen=True)
class Simulated(Common):
    """Figure 3: every method with held-out learned, scripted and human-proxy partners."""

    name: str = "simulated"
    """Result file stem under --out."""


@dataclass(frozen=True)
class Synthetic(Common):
    """Figure 4: every method with personality partners."""

    partners: Literal["personas", "llm"] = "personas"
    """Scripted personas (offline) or LLM partners (needs IBTS_LLM_MODEL and an endpoint or a cache)."""
    personas: tuple[str, ...] = PERSONAS
    horizon: int = 400
    """Steps per game. The paper's is 400; a real LLM answers in about 2 s a step, so an LLM run on this machine
    plays fewer (the result records it)."""
    name: str = ""
    """Result file stem under --out; default synthetic_<partners>."""


@dataclass(frozen=True)
class Render:
    """Draw the figures and tables again from the result files."""

    out: str = "results/paper_eval"
    names: tuple[str, ...] = ("simulated", "synthetic_personas")
    page: str = ""
    """Also write each result's table into this page's `<!-- paper_eval:<name> -->` block
    (docs/results/paper-evaluations.md; `training.evaluation.pages`)."""


@dataclass(frozen=True)
class Job:
    """All games of one setting: the focal policy of each method at each seat, with one partner spec elsewhere."""

    setting: str
    methods: tuple[str, ...]
    partners: tuple[tuple[str, str], ...]
    """(partner name, agent spec) pairs."""
    episodes: int
    seed: int
    zoo: str
    batch: int
    horizon: int = 400


def run_job(job: Job) -> tuple[str, dict[str, dict[str, list[float]]], Work, float]:
    """Scores[method][partner] (seat-major, then episode) of one setting, its work and the seconds it took.

    The work is how the method worked in each of those games: its seat's chain share and idle share
    (`training.evaluate.seat_work`).
    """
    import torch

    from agents.match import play_games
    from agents.specs import load_agent
    from overcooked.layouts import get_layout

    torch.set_num_threads(1)
    started = time.perf_counter()
    layout = get_layout(job.setting)
    rules = RulesConfig(horizon=job.horizon)
    games = [(method, partner, seat, episode) for method in job.methods for partner, _ in job.partners
             for seat in range(layout.n_agents) for episode in range(job.episodes)]
    specs = dict(job.partners)
    scores: dict[str, dict[str, list[float]]] = {m: {p: [] for p, _ in job.partners} for m in job.methods}
    work: Work = {m: {p: {measure: [] for measure in WORK} for p, _ in job.partners} for m in job.methods}
    for start in range(0, len(games), job.batch):
        chunk = games[start:start + job.batch]
        lineups = []
        for method, partner, seat, _ in chunk:
            seats = [specs[partner]] * layout.n_agents
            seats[seat] = str(Path(job.zoo) / job.setting / method)
            lineups.append([load_agent(spec) for spec in seats])
        results = play_games(layout, lineups, rules=rules, seeds=[job.seed + episode for *_, episode in chunk])
        measured = seat_work(layout, results, rules)
        for k, ((method, partner, seat, _), result) in enumerate(zip(chunk, results, strict=True)):
            scores[method][partner].append(float(result.score))
            for measure in WORK:
                value = float(measured[measure][k, seat])
                work[method][partner][measure].append(None if np.isnan(value) else round(value, 4))
    return job.setting, scores, work, time.perf_counter() - started


def git_commit(out: str) -> dict[str, Any]:
    """The commit the results were made at, and whether the tree had changes outside `out` (earlier results)."""
    commit, top = head(), toplevel()
    if commit is None or top is None:
        return {"git_commit": None, "git_dirty": None}
    return {"git_commit": commit, "git_dirty": bool(dirty_paths(top, Path(out), untracked=False))}


def run_jobs(jobs: Sequence[Job], workers: int) -> tuple[dict[str, dict[str, dict[str, list[float]]]],
                                                        dict[str, Work], dict[str, float]]:
    """Every job's scores, work and seconds by setting, in `workers` processes (1: in this process)."""
    if workers <= 1:
        done = [run_job(job) for job in jobs]
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            done = list(pool.map(run_job, jobs))
    return ({s: scores for s, scores, _, _ in done}, {s: work for s, _, work, _ in done},
            {s: seconds for s, *_, seconds in done})


def present(config: Common) -> tuple[dict[str, tuple[str, ...]], list[str]]:
    """Per setting, the methods whose policy is in the zoo; and 'setting/method' of those that are not."""
    found, missing = {}, []
    for setting in config.settings:
        folder = Path(config.zoo) / setting
        found[setting] = tuple(m for m in config.methods if (folder / m / "meta.json").exists())
        missing += [f"{setting}/{m}" for m in config.methods if m not in found[setting]]
    return found, missing


def simulated(config: Simulated, argv: Sequence[str]) -> dict[str, Any]:
    found, missing = present(config)
    jobs = [Job(s, found[s], tuple(held_out_partners(Path(config.zoo) / s).items()), config.episodes, config.seed,
                config.zoo, config.batch) for s in config.settings if found[s]]
    started, commit = time.perf_counter(), git_commit(config.out)  # the code that runs, not the tree at the end
    scores, work, seconds = run_jobs(jobs, config.workers)
    return {"kind": "simulated", "command": command(argv), **commit, "episodes": config.episodes,
            "seed": config.seed, "missing": missing, "wall_time_s": time.perf_counter() - started,
            "setting_time_s": seconds, "machine": machine(),
            "scores": {s: scores[s] for s in config.settings if s in scores},
            "work": {s: work[s] for s in config.settings if s in work}}


def synthetic(config: Synthetic, argv: Sequence[str]) -> dict[str, Any]:
    found, missing = present(config)
    prefix = "persona" if config.partners == "personas" else "llm"
    if config.partners == "llm":
        from agents.llm import LLMSettings

        LLMSettings.from_env()  # a missing setting is an error now, not 1,000 STAY actions later
    if config.horizon < 1:
        raise SystemExit(f"--horizon must be at least 1 step, got {config.horizon}")
    jobs = [Job(s, found[s], tuple((p, f"{prefix}:{p}") for p in config.personas), config.episodes, config.seed,
                config.zoo, config.batch, config.horizon) for s in config.settings if found[s]]
    started, commit = time.perf_counter(), git_commit(config.out)  # the code that runs, not the tree at the end
    # LLM partners share one client (its cache, budget and rate limit) only within a process: one process.
    scores, work, seconds = run_jobs(jobs, 1 if config.partners == "llm" else config.workers)
    result = {"kind": "synthetic", "partners": config.partners, "command": command(argv), **commit,
              "episodes": config.episodes, "seed": config.seed, "horizon": config.horizon, "missing": missing,
              "wall_time_s": time.perf_counter() - started, "setting_time_s": seconds, "machine": machine(),
              "scores": {p: {s: {m: scores[s][m][p] for m in scores[s]} for s in config.settings if s in scores}
                         for p in config.personas},
              "work": {p: {s: {m: work[s][m][p] for m in work[s]} for s in config.settings if s in work}
                       for p in config.personas}}
    if config.partners == "llm":
        from agents.llm import LLMSettings, shared_client

        settings = LLMSettings.from_env()
        result["llm"] = {"model": settings.model, "constrain": settings.constrain, "sampling": settings.sampling(),
                         **shared_client(settings).stats.to_dict()}
    return result


def command(argv: Sequence[str]) -> str:
    return " ".join(["python -m training.evaluation.paper_eval", *argv])


def machine() -> dict[str, Any]:
    load = os.getloadavg() if hasattr(os, "getloadavg") else (math.nan,) * 3
    return {"cpus": os.cpu_count(), "load_at_end": [round(x, 2) for x in load]}


# ---- statistics -------------------------------------------------------------------------------------------


def mean_se(values: Sequence[float]) -> tuple[float, float]:
    """Mean and standard error of the mean (scipy's, ddof 1; 0 for one value)."""
    if len(values) < 2:
        return float(np.mean(values)), 0.0
    return float(np.mean(values)), float(stats.sem(values))


def partner_mean_se(by_partner: dict[str, list[float]]) -> tuple[float, float]:
    """Mean over partners of each partner's mean, and its standard error (independent partners' s.e. combined).

    Examples:
        >>> partner_mean_se({"a": [10.0, 10.0], "b": [20.0, 20.0]})
        (15.0, 0.0)
    """
    cells = [mean_se(v) for v in by_partner.values() if v]
    means, errors = zip(*cells, strict=True)
    return float(np.mean(means)), float(math.sqrt(sum(e * e for e in errors)) / len(errors))


def relative_improvement(ibts: float, baseline: float) -> float | None:
    """(IBTS - baseline) / baseline, or None when the baseline scored nothing (no ratio exists).

    Examples:
        >>> relative_improvement(150.0, 100.0)
        0.5
        >>> relative_improvement(10.0, 0.0) is None
        True
    """
    return None if baseline <= 0 else (ibts - baseline) / baseline


def synthetic_cells(result: dict[str, Any]) -> dict[str, dict[str, dict[str, tuple[float, float]]]]:
    """Scores as persona -> setting -> method -> (mean, s.e.) over seats and episodes."""
    return {p: {s: {m: mean_se(v) for m, v in methods.items()} for s, methods in settings.items()}
            for p, settings in result["scores"].items()}


def synthetic_means(result: dict[str, Any]) -> dict[str, tuple[float, int]]:
    """Each method's mean over every (persona, setting) cell it played, equally weighted, and how many cells."""
    cells = synthetic_cells(result)
    methods = sorted({m for settings in cells.values() for ms in settings.values() for m in ms}, key=method_order)
    played = {m: [ms[m][0] for settings in cells.values() for ms in settings.values() if m in ms] for m in methods}
    return {m: (float(np.mean(values)), len(values)) for m, values in played.items()}


# ---- tables and figures -----------------------------------------------------------------------------------


def work_table(by_setting: dict[str, Work], methods: list[str]) -> list[str]:
    """Markdown lines: each method's chain share · idle share at its seat, pooled over a setting's partners and games.

    '–' where the result was made before they were kept.
    """
    settings = list(by_setting)
    lines = ["| chain share · idle | " + " | ".join(SHORT.get(s, s) for s in settings) + " |",
             "|---" * (len(settings) + 1) + "|"]
    for method in methods:
        cells = []
        for s in settings:
            by_partner = by_setting[s].get(method)
            if not by_partner:
                cells.append("–")
                continue
            pooled = {m: [v for work in by_partner.values() for v in work[m] if v is not None] for m in WORK}
            cells.append(work_text(*(defined_mean(pooled[m] or [np.nan]) for m in WORK)))
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    return lines


def simulated_table(result: dict[str, Any]) -> str:
    settings = list(result["scores"])
    methods = sorted({m for s in settings for m in result["scores"][s]}, key=method_order)
    lines = ["| method | " + " | ".join(SHORT.get(s, s) for s in settings) + " |", "|---" * (len(settings) + 1) + "|"]
    for method in methods:
        cells = []
        for s in settings:
            by_partner = result["scores"][s].get(method)
            cells.append("–" if not by_partner else "{:.0f} ± {:.0f}".format(*partner_mean_se(by_partner)))
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    partners = sorted({p for s in settings for ms in result["scores"][s].values() for p in ms})
    if "work" in result:
        lines += ["", *work_table(result["work"], methods)]
    lines += ["", f"Mean over held-out partners ({', '.join(partners)}; `{HUMAN_PROXY}` where the setting has one) ± "
              f"s.e.; {result['episodes']} episodes per partner and seat, every seat, one trained policy per method."
              + (" The second table: the policy's share of its team's soup chain · its share of idle steps at its "
                 "seat, over the same games (`overcooked.measures`)." if "work" in result else "")]
    quoted = [f"{SHORT[s]} {m.upper()} {v}" for (s, m), v in PAPER_IN_DISTRIBUTION.items() if s in settings]
    if quoted:
        lines.append(f"The paper's Figure 3 (its own in-distribution partners, 3 seeds): {', '.join(quoted)}.")
    if result["missing"]:
        lines.append(f"Not in the zoo: {', '.join(result['missing'])}.")
    return "\n".join(lines) + "\n"


def synthetic_table(result: dict[str, Any]) -> str:
    cells = synthetic_cells(result)
    lines = []
    for persona, settings in cells.items():
        names = list(settings)
        methods = sorted({m for ms in settings.values() for m in ms}, key=method_order)
        lines += [f"**{persona}**", "", "| method | " + " | ".join(SHORT.get(s, s) for s in names) + " |",
                  "|---" * (len(names) + 1) + "|"]
        for method in methods:
            row = ["{:.0f} ± {:.0f}".format(*settings[s][method]) if method in settings[s] else "–" for s in names]
            lines.append(f"| {method} | " + " | ".join(row) + " |")
        lines += ["", "| IBTS relative improvement | " + " | ".join(SHORT.get(s, s) for s in names) + " |",
                  "|---" * (len(names) + 1) + "|"]
        for base in BASELINES:
            row = []
            for s in names:
                ms = settings[s]
                gain = relative_improvement(ms["ibts"][0], ms[base][0]) if "ibts" in ms and base in ms else None
                row.append("–" if gain is None else f"{100 * gain:+.0f}%")
            lines.append(f"| IBTS vs {base.upper()} | " + " | ".join(row) + " |")
        lines.append("")
    if "work" in result:
        methods = sorted({m for settings in result["work"].values() for ms in settings.values() for m in ms},
                         key=method_order)
        pooled: dict[str, Work] = {}
        for persona, settings in result["work"].items():
            for s, by_method in settings.items():
                for m, work in by_method.items():
                    pooled.setdefault(s, {}).setdefault(m, {})[persona] = work
        lines += ["How each policy worked with every persona (its share of the team's soup chain · its share of idle "
                  "steps at its seat, `overcooked.measures`):", "", *work_table(pooled, methods), ""]
    means = synthetic_means(result)
    lines += ["Mean over the synthetic evaluation (every persona and setting, equally weighted):", "",
              "| method | ours | cells | paper (18 cells) |", "|---|---|---|---|"]
    lines += [f"| {m} | {v:.1f} | {n} | {PAPER_SYNTHETIC_MEAN.get(m, '–')} |" for m, (v, n) in means.items()]
    partners = "the scripted personas (`agents.personas`)" if result["partners"] == "personas" else \
        f"LLM partners ({result.get('llm', {}).get('model', '?')})"
    lines += ["", f"Partners: {partners} in every other seat; {result['episodes']} episodes per seat. "
              "The paper's partners were GPT-5-mini with persona prompts."]
    if result["missing"]:
        lines.append(f"Not in the zoo: {', '.join(result['missing'])}.")
    return "\n".join(lines) + "\n"


def simulated_figure(result: dict[str, Any], out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    settings = list(result["scores"])
    methods = sorted({m for s in settings for m in result["scores"][s]}, key=method_order)
    fig, ax = plt.subplots(figsize=(10, 4))
    width = 0.8 / len(methods)
    for k, method in enumerate(methods):
        xs, means, errors = [], [], []
        for i, s in enumerate(settings):
            if method in result["scores"][s]:
                mean, se = partner_mean_se(result["scores"][s][method])
                xs.append(i + (k - (len(methods) - 1) / 2) * width)
                means.append(mean)
                errors.append(se)
        ax.bar(xs, means, width, yerr=errors, capsize=2, label=method.upper())
    ax.set_xticks(range(len(settings)), [SHORT.get(s, s) for s in settings])
    ax.set(ylabel="team score per 400 steps", title="Held-out partners (mean over partners ± s.e.)")
    ax.legend(ncol=len(methods), fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def synthetic_figure(result: dict[str, Any], out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import TwoSlopeNorm

    cells = synthetic_cells(result)
    personas = list(cells)
    settings = list(next(iter(cells.values())))
    gains = np.full((len(personas), len(BASELINES), len(settings)), np.nan)
    for p, persona in enumerate(personas):
        for b, base in enumerate(BASELINES):
            for s, setting in enumerate(settings):
                ms = cells[persona][setting]
                if "ibts" in ms and base in ms:
                    gain = relative_improvement(ms["ibts"][0], ms[base][0])
                    gains[p, b, s] = np.nan if gain is None else 100 * gain
    finite = gains[np.isfinite(gains)]
    bound = max(1.0, float(np.abs(finite).max())) if finite.size else 1.0
    norm = TwoSlopeNorm(vmin=-bound, vcenter=0.0, vmax=bound)
    fig, axes = plt.subplots(1, len(personas), figsize=(4.2 * len(personas), 2.6), squeeze=False)
    for p, (ax, persona) in enumerate(zip(axes[0], personas, strict=True)):
        image = ax.imshow(np.ma.masked_invalid(gains[p]), cmap="RdBu", norm=norm, aspect="auto")
        ax.set_xticks(range(len(settings)), [SHORT.get(s, s) for s in settings], fontsize=8)
        ax.set_yticks(range(len(BASELINES)), [f"vs {b.upper()}" for b in BASELINES] if p == 0 else [], fontsize=8)
        ax.set_title(persona, fontsize=10)
        for b in range(len(BASELINES)):
            for s in range(len(settings)):
                value = gains[p, b, s]
                dark = not np.isnan(value) and abs(value) > 0.6 * bound
                ax.text(s, b, "n/a" if np.isnan(value) else f"{value:+.0f}%", ha="center", va="center", fontsize=7,
                        color="white" if dark else "black")
    fig.colorbar(image, ax=axes[0].tolist(), label="IBTS relative improvement [%]", shrink=0.9)
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return out


def write(result: dict[str, Any], out: Path, name: str) -> list[Path]:
    """The result's JSON, then its table and figure."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{name}.json"
    path.write_text(json.dumps(result, indent=1) + "\n")
    return [path, *render(result, out, name)]


def result_table(result: dict[str, Any]) -> str:
    """The markdown table of a result file, of either kind."""
    return simulated_table(result) if result["kind"] == "simulated" else synthetic_table(result)


def render(result: dict[str, Any], out: Path, name: str) -> list[Path]:
    if result["kind"] == "simulated":
        table, figure = simulated_table(result), simulated_figure(result, out / f"{name}.png")
    else:
        table, figure = synthetic_table(result), synthetic_figure(result, out / f"{name}.png")
    (out / f"{name}.md").write_text(table)
    return [out / f"{name}.md", figure]


def check(config: Common) -> str | None:
    """What is wrong with the options, or None."""
    unknown = [s for s in config.settings if s not in SHORT]
    if unknown:
        return f"unknown setting(s) {', '.join(unknown)}; the study settings are {', '.join(SETTINGS)}"
    if config.episodes < 1 or config.batch < 1 or config.workers < 1:
        return "--episodes, --batch and --workers must be at least 1"
    if not Path(config.zoo).is_dir():
        return f"no zoo directory {config.zoo!r}"
    if isinstance(config, Synthetic):
        bad = [p for p in config.personas if p not in PERSONAS]
        if bad:
            return f"unknown persona(s) {', '.join(bad)}; known: {', '.join(PERSONAS)}"
    return None


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    config = tyro.extras.subcommand_cli_from_dict(
        {"simulated": Simulated, "synthetic": Synthetic, "render": Render}, args=argv)
    if problem := page_problem(config.page):
        print(f"error: {problem}", file=sys.stderr)
        return 2
    if isinstance(config, Render):
        tables = {}
        for name in config.names:
            path = Path(config.out) / f"{name}.json"
            if not path.exists():
                print(f"error: no result file {path}", file=sys.stderr)
                return 2
            result = json.loads(path.read_text())
            for written in render(result, Path(config.out), name):
                print(written)
            tables[f"paper_eval:{name}"] = result_table(result)
        if config.page:
            refill_page(Path(config.page), tables)
        return 0
    problem = check(config)
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        return 2
    try:
        if isinstance(config, Simulated):
            result, name = simulated(config, argv), config.name
        else:
            result, name = synthetic(config, argv), config.name or f"synthetic_{config.partners}"
    except ValueError as error:  # a bad agent spec or LLM setting, named by its message
        print(f"error: {error}", file=sys.stderr)
        return 2
    for written in write(result, Path(config.out), name):
        print(written)
    print(result_table(result))
    if config.page:
        refill_page(Path(config.page), {f"paper_eval:{name}": result_table(result)})
    return 0


if __name__ == "__main__":
    sys.exit(main())
