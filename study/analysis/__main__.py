"""The paper's human-study analysis of a release: `python -m study.analysis DIR --out REPORT`.

Writes REPORT/results.json (every number), REPORT/report.md (the tables) and the figures
REPORT/scores.png and REPORT/questionnaires.png. docs/analysis.md describes each test and choice.
"""

from __future__ import annotations

import json
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import tyro

from study.analysis import figures
from study.analysis.hypotheses import (
    ALL_PAIRS,
    MIN_PAIRS,
    PLANNED_PAIRS,
    Comparison,
    PositionCheck,
    Summary,
    compare_partners,
    position_checks,
    stars,
    summarise,
)
from study.analysis.load import (
    CONDITIONS,
    HUMAN,
    MEASURES,
    PARTNERS,
    RAW_TLX,
    TEAM_SUBSCALES,
    TLX_SUBSCALES,
    Metric,
    ReleaseError,
    analysed_games,
    layout_label,
    layout_order,
    load_release,
    measure_scores,
    position_scores,
    seat_work,
    subscale_scores,
    unit_scores,
)


@dataclass(frozen=True)
class AnalysisConfig:
    """Options of the analysis; the defaults are the paper's."""

    release: Annotated[Path, tyro.conf.Positional]
    """Release directory (games.parquet, questionnaires.parquet, ...; docs/release.md)."""
    out: Path = Path("report")
    """Directory for results.json, report.md and the figures (created)."""
    metric: Metric = "points"
    """`points`: what participants saw (delivery reward x soups); `score`: the team score with shaping."""
    pairs: Literal["planned", "all"] = "planned"
    """`planned`: IBTS vs MEP and IBTS vs GAMMA (the paper); `all`: also MEP vs GAMMA (Holm over three)."""
    min_pairs: int = MIN_PAIRS
    """Fewest units with both partners for a test; fewer gives a `not enough data` cell (at least 3)."""
    is_partial_included: bool = False
    """Also analyse partial games (default: complete games only; excluded games never)."""


@dataclass(frozen=True)
class Analysis:
    """Everything the report shows; `results.json` is this, as JSON."""

    release: str
    metric: str
    pairs: list[tuple[str, str]]
    min_pairs: int
    games_used: int
    games_left_out: dict[str, int]
    """Games not analysed, by status."""
    layouts: dict[str, list[str]]
    scores: list[Summary]
    comparisons: list[Comparison]
    positions: list[PositionCheck]
    orders: dict[str, dict[str, dict[str, int]]]
    """Per condition, partner -> block -> units that met the partner in that block."""
    questionnaire: list[Summary]
    questionnaire_comparisons: list[Comparison]
    notes: list[str] = field(default_factory=list)
    measures: list[Summary] = field(default_factory=list)
    """Teamwork measures per condition x `measure:layout` x partner (docs/measures.md); exploratory."""
    measure_comparisons: list[Comparison] = field(default_factory=list)
    seat_work: dict[str, dict[str, dict[str, Any]]] = field(default_factory=dict)
    """Per condition and partner, by seat role: mean chain share and hand-offs (`load.seat_work`)."""


def analyse(config: AnalysisConfig) -> Analysis:
    """Run every test of the paper's human-study analysis on a release.

    Raises:
        ReleaseError: the release does not fit docs/release.md.
        ValueError: `min_pairs` is below 3 (Shapiro-Wilk needs three values).
    """
    if config.min_pairs < 3:
        raise ValueError(f"min_pairs must be at least 3 (Shapiro-Wilk needs 3 values), not {config.min_pairs}")
    release = load_release(config.release)
    games = analysed_games(release.games, is_partial_included=config.is_partial_included)
    left_out = release.games[~release.games.index.isin(games.index)]["status"].value_counts()
    pairs = list(PLANNED_PAIRS if config.pairs == "planned" else ALL_PAIRS)
    notes = [f"condition {c}: no analysable games" for c in CONDITIONS if c not in set(games["condition"])]
    scores = unit_scores(games, config.metric)
    several = scores[scores["n_games"] > 1]
    if len(several):
        notes.append(f"{len(several)} unit x layout x partner cells had several games; each unit's mean is used")
    questionnaire = subscale_scores(release.questionnaires)
    questionnaire = questionnaire.assign(family=questionnaire["instrument"] + ":" + questionnaire["subscale"])
    rated = questionnaire[questionnaire["partner"] != HUMAN]
    orders: dict[str, dict[str, dict[str, int]]] = {}
    for condition, rows in games.groupby("condition", sort=True):
        table = rows.drop_duplicates(["unit", "block"]).pivot_table(index="partner", columns="block", values="unit",
                                                                    aggfunc="nunique", fill_value=0)
        orders[str(condition)] = {str(p): {str(b): int(n) for b, n in r.items()} for p, r in table.iterrows()}
    measured: list[Summary] = []
    measure_comparisons: list[Comparison] = []
    work: dict[str, dict[str, dict[str, Any]]] = {}
    if release.measures is None:
        notes.append("no measures.parquet (a release made before it existed): no teamwork measures")
    else:
        values = measure_scores(games, release.measures)
        measured = summarise(values, family="family")
        measure_comparisons = compare_partners(values, family="family", pairs=pairs, min_pairs=config.min_pairs)
        work = seat_work(games, release.measures)
    return Analysis(
        release=str(release.path), metric=config.metric, pairs=pairs, min_pairs=config.min_pairs,
        games_used=len(games), games_left_out={str(k): int(v) for k, v in left_out.items()},
        layouts=layout_order(games), scores=summarise(scores, family="layout"),
        comparisons=compare_partners(scores, family="layout", pairs=pairs, min_pairs=config.min_pairs),
        positions=position_checks(position_scores(games, config.metric), min_pairs=config.min_pairs),
        orders=orders, questionnaire=summarise(questionnaire, family="family"),
        questionnaire_comparisons=compare_partners(rated, family="family", pairs=pairs, min_pairs=config.min_pairs),
        notes=notes, measures=measured, measure_comparisons=measure_comparisons, seat_work=work)


