"""The paper's human-study tests (its study appendix; docs/paper-readings.md), each returning small frozen results.

Per condition x layout, on one value per unit (participant in 1h1a, team in 2h1a) and partner:
Shapiro-Wilk on the paired differences, Levene with median centring (Brown-Forsythe) on the two partners'
values, the paired Wilcoxon signed-rank test (two-sided, zero differences dropped: scipy's default and the
original Wilcoxon treatment), Holm correction over the comparisons of one layout, the matched-pairs
rank-biserial correlation (Kerby 2014) as effect size, and means with standard errors. Every statistic
comes from scipy.stats (Holm from statsmodels); the only arithmetic here is Kerby's difference formula
applied to scipy's signed-rank sum.

Examples:
    >>> result = paired_comparison("1h1a", "pipeline", "IBTS", "MEP",
    ...                            [251.0, 240, 260, 230, 270, 255], [217.0, 200, 230, 220, 240, 215])
    >>> result.n, result.rank_biserial, round(result.p, 4)
    (6, 1.0, 0.0312)
"""

from __future__ import annotations

import gc
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt
import pandas as pd
from scipy import stats
from statsmodels.stats.multitest import multipletests

MIN_PAIRS = 6
"""Fewest units with both partners for a test: with 5 pairs the smallest exact two-sided Wilcoxon p is
2 / 2**5 = 0.0625, so no result could reach p < 0.05."""
PLANNED_PAIRS: tuple[tuple[str, str], ...] = (("IBTS", "MEP"), ("IBTS", "GAMMA"))
"""The paper's two planned comparisons per layout."""
ALL_PAIRS: tuple[tuple[str, str], ...] = (*PLANNED_PAIRS, ("MEP", "GAMMA"))


@dataclass(frozen=True)
class Summary:
    """Mean and standard error of the mean of one partner in one condition x family (layout or subscale)."""

    condition: str
    family: str
    partner: str
    n: int
    mean: float | None
    sem: float | None
    """None with fewer than two units."""


@dataclass(frozen=True)
class Comparison:
    """Partner `a` against partner `b` on the units that have both, in one condition x family."""

    condition: str
    family: str
    a: str
    b: str
    n: int
    """Units with a value for both partners (the pairs)."""
    mean_a: float | None
    sem_a: float | None
    mean_b: float | None
    sem_b: float | None
    shapiro_w: float | None = None
    """Shapiro-Wilk on the differences a - b."""
    shapiro_p: float | None = None
    levene_w: float | None = None
    """Levene, median-centred, on the values of a and of b."""
    levene_p: float | None = None
    wilcoxon_w: float | None = None
    """scipy's two-sided statistic: the smaller of the positive- and negative-rank sums."""
    p: float | None = None
    p_holm: float | None = None
    """Holm-adjusted over the comparisons of the same condition x family that were tested."""
    rank_biserial: float | None = None
    """Matched-pairs rank-biserial correlation, positive when a is higher; in [-1, 1]."""
    note: str = ""
    """Why a statistic is missing (e.g. `not enough data: 3 pairs, minimum 6`)."""

    @property
    def is_tested(self) -> bool:
        return self.p is not None


@dataclass(frozen=True)
class PositionCheck:
    """Counterbalancing check in one condition x layout: the score by the partner's place in the order."""

    condition: str
    layout: str
    positions: tuple[Summary, ...]
    """One summary per block index (family = layout, partner = `block <i>`)."""
    n_complete: int
    """Units with a value at every position (the Friedman test's blocks)."""
    friedman_chi2: float | None
    friedman_p: float | None
    note: str = ""


