"""The analysis statistics on published worked examples with their published values (not on our own output)."""

import numpy as np
import pytest
from scipy import stats

from study.analysis.hypotheses import holm, paired_comparison, rank_biserial, stars

# Fisher (1935), The Design of Experiments: height differences (eighths of an inch) between cross- and
# self-fertilised Zea mays plants, the example of scipy.stats.wilcoxon's documentation (scipy >= 1.7), which
# gives statistic 24.0 and p = 0.041259765625 (exact, two-sided) and, one-sided, statistic 96.0, p = 0.0206.
FISHER_CORN = [6, 8, 14, 16, 23, 24, 28, 29, 41, -48, 49, 56, 60, -67, 75]

# Hollander & Wolfe (1973), Nonparametric Statistical Methods, p. 29, Example 3.1 (also the paired example of
# R's ?wilcox.test): Hamilton depression scale before (x, first visit) and after (y, second visit) a
# tranquilliser, 9 patients. Published: T+ = V = 40, two-sided exact p = 0.03906 (one-sided 0.01953).
HW_FIRST = [1.83, 0.50, 1.62, 2.48, 1.68, 1.88, 1.55, 3.06, 1.30]
HW_SECOND = [0.878, 0.647, 0.598, 2.05, 1.06, 1.29, 1.06, 3.14, 1.29]

# Shapiro & Wilk (1965), Biometrika 52, 591-611, section 4 worked example: weights [lb] of 11 men, W = 0.79
# (significant at the 1 % level). scipy implements Royston's (1995) AS R94 algorithm, which agrees to 2 places.
SW_WEIGHTS = [148, 154, 158, 160, 161, 162, 166, 170, 182, 195, 236]

# NIST/SEMATECH e-Handbook of Statistical Methods, 1.3.5.10 Levene Test: GEAR.DAT, gear diameters of 10
# batches of 10 (https://www.itl.nist.gov/div898/handbook/eda/section3/eda35a.htm). The median-centred
# (Brown-Forsythe) version gives W = 1.705910 on (9, 90) degrees of freedom, below the 5 % critical 1.9855.
NIST_GEARS = [
    [1.006, 0.996, 0.998, 1.000, 0.992, 0.993, 1.002, 0.999, 0.994, 1.000],
    [0.998, 1.006, 1.000, 1.002, 0.997, 0.998, 0.996, 1.000, 1.006, 0.988],
    [0.991, 0.987, 0.997, 0.999, 0.995, 0.994, 1.000, 0.999, 0.996, 0.996],
    [1.005, 1.002, 0.994, 1.000, 0.995, 0.994, 0.998, 0.996, 1.002, 0.996],
    [0.998, 0.998, 0.982, 0.990, 1.002, 0.984, 0.996, 0.993, 0.980, 0.996],
    [1.009, 1.013, 1.009, 0.997, 0.988, 1.002, 0.995, 0.998, 0.981, 0.996],
    [0.990, 1.004, 0.996, 1.001, 0.998, 1.000, 1.018, 1.010, 0.996, 1.002],
    [0.998, 1.000, 1.006, 1.000, 1.002, 0.996, 0.998, 0.996, 1.002, 1.006],
    [1.002, 0.998, 0.996, 0.995, 0.996, 1.004, 1.004, 0.998, 0.999, 0.991],
    [0.991, 0.995, 0.984, 0.994, 0.997, 0.997, 0.991, 0.998, 1.004, 0.997],
]

# Pingouin's documented example of pingouin.wilcoxon (pingouin/nonparametric.py docstring; Vallat 2018,
# JOSS 3(31), 1026): 12 pairs, one zero difference; matched-pairs rank-biserial RBC = -0.378788.
PG_X = [20, 22, 19, 20, 22, 18, 24, 20, 19, 24, 26, 13]
PG_Y = [38, 37, 33, 29, 14, 12, 20, 22, 17, 25, 26, 16]


def test_wilcoxon_on_fishers_corn_matches_scipys_documented_values():
    result = paired_comparison("c", "f", "cross", "self", FISHER_CORN, [0.0] * len(FISHER_CORN))
    assert result.wilcoxon_w == 24.0
    assert result.p == pytest.approx(0.041259765625, abs=1e-12)
    assert stats.wilcoxon(FISHER_CORN, alternative="greater").statistic == 96.0


def test_wilcoxon_on_hollander_wolfe_example_3_1():
    result = paired_comparison("c", "f", "first", "second", HW_FIRST, HW_SECOND)
    assert result.n == 9
    assert result.p == pytest.approx(0.03906, abs=5e-6)
    # two-sided W is min(T+, T-) = 45 - 40 = 5; Kerby's r from the published T+ = 40 is (40 - 5) / 45
    assert result.wilcoxon_w == 5.0
    assert result.rank_biserial == pytest.approx((40 - 5) / 45)


def test_shapiro_wilk_on_the_1965_weights_example():
    result = paired_comparison("c", "f", "weights", "zero", SW_WEIGHTS, [0.0] * len(SW_WEIGHTS))
    assert result.shapiro_w == pytest.approx(0.79, abs=0.005)
    assert result.shapiro_p is not None and result.shapiro_p < 0.01


def test_levene_median_centred_on_nist_gear_data():
    # the analysis calls scipy's levene with center="median" on the partners' values; the same call on NIST's data
    statistic, p = stats.levene(*NIST_GEARS, center="median")
    assert statistic == pytest.approx(1.705910, abs=1e-5)  # NIST prints 6 decimals; scipy gives 1.7059177
    assert statistic < stats.f.ppf(0.95, 9, 90) == pytest.approx(1.9855, abs=5e-4)
    assert p > 0.05


def test_levene_in_a_comparison_is_median_centred():
    result = paired_comparison("c", "f", "a", "b", NIST_GEARS[0], NIST_GEARS[4])
    assert result.levene_w == pytest.approx(stats.levene(NIST_GEARS[0], NIST_GEARS[4], center="median").statistic)
    assert result.levene_w != pytest.approx(stats.levene(NIST_GEARS[0], NIST_GEARS[4], center="mean").statistic)


def test_holm_on_the_wikipedia_example():
    # Wikipedia, "Holm-Bonferroni method", example: p = 0.01, 0.04, 0.03, 0.005 at alpha 0.05 rejects H1 and H4
    # only; the adjusted p-values are max over the step-down of (k - i + 1) p_(i): 0.03, 0.06, 0.06, 0.02.
    adjusted = holm([0.01, 0.04, 0.03, 0.005])
    assert adjusted == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert [p < 0.05 for p in adjusted] == [True, False, False, True]


def test_holm_leaves_the_process_s_objects_out_of_statsmodels_collection():
    """statsmodels' Holm calls gc.collect() each time (0.1-0.2 s in a process holding torch); the objects that were
    there before the call are frozen through it, and thawed after."""
    import gc

    seen = []
    gc.callbacks.append(lambda phase, info: seen.append(gc.get_freeze_count()) if phase == "start" else None)
    try:
        assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    finally:
        gc.callbacks.pop()
    assert seen and all(count > 0 for count in seen)  # every collection during the call ran with them frozen
    assert gc.get_freeze_count() == 0


def test_rank_biserial_on_pingouins_documented_example():
    assert rank_biserial(np.subtract(PG_X, PG_Y)) == pytest.approx(-0.378788, abs=1e-6)


@pytest.mark.parametrize("p, marker", [(0.0009, "***"), (0.0039, "**"), (0.035, "*"), (0.05, ""), (None, "")])
def test_stars_follow_the_papers_thresholds(p, marker):
    assert stars(p) == marker