def _number(value: float | None, digits: int = 1) -> str:
    return "–" if value is None else f"{value:.{digits}f}"


def _p(value: float | None) -> str:
    return "–" if value is None else f"{value:.3g}" if value >= 0.001 else f"{value:.1e}"


def _mean_sem(cell: Summary | None, digits: int = 1) -> str:
    if cell is None or cell.mean is None:
        return "not enough data"
    sem = "" if cell.sem is None else f" ± {cell.sem:.{digits}f}"
    return f"{cell.mean:.{digits}f}{sem} (n={cell.n})"


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header), *("| " + " | ".join(r) + " |" for r in rows)]


def _find(summaries: list[Summary], condition: str, family: str, partner: str) -> Summary | None:
    return next((s for s in summaries if (s.condition, s.family, s.partner) == (condition, family, partner)), None)


def _test_rows(comparisons: list[Comparison], condition: str, label: Any) -> list[list[str]]:
    rows = []
    for c in comparisons:
        if c.condition != condition:
            continue
        verdict = (stars(c.p_holm) or "n.s.") if c.is_tested else (
            "not enough data" if c.note.startswith("not enough data") else "no test")
        shapiro = "–" if c.shapiro_w is None else f"{_number(c.shapiro_w, 3)} ({_p(c.shapiro_p)})"
        levene = "–" if c.levene_w is None else f"{_number(c.levene_w, 2)} ({_p(c.levene_p)})"
        rows.append([label(c.family), f"{c.a} vs {c.b}", str(c.n), shapiro, levene, _number(c.wilcoxon_w),
                     _p(c.p), _p(c.p_holm), _number(c.rank_biserial, 2), verdict, c.note])
    return rows


_TEST_HEADER = ["", "comparison", "pairs", "Shapiro–Wilk W (p)", "Levene W (p)", "Wilcoxon W", "p", "p (Holm)",
                "r (rank-biserial)", "sig.", "note"]