def _finite(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def mean_sem(values: npt.ArrayLike) -> tuple[float | None, float | None]:
    """The mean and the standard error of the mean (scipy.stats.sem, ddof = 1); None where undefined."""
    array = np.asarray(values, dtype=float)
    if array.size == 0:
        return None, None
    sem = _finite(stats.sem(array)) if array.size > 1 else None
    return float(np.mean(array)), sem


def rank_biserial(differences: npt.ArrayLike) -> float | None:
    """The matched-pairs rank-biserial correlation of paired differences (Kerby 2014's simple difference).

    r = (T+ - T-) / (T+ + T-), with T+ and T- the sums of the ranks of |d| for positive and negative d and
    zero differences dropped (as the Wilcoxon test drops them). T+ is scipy's one-sided signed-rank
    statistic; T+ + T- = n (n + 1) / 2 for the n non-zero differences, with or without ties.

    Examples:
        >>> rank_biserial([1.0, 2.0, 3.0])
        1.0
    """
    array = np.asarray(differences, dtype=float)
    nonzero = array[array != 0]
    if nonzero.size == 0:
        return None
    # the statistic does not depend on `method`; asymptotic skips the permutation null scipy runs with ties
    t_plus = float(stats.wilcoxon(nonzero, alternative="greater", method="asymptotic").statistic)
    total = float(nonzero.size * (nonzero.size + 1) / 2)
    return (2 * t_plus - total) / total


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values (statsmodels' multipletests, method `holm`), in the input order."""
    if not pvalues:
        return []
    # statsmodels' Holm branch runs a full gc.collect() on every call (0.15): 0.1-0.2 s in a process that holds
    # torch's or a server's objects, once per family. Frozen objects are left out of a collection, so it is quick.
    gc.freeze()
    try:
        return [float(p) for p in multipletests(list(pvalues), method="holm")[1]]
    finally:
        gc.unfreeze()


def paired_comparison(condition: str, family: str, a: str, b: str, values_a: npt.ArrayLike,
                      values_b: npt.ArrayLike, *, min_pairs: int = MIN_PAIRS) -> Comparison:
    """Test partner `a` against `b` on aligned per-unit values (the same unit at the same index).

    Fewer than `min_pairs` pairs gives a comparison with only the descriptives and a `not enough data` note;
    all differences zero gives no test either. Never raises on small or degenerate data.
    """
    x = np.asarray(values_a, dtype=float)
    y = np.asarray(values_b, dtype=float)
    if x.shape != y.shape:
        raise ValueError(f"paired values differ in length: {x.size} for {a}, {y.size} for {b}")
    mean_a, sem_a = mean_sem(x)
    mean_b, sem_b = mean_sem(y)
    base = Comparison(condition=condition, family=family, a=a, b=b, n=int(x.size), mean_a=mean_a, sem_a=sem_a,
                      mean_b=mean_b, sem_b=sem_b)
    if x.size < min_pairs:
        return replace(base, note=f"not enough data: {x.size} pairs, minimum {min_pairs}")
    differences = x - y
    notes = []
    shapiro_w = shapiro_p = None
    if np.ptp(differences) > 0:
        shapiro = stats.shapiro(differences)
        shapiro_w, shapiro_p = _finite(shapiro.statistic), _finite(shapiro.pvalue)
    else:
        notes.append("all differences equal: no Shapiro-Wilk")
    levene_w = levene_p = None
    if np.ptp(x) > 0 or np.ptp(y) > 0:
        levene = stats.levene(x, y, center="median")
        levene_w, levene_p = _finite(levene.statistic), _finite(levene.pvalue)
    else:
        notes.append("no spread in either partner: no Levene")
    if not np.any(differences != 0):
        notes.append("all differences zero: no Wilcoxon test")
        return replace(base, shapiro_w=shapiro_w, shapiro_p=shapiro_p, levene_w=levene_w, levene_p=levene_p,
                       note="; ".join(notes))
    with warnings.catch_warnings():
        # scipy warns when zeros or ties move it off the exact distribution; the p-value is still its own.
        warnings.simplefilter("ignore", UserWarning)
        wilcoxon = stats.wilcoxon(differences)
    return replace(base, shapiro_w=shapiro_w, shapiro_p=shapiro_p, levene_w=levene_w, levene_p=levene_p,
                   wilcoxon_w=_finite(wilcoxon.statistic), p=_finite(wilcoxon.pvalue),
                   rank_biserial=rank_biserial(differences), note="; ".join(notes))


def with_holm(comparisons: Sequence[Comparison]) -> list[Comparison]:
    """Add Holm-adjusted p-values over the tested comparisons of each condition x family (one family each)."""
    adjusted: dict[int, float] = {}
    families: dict[tuple[str, str], list[int]] = {}
    for index, comparison in enumerate(comparisons):
        if comparison.p is not None:
            families.setdefault((comparison.condition, comparison.family), []).append(index)
    for indices in families.values():
        pvalues = [comparisons[i].p for i in indices]
        adjusted.update(zip(indices, holm([p for p in pvalues if p is not None]), strict=True))
    return [replace(c, p_holm=adjusted.get(i)) for i, c in enumerate(comparisons)]


def summarise(values: pd.DataFrame, *, family: str) -> list[Summary]:
    """Mean +/- SEM per condition x `family` column x partner of a table with columns ..., partner, value."""
    summaries = []
    for (condition, group, partner), rows in values.groupby(["condition", family, "partner"], sort=True):
        mean, sem = mean_sem(rows["value"].to_numpy())
        summaries.append(Summary(condition=str(condition), family=str(group), partner=str(partner),
                                 n=len(rows), mean=mean, sem=sem))
    return summaries


def compare_partners(values: pd.DataFrame, *, family: str, pairs: Sequence[tuple[str, str]] = PLANNED_PAIRS,
                     min_pairs: int = MIN_PAIRS) -> list[Comparison]:
    """Every pair of partners in every condition x `family`, Holm-corrected within each condition x family.

    `values` has columns condition, `family`, unit, partner, value with one row per unit and partner (see
    `load.unit_scores`). A pair with a partner absent from a cell is reported with n = 0 and a note.
    """
    comparisons = []
    for (condition, group), rows in values.groupby(["condition", family], sort=True):
        wide = rows.pivot_table(index="unit", columns="partner", values="value", aggfunc="mean")
        for a, b in pairs:
            if a not in wide.columns or b not in wide.columns:
                absent = ", ".join(p for p in (a, b) if p not in wide.columns)
                comparisons.append(Comparison(condition=str(condition), family=str(group), a=a, b=b, n=0,
                                              mean_a=None, sem_a=None, mean_b=None, sem_b=None,
                                              note=f"not enough data: no values for {absent}"))
                continue
            both = wide[[a, b]].dropna()
            comparisons.append(paired_comparison(str(condition), str(group), a, b, both[a].to_numpy(),
                                                 both[b].to_numpy(), min_pairs=min_pairs))
    return with_holm(comparisons)


def position_checks(positions: pd.DataFrame, *, min_pairs: int = MIN_PAIRS) -> list[PositionCheck]:
    """Score by block position per condition x layout, with a Friedman test over the positions (exploratory).

    `positions` has columns condition, layout, unit, block, value (see `load.position_scores`). With
    counterbalanced partner orders, a position effect is learning or fatigue, not a partner effect; the
    paper randomised the order, and this shows whether the order still left a trace.
    """
    checks = []
    for (condition, layout), rows in positions.groupby(["condition", "layout"], sort=True):
        summaries = []
        for block, cell in rows.groupby("block", sort=True):
            mean, sem = mean_sem(cell["value"].to_numpy())
            summaries.append(Summary(condition=str(condition), family=str(layout), partner=f"block {block}",
                                     n=len(cell), mean=mean, sem=sem))
        wide = rows.pivot_table(index="unit", columns="block", values="value", aggfunc="mean").dropna()
        chi2 = p = None
        note = ""
        if wide.shape[1] < 3:
            note = f"Friedman needs 3 or more positions, found {wide.shape[1]}"
        elif len(wide) < min_pairs:
            note = f"not enough data: {len(wide)} units with every position, minimum {min_pairs}"
        elif float(np.ptp(wide.to_numpy())) == 0:
            note = "no spread: no Friedman test"
        else:
            result = stats.friedmanchisquare(*(wide[column].to_numpy() for column in wide.columns))
            chi2, p = _finite(result.statistic), _finite(result.pvalue)
        checks.append(PositionCheck(condition=str(condition), layout=str(layout), positions=tuple(summaries),
                                    n_complete=len(wide), friedman_chi2=chi2, friedman_p=p, note=note))
    return checks


def stars(p: float | None) -> str:
    """The paper's significance markers: * p < 0.05, ** p < 0.01, *** p < 0.001; empty otherwise."""
    if p is None:
        return ""
    return "***" if p < 0.001 else "**" if p < 0.01 else "*" if p < 0.05 else ""
