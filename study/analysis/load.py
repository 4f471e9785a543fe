"""Read a study release (docs/release.md) into tidy pandas tables: one value per unit x layout x partner.

The unit of analysis is the `unit` column: the participant in 1h1a, the team in 2h1a. A unit with several
games in one layout x partner cell is averaged first, so every unit counts once per cell; questionnaire
answers are averaged over a unit's members in the same way (the two humans of a 2h1a team give one rating).
Only the files are read: nothing here imports the server.

Examples:
    >>> layout_label("pipeline_3")
    'PL-3'
    >>> layout_label("forced_coordination")
    'FC-2'
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

Metric = Literal["points", "score"]
METRICS: tuple[Metric, ...] = ("points", "score")
CONDITIONS = ("1h1a", "2h1a")
PARTNERS = ("MEP", "GAMMA", "IBTS")
HUMAN = "Human"
"""Partner label of the human-teammate ratings in 2h1a (the reference bar of the paper's questionnaire figure)."""
STATUSES = ("complete", "partial", "excluded")
TEAM_SUBSCALES = ("fluency", "trust", "satisfaction", "work_balance")
"""Team-effectiveness subscales in the order of the paper's questionnaire figure."""
TLX_SUBSCALES = ("mental", "physical", "temporal", "performance", "effort", "frustration")
RAW_TLX = "raw_tlx"

# The columns the analysis relies on (docs/release.md) and the kind of value each must hold.
GAME_COLUMNS: dict[str, str] = {
    "game_id": "string", "condition": "string", "unit": "string", "block": "integer",
    "position_in_block": "integer", "layout": "string", "partner": "string", "points": "number",
    "score": "number", "deliveries": "number", "status": "string",
}
QUESTIONNAIRE_COLUMNS: dict[str, str] = {
    "participant": "string", "unit": "string", "condition": "string", "block": "integer",
    "partner": "string", "target": "string", "instrument": "string", "item_id": "string",
    "subscale": "string", "scored": "number",
}
MEASURE_COLUMNS: dict[str, str] = {
    "game_id": "string", "seat": "integer", "share": "number", "idle": "number", "hand_offs_given": "number",
    "team_concurrent": "number",
}
MEASURES = {
    "ai_share": "the AI seat's share of the team's soup chain",
    "ai_idle": "the AI seat's idle share of steps",
    "hand_offs": "hand-offs in the game (items put down by one seat, taken by another)",
    "concurrent": "share of steps in which every seat was active",
}
"""The teamwork measures the analysis reports per game (from measures.parquet; docs/measures.md)."""
_LAYOUT_SHORT = {"forced_coordination": "FC", "pipeline": "PL", "asymmetric_advantages": "AA",
                 "cramped_room": "CR", "coordination_ring": "CoR", "counter_circuit": "CC", "open_room": "OR"}


class ReleaseError(ValueError):
    """A directory that is not a release the analysis can read; the message names the file and the problem."""


@dataclass(frozen=True)
class Release:
    """The two tables of a release that the analysis reads, checked against docs/release.md."""

    path: Path
    games: pd.DataFrame
    """One row per game, all statuses."""
    questionnaires: pd.DataFrame
    """One row per answered item."""
    measures: pd.DataFrame | None = None
    """One row per game and seat (measures.parquet); None in releases made before it existed."""


def layout_label(layout: str) -> str:
    """The paper's short name for a layout: initials and the number of agents (`pipeline_3` -> `PL-3`)."""
    base, _, agents = layout.rpartition("_")
    if not (agents.isdigit() and base):
        base, agents = layout, "2"
    return f"{_LAYOUT_SHORT[base]}-{agents}" if base in _LAYOUT_SHORT else layout


def _read_table(path: Path, columns: dict[str, str]) -> pd.DataFrame:
    if not path.is_file():
        raise ReleaseError(f"{path}: file missing (a release has games.parquet and questionnaires.parquet; "
                           "see docs/release.md)")
    try:
        table = pq.read_table(path)
    except (pa.ArrowInvalid, OSError) as error:
        raise ReleaseError(f"{path}: not a readable parquet file ({error})") from error
    missing = [name for name in columns if name not in table.column_names]
    if missing:
        raise ReleaseError(f"{path.name}: missing column(s) {', '.join(missing)} (docs/release.md lists the "
                           f"columns the analysis needs: {', '.join(columns)})")
    problems = []
    for name, kind in columns.items():
        arrow_type = table.schema.field(name).type
        is_fit = {"string": pa.types.is_string(arrow_type) or pa.types.is_large_string(arrow_type),
                  "integer": pa.types.is_integer(arrow_type),
                  "number": pa.types.is_integer(arrow_type) or pa.types.is_floating(arrow_type)}[kind]
        if not (is_fit or pa.types.is_null(arrow_type)):
            problems.append(f"{name} is {arrow_type}, expected {kind}")
    if problems:
        raise ReleaseError(f"{path.name}: " + "; ".join(problems))
    return table.to_pandas()


def _check_values(frame: pd.DataFrame, file: str, column: str, allowed: tuple[str, ...]) -> None:
    found = set(frame[column].dropna().unique())
    unknown = sorted(str(value) for value in found - set(allowed))
    if unknown:
        raise ReleaseError(f"{file}: column {column} holds {', '.join(unknown)}; allowed: {', '.join(allowed)}")


def load_release(path: str | Path) -> Release:
    """Read `games.parquet` and `questionnaires.parquet` from a release directory and check their columns.

    Raises:
        ReleaseError: the directory, a file or a column is missing, a column has the wrong type, or a
            categorical column holds a value docs/release.md does not allow.
    """
    root = Path(path)
    if not root.is_dir():
        raise ReleaseError(f"{root}: not a directory (expected a release written by `python -m server release`)")
    games = _read_table(root / "games.parquet", GAME_COLUMNS)
    questionnaires = _read_table(root / "questionnaires.parquet", QUESTIONNAIRE_COLUMNS)
    for column, allowed in (("condition", CONDITIONS), ("partner", PARTNERS), ("status", STATUSES)):
        _check_values(games, "games.parquet", column, allowed)
    _check_values(questionnaires, "questionnaires.parquet", "condition", CONDITIONS)
    _check_values(questionnaires, "questionnaires.parquet", "partner", PARTNERS)
    _check_values(questionnaires, "questionnaires.parquet", "target", ("ai_partner", "human_teammate", "self"))
    null_scores = games[games["status"] != "excluded"][["points", "score"]].isna().any(axis=None)
    if null_scores:
        raise ReleaseError("games.parquet: a game that is not excluded has no points or score")
    measures = None
    if (root / "measures.parquet").is_file():
        measures = _read_table(root / "measures.parquet", MEASURE_COLUMNS)
        if "ai_seat" not in games.columns:
            raise ReleaseError("games.parquet: no ai_seat column, which measures.parquet needs (docs/release.md)")
    return Release(path=root, games=games, questionnaires=questionnaires, measures=measures)


def analysed_games(games: pd.DataFrame, *, is_partial_included: bool = False) -> pd.DataFrame:
    """The games the analysis uses: complete ones (and partial ones on request); excluded games never."""
    statuses = ("complete", "partial") if is_partial_included else ("complete",)
    return games[games["status"].isin(statuses)]


def layout_order(games: pd.DataFrame) -> dict[str, list[str]]:
    """Layouts per condition in the order they are played (by their median position in the block)."""
    order: dict[str, list[str]] = {}
    for condition, rows in games.groupby("condition", sort=True):
        positions = rows.groupby("layout")["position_in_block"].median().sort_values(kind="stable")
        order[str(condition)] = [str(layout) for layout in positions.index]
    return order


def unit_scores(games: pd.DataFrame, metric: Metric = "points") -> pd.DataFrame:
    """One row per condition x layout x unit x partner: the mean of `metric` over that unit's games there.

    Columns: condition, layout, unit, partner, value, n_games.
    """
    if metric not in METRICS:
        raise ValueError(f"metric must be one of {', '.join(METRICS)}, not {metric!r}")
    keys = ["condition", "layout", "unit", "partner"]
    grouped = games.groupby(keys, as_index=False, sort=True)
    return grouped.agg(value=(metric, "mean"), n_games=(metric, "size"))


def measure_scores(games: pd.DataFrame, measures: pd.DataFrame) -> pd.DataFrame:
    """One row per condition x measure:layout x unit x partner: the unit's mean of each of `MEASURES` there.

    Columns: condition, family (`ai_share:pipeline`, ...), unit, partner, value. A share that is undefined in a
    game (the team did nothing) is left out of that game's mean.
    """
    seats = measures.merge(games[["game_id", "condition", "layout", "unit", "partner", "ai_seat"]], on="game_id")
    ai = seats[seats["seat"] == seats["ai_seat"]].set_index("game_id")
    team = seats.groupby("game_id").agg(hand_offs=("hand_offs_given", "sum"), concurrent=("team_concurrent", "first"))
    per_game = games.set_index("game_id")[["condition", "layout", "unit", "partner"]].join(
        ai[["share", "idle"]].rename(columns={"share": "ai_share", "idle": "ai_idle"})).join(team)
    long = per_game.reset_index().melt(id_vars=["game_id", "condition", "layout", "unit", "partner"],
                                       value_vars=list(MEASURES), var_name="measure", value_name="value")
    long = long.dropna(subset=["value"]).assign(family=lambda f: f["measure"] + ":" + f["layout"])
    return long.groupby(["condition", "family", "unit", "partner"], as_index=False, sort=True)["value"].mean()


def seat_work(games: pd.DataFrame, measures: pd.DataFrame) -> dict[str, dict[str, dict[str, Any]]]:
    """Per condition and partner, by seat role (the AI, then the people P1, P2 in seat order): who did what.

    The mean chain share of each role and, where measures.parquet has `hand_offs_from`, the mean hand-offs in a
    game from each role to each (giver x taker).
    """
    seats = measures.merge(games[["game_id", "condition", "partner", "ai_seat"]], on="game_id")
    seats = seats.assign(role=[("AI" if s == a else f"P{s + 1 - int(s > a)}")
                               for s, a in zip(seats["seat"], seats["ai_seat"], strict=True)])
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for (condition, partner), rows in seats.groupby(["condition", "partner"], sort=True):
        roles = ["AI", *sorted(r for r in rows["role"].unique() if r != "AI")]
        share = rows.groupby("role")["share"].mean()
        entry: dict[str, Any] = {"roles": roles, "share": [_defined(share.get(r)) for r in roles]}
        if "hand_offs_from" in rows.columns:
            matrix = np.zeros((len(roles), len(roles)))
            for _, game in rows.groupby("game_id"):
                role_of = dict(zip(game["seat"], game["role"], strict=True))
                for taker, given in zip(game["role"], game["hand_offs_from"], strict=True):
                    for giver_seat, n in enumerate(given):
                        matrix[roles.index(role_of[giver_seat]), roles.index(taker)] += n
            entry["hand_offs"] = (matrix / rows["game_id"].nunique()).round(2).tolist()
        out.setdefault(str(condition), {})[str(partner)] = entry
    return out


def _defined(value: Any) -> float | None:
    return None if value is None or pd.isna(value) else round(float(value), 4)


def position_scores(games: pd.DataFrame, metric: Metric = "points") -> pd.DataFrame:
    """One row per condition x layout x unit x block (the partner's position in the unit's order).

    Columns: condition, layout, unit, block, partner, value.
    """
    keys = ["condition", "layout", "unit", "block"]
    return games.groupby(keys, as_index=False, sort=True).agg(value=(metric, "mean"), partner=("partner", "first"))


def subscale_scores(questionnaires: pd.DataFrame) -> pd.DataFrame:
    """One row per condition x instrument x subscale x unit x partner: the unit's mean scored rating.

    Each participant's items are averaged per subscale and block first, then over the unit's members (a 2h1a
    team's two ratings become one), and ratings of the human teammate are pooled over blocks under the
    partner `Human`. NASA-TLX gets the raw TLX (the mean of its six subscales, Hart 2006) as subscale
    `raw_tlx`. Instruments given once (outside blocks, e.g. Mini-IPIP) are left out.

    Columns: condition, instrument, subscale, unit, partner, value.
    """
    rows = questionnaires[questionnaires["block"].notna()].copy()
    is_teammate = rows["target"] == "human_teammate"
    rows["partner"] = rows["partner"].where(~is_teammate, HUMAN)
    # The teammate form (team_effectiveness_teammate) shares the subscales of the AI-partner form.
    rows["instrument"] = rows["instrument"].where(~is_teammate, rows["instrument"].str.removesuffix("_teammate"))
    rows = rows[rows["partner"].notna()]
    per_person = ["condition", "instrument", "unit", "participant", "block", "partner"]
    subscales = rows.groupby([*per_person, "subscale"], as_index=False, sort=True)["scored"].mean()
    tlx = subscales[subscales["instrument"] == "nasa_tlx"]
    raw_tlx = tlx.groupby(per_person, as_index=False)["scored"].mean().assign(subscale=RAW_TLX)
    ratings = pd.concat([subscales, raw_tlx], ignore_index=True)
    keys = ["condition", "instrument", "subscale", "unit", "partner"]
    return ratings.groupby(keys, as_index=False, sort=True).agg(value=("scored", "mean"))