def render_markdown(analysis: Analysis) -> str:
    """The report: per condition the paper's score table and tests, then questionnaires and the order check."""
    unit = {"1h1a": "participant", "2h1a": "team"}
    lines = [f"# Human-study analysis of `{analysis.release}`", "",
             f"Metric: `{analysis.metric}` per game, averaged per unit (participant in 1h1a, team in 2h1a) and "
             f"layout x partner. {analysis.games_used} games analysed; left out by status: "
             f"{analysis.games_left_out or 'none'}. Paired Wilcoxon signed-rank tests (two-sided), Holm-corrected "
             f"within each layout over {', '.join(f'{a} vs {b}' for a, b in analysis.pairs)}; a test needs "
             f"{analysis.min_pairs} pairs. Markers: * p < 0.05, ** p < 0.01, *** p < 0.001 (Holm). Mean ± SEM.",
             "", *(f"- {note}" for note in analysis.notes), *([""] if analysis.notes else []),
             "![task score](scores.png)", ""]
    for condition, layouts in analysis.layouts.items():
        lines += [f"## Task score, {condition} (unit: {unit.get(condition, 'unit')})", ""]
        rows = [[layout_label(layout), *(_mean_sem(_find(analysis.scores, condition, layout, p)) for p in PARTNERS)]
                for layout in layouts]
        lines += [*_table(["layout", *PARTNERS], rows), ""]
        in_order = sorted((c for c in analysis.comparisons if c.condition == condition and c.family in layouts),
                          key=lambda c: layouts.index(c.family))
        lines += [*_table(_TEST_HEADER, _test_rows(in_order, condition, layout_label)), ""]
    lines += ["## Questionnaires", "",
              "Team effectiveness (1–5, higher is better; reverse-keyed items flipped) and NASA-TLX (0–100, higher "
              "is more workload; raw TLX = mean of the six subscales), one value per unit and partner. In 2h1a the "
              f"`{HUMAN}` column is the rating of the human teammate, pooled over blocks, as a reference. "
              "The tests are exploratory (the paper reports these ratings descriptively).", "",
              "![questionnaires](questionnaires.png)", ""]
    for condition in sorted({s.condition for s in analysis.questionnaire}):
        partners = [p for p in (*PARTNERS, HUMAN) if any(s.condition == condition and s.partner == p
                                                         for s in analysis.questionnaire)]
        families = [f"team_effectiveness:{s}" for s in TEAM_SUBSCALES]
        families += [f"nasa_tlx:{s}" for s in (RAW_TLX, *TLX_SUBSCALES)]
        rows = [[family.replace(":", ": "), *(_mean_sem(_find(analysis.questionnaire, condition, family, p), 2)
                                              for p in partners)]
                for family in families if any(s.family == family for s in analysis.questionnaire)]
        lines += [f"### {condition}", "", *_table(["subscale", *partners], rows), ""]
        lines += [*_table(_TEST_HEADER, _test_rows(analysis.questionnaire_comparisons, condition, str)), ""]
    if analysis.measures:
        lines += ["## Teamwork measures (exploratory)", "",
                  "How each team worked, from `measures.parquet` (docs/measures.md): "
                  + "; ".join(f"`{name}`: {meaning}" for name, meaning in MEASURES.items())
                  + ". One value per unit, layout and partner (the mean over its games), and the same paired tests "
                    "as the score, Holm-corrected within each measure and layout. Exploratory: the paper reports "
                    "no such measure.", "", "![who did what](teamwork.png)", ""]
        for condition, layouts in analysis.layouts.items():
            rows = [[f"{name} {layout_label(layout)}",
                     *(_mean_sem(_find(analysis.measures, condition, f"{name}:{layout}", p), 2) for p in PARTNERS)]
                    for name in MEASURES for layout in layouts
                    if any(s.family == f"{name}:{layout}" and s.condition == condition for s in analysis.measures)]
            tests = [c for c in analysis.measure_comparisons if c.condition == condition]
            lines += [f"### {condition}", "", *_table(["measure", *PARTNERS], rows), "",
                      *_table(_TEST_HEADER, _test_rows(tests, condition, str)), ""]
    lines += ["## Counterbalancing: score by position in the order", "",
              "Mean score by the block in which the partner was met (all partners together), and a Friedman test "
              "over the positions on units with every position (exploratory: a small p means learning or fatigue "
              "across blocks, which a balanced order spreads evenly over the partners).", ""]
    width = max((len(c.positions) for c in analysis.positions), default=0)
    rows = []
    for check in analysis.positions:
        cells = [_mean_sem(s) for s in check.positions] + [""] * (width - len(check.positions))
        rows.append([check.condition, layout_label(check.layout), *cells, str(check.n_complete),
                     _number(check.friedman_chi2, 2), _p(check.friedman_p), check.note])
    header = ["condition", "layout", *(f"block {i}" for i in range(width)), "units", "Friedman χ²", "p", "note"]
    lines += [*_table(header, rows), ""]
    for condition, table in analysis.orders.items():
        blocks = sorted({b for counts in table.values() for b in counts}, key=int)
        order_rows = [[partner, *(str(counts.get(b, 0)) for b in blocks)] for partner, counts in table.items()]
        lines += [f"Units meeting each partner per block, {condition}:", "",
                  *_table(["partner", *(f"block {b}" for b in blocks)], order_rows), ""]
    return "\n".join(lines)


def write_report(analysis: Analysis, out: Path) -> dict[str, Path]:
    """Write results.json, report.md, scores.png and questionnaires.png into `out`; return their paths."""
    out.mkdir(parents=True, exist_ok=True)
    paths = {"results": out / "results.json", "report": out / "report.md", "scores": out / "scores.png",
             "questionnaires": out / "questionnaires.png"}
    paths["results"].write_text(json.dumps(asdict(analysis), indent=1, allow_nan=False) + "\n")
    paths["report"].write_text(render_markdown(analysis) + "\n")
    ylabel = "points" if analysis.metric == "points" else "team score (shaped)"
    figures.score_figure(analysis.scores, analysis.comparisons, analysis.layouts, paths["scores"], ylabel=ylabel)
    conditions = sorted({s.condition for s in analysis.questionnaire})
    figures.questionnaire_figure(analysis.questionnaire, conditions, paths["questionnaires"])
    if analysis.seat_work:
        paths["teamwork"] = figures.teamwork_figure(analysis.seat_work, out / "teamwork.png")
    return paths


def main(argv: list[str] | None = None) -> int:
    """Parse the command line, run the analysis and write the report; 2 on a release that does not fit."""
    config = tyro.cli(AnalysisConfig, args=argv, description=__doc__.splitlines()[0])
    try:
        analysis = analyse(config)
    except (ReleaseError, ValueError) as error:
        print(f"study.analysis: {error}", file=sys.stderr)
        return 2
    paths = write_report(analysis, config.out)
    for name, path in paths.items():
        print(f"{name}: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
