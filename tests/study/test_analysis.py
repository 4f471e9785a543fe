"""The analysis on synthetic releases written per docs/release.md: a planted effect is found, its absence is not."""

import json

import numpy as np
import pandas as pd
import pytest

from study.analysis.__main__ import AnalysisConfig, analyse, main, write_report
from study.analysis.load import HUMAN, ReleaseError, load_release, subscale_scores, unit_scores
from study.instruments import MINI_IPIP, NASA_TLX, TEAM_EFFECTIVENESS, TEAM_EFFECTIVENESS_TEAMMATE

ORDERS = (("MEP", "GAMMA", "IBTS"), ("GAMMA", "IBTS", "MEP"), ("IBTS", "MEP", "GAMMA"),
          ("MEP", "IBTS", "GAMMA"), ("GAMMA", "MEP", "IBTS"), ("IBTS", "GAMMA", "MEP"))
LAYOUTS = {"1h1a": ("forced_coordination", "pipeline"), "2h1a": ("forced_coordination_3", "pipeline_3")}
# Planted: IBTS is 60 points above both baselines on pipeline (both conditions); no effect on forced coordination.
EFFECT = {"pipeline": 60.0, "pipeline_3": 60.0}


def _questionnaire_rows(participant, unit, condition, block, partner, rng, *, trust_boost):
    rows = []
    forms = [(TEAM_EFFECTIVENESS, "ai_partner"), (NASA_TLX, "self")]
    if condition == "2h1a":
        forms.append((TEAM_EFFECTIVENESS_TEAMMATE, "human_teammate"))
    for instrument, target in forms:
        for item in instrument.items:
            if instrument.scale.maximum == 5:
                value = 5 if (target == "human_teammate" or (trust_boost and partner == "IBTS")) else 3
            else:
                value = int(rng.integers(4, 16)) * 5
            rows.append(dict(participant=participant, unit=unit, condition=condition, block=block, partner=partner,
                             target=target, instrument=instrument.id, instrument_version=instrument.version,
                             item_id=item.id, wording=item.text, subscale=item.subscale, raw=float(value),
                             scored=float(value)))
    return rows


def write_release(path, *, units=10, seed=0, drop=None, condition_filter=None):
    """A release directory per docs/release.md: games.parquet and questionnaires.parquet (the analysed columns)."""
    rng = np.random.default_rng(seed)
    games, answers = [], []
    for condition, layouts in LAYOUTS.items():
        if condition_filter and condition != condition_filter:
            continue
        for u in range(units):
            unit = f"{condition}-u{u:02d}"
            members = [f"{unit}-p1"] if condition == "1h1a" else [f"{unit}-p1", f"{unit}-p2"]
            skill = rng.normal(200, 30)
            for block, partner in enumerate(ORDERS[u % len(ORDERS)]):
                for position, layout in enumerate(layouts):
                    bonus = EFFECT.get(layout, 0.0) if partner == "IBTS" else 0.0
                    points = round((skill + bonus + rng.normal(0, 10)) / 20) * 20
                    games.append(dict(game_id=f"g{len(games) + 1:04d}", condition=condition, unit=unit, block=block,
                                      position_in_block=position, layout=layout, partner=partner,
                                      partner_shown=f"Chef {'ABC'[block]}", points=int(points),
                                      score=int(points + rng.integers(0, 30)), deliveries=int(points // 20),
                                      status="complete"))
                for participant in members:
                    answers += _questionnaire_rows(participant, unit, condition, block, partner, rng,
                                                   trust_boost=True)
            for participant in members:
                for item in MINI_IPIP.items:
                    answers.append(dict(participant=participant, unit=unit, condition=condition, block=None,
                                        partner=None, target="self", instrument=MINI_IPIP.id,
                                        instrument_version="1", item_id=item.id, wording=item.text,
                                        subscale=item.subscale, raw=3.0, scored=3.0))
    games_frame = pd.DataFrame(games)
    games_frame["block"] = games_frame["block"].astype("int64")
    answers_frame = pd.DataFrame(answers)
    answers_frame["block"] = answers_frame["block"].astype("Int64")
    if drop:
        games_frame = games_frame.drop(columns=[drop])
    path.mkdir(parents=True, exist_ok=True)
    games_frame.to_parquet(path / "games.parquet", index=False)
    answers_frame.to_parquet(path / "questionnaires.parquet", index=False)
    return path


def _comparison(analysis, condition, layout, a, b):
    return next(c for c in analysis.comparisons
                if (c.condition, c.family, c.a, c.b) == (condition, layout, a, b))


@pytest.fixture(scope="module")
def release(tmp_path_factory):
    return write_release(tmp_path_factory.mktemp("release"))


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    return write_release(tmp_path_factory.mktemp("small"), units=6)


@pytest.fixture(scope="module")
def planned(release):
    return analyse(AnalysisConfig(release=release))


def test_the_planted_effect_is_found_and_the_absent_one_is_not(planned):
    analysis = planned
    for condition, (flat, planted) in LAYOUTS.items():
        for baseline in ("MEP", "GAMMA"):
            found = _comparison(analysis, condition, planted, "IBTS", baseline)
            assert found.n == 10 and found.p_holm is not None and found.p_holm < 0.01
            assert found.rank_biserial == 1.0 and found.mean_a > found.mean_b + 40
            absent = _comparison(analysis, condition, flat, "IBTS", baseline)
            assert absent.n == 10 and absent.p_holm is not None and absent.p_holm >= 0.05
    assert analysis.layouts == {c: list(names) for c, names in LAYOUTS.items()}
    assert analysis.games_used == 2 * 10 * 3 * 2


def test_holm_runs_over_the_comparisons_of_one_layout(small):
    planned = analyse(AnalysisConfig(release=small))
    every = analyse(AnalysisConfig(release=small, pairs="all"))
    assert len(every.comparisons) == 3 * 2 * 2 and len(planned.comparisons) == 2 * 2 * 2
    for analysis, k in ((planned, 2), (every, 3)):
        family = sorted((c for c in analysis.comparisons if (c.condition, c.family) == ("1h1a", "pipeline")),
                        key=lambda c: c.p)
        assert len(family) == k
        assert family[0].p_holm == pytest.approx(min(1.0, k * family[0].p))
        assert family[1].p_holm == pytest.approx(min(1.0, max(k * family[0].p, (k - 1) * family[1].p)))


def test_a_units_several_games_in_a_cell_are_averaged_first(release, tmp_path):
    games = pd.read_parquet(release / "games.parquet")
    extra = games.iloc[[0]].assign(game_id="g9999", points=games.iloc[0]["points"] + 100)
    scores = unit_scores(pd.concat([games, extra]), "points")
    cell = scores[(scores["unit"] == games.iloc[0]["unit"]) & (scores["layout"] == games.iloc[0]["layout"])
                  & (scores["partner"] == games.iloc[0]["partner"])]
    assert cell["n_games"].item() == 2 and cell["value"].item() == games.iloc[0]["points"] + 50
    assert len(scores) == len(games)


def test_metric_score_uses_the_shaped_team_score(small):
    points = analyse(AnalysisConfig(release=small))
    score = analyse(AnalysisConfig(release=small, metric="score"))
    a = next(s for s in points.scores if s.partner == "IBTS")
    b = next(s for s in score.scores if (s.condition, s.family, s.partner) == (a.condition, a.family, "IBTS"))
    assert b.mean > a.mean and score.metric == "score"


def test_questionnaires_average_a_team_and_pool_the_teammate(release, planned):
    q = pd.read_parquet(release / "questionnaires.parquet")
    scores = subscale_scores(q)
    team = scores[(scores["condition"] == "2h1a") & (scores["instrument"] == "team_effectiveness")]
    assert set(team["partner"]) == {"MEP", "GAMMA", "IBTS", HUMAN}
    assert team.groupby(["subscale", "partner"]).size().eq(10).all()  # one value per team, not per person
    fluency = team[team["subscale"] == "fluency"].groupby("partner")["value"].mean()
    assert fluency["IBTS"] == 5 and fluency["MEP"] == 3 and fluency[HUMAN] == 5
    assert "mini_ipip" not in set(scores["instrument"])
    tlx = scores[scores["subscale"] == "raw_tlx"]
    assert len(tlx) == 3 * 10 * 2

    analysis = planned
    trust = next(c for c in analysis.questionnaire_comparisons
                 if (c.condition, c.family, c.b) == ("2h1a", "team_effectiveness:trust", "MEP"))
    assert trust.n == 10 and trust.rank_biserial == 1.0 and trust.p_holm is not None and trust.p_holm < 0.01
    assert all(c.a != HUMAN and c.b != HUMAN for c in analysis.questionnaire_comparisons)


def test_the_report_files_are_written(planned, tmp_path):
    out = tmp_path / "report"
    write_report(planned, out)
    results = json.loads((out / "results.json").read_text())
    assert results["metric"] == "points" and results["comparisons"]
    report = (out / "report.md").read_text()
    assert "## Task score, 1h1a (unit: participant)" in report and "PL-2" in report and "FC-3" in report
    assert "| PL-2 | IBTS vs MEP | 10 |" in report and "## Counterbalancing" in report
    assert "**" in report  # the planted effect is marked
    for name in ("scores.png", "questionnaires.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert set(results["orders"]["1h1a"]) == {"MEP", "GAMMA", "IBTS"}


def test_a_missing_column_is_refused_with_its_name(tmp_path, capsys):
    bad = write_release(tmp_path / "bad", units=2, drop="points")
    with pytest.raises(ReleaseError, match="games.parquet: missing column\\(s\\) points"):
        load_release(bad)
    assert main([str(bad), "--out", str(tmp_path / "out")]) == 2
    assert "missing column(s) points" in capsys.readouterr().err


@pytest.mark.parametrize("setup, expected", [
    (lambda d: d, "not a directory"),
    (lambda d: (d.mkdir(), d)[1], "games.parquet: file missing"),
    (lambda d: (d.mkdir(), (d / "games.parquet").write_text("not parquet"),
                (d / "questionnaires.parquet").write_text(""), d)[-1], "not a readable parquet file"),
])
def test_a_directory_that_is_not_a_release_is_refused(tmp_path, setup, expected):
    with pytest.raises(ReleaseError, match=expected):
        load_release(setup(tmp_path / "release"))


def test_a_wrong_type_or_value_is_refused(tmp_path):
    path = write_release(tmp_path / "r", units=2)
    games = pd.read_parquet(path / "games.parquet")
    games.assign(points=games["points"].astype(str)).to_parquet(path / "games.parquet")
    with pytest.raises(ReleaseError, match="points is (large_)?string, expected number"):
        load_release(path)
    games.assign(partner="FCP").to_parquet(path / "games.parquet")
    with pytest.raises(ReleaseError, match="column partner holds FCP; allowed: MEP, GAMMA, IBTS"):
        load_release(path)


def test_too_few_pairs_gives_not_enough_data_cells(tmp_path):
    path = write_release(tmp_path / "small", units=3)
    out = tmp_path / "report"
    assert main([str(path), "--out", str(out)]) == 0
    analysis = analyse(AnalysisConfig(release=path))
    assert all(not c.is_tested and c.note == "not enough data: 3 pairs, minimum 6" for c in analysis.comparisons)
    assert all(c.mean_a is not None for c in analysis.comparisons)
    assert "not enough data" in (out / "report.md").read_text()
    assert all(check.friedman_p is None for check in analysis.positions)
    tested = analyse(AnalysisConfig(release=path, min_pairs=3))
    assert any(c.is_tested for c in tested.comparisons)
    assert not any(c.note.startswith("not enough data") for c in tested.comparisons)


def test_an_empty_condition_is_noted_not_a_crash(tmp_path):
    path = write_release(tmp_path / "one", condition_filter="1h1a")
    analysis = analyse(AnalysisConfig(release=path))
    assert "condition 2h1a: no analysable games" in analysis.notes
    assert set(analysis.layouts) == {"1h1a"}
    write_report(analysis, tmp_path / "out")


def test_excluded_and_partial_games_are_left_out_by_default(tmp_path):
    path = write_release(tmp_path / "r", units=6)
    games = pd.read_parquet(path / "games.parquet")
    games.loc[0, "status"], games.loc[1, "status"] = "excluded", "partial"
    games.to_parquet(path / "games.parquet")
    analysis = analyse(AnalysisConfig(release=path))
    assert analysis.games_used == len(games) - 2 and analysis.games_left_out == {"excluded": 1, "partial": 1}
    with_partial = analyse(AnalysisConfig(release=path, is_partial_included=True))
    assert with_partial.games_used == len(games) - 1


def test_a_partner_missing_from_a_layout_is_a_marked_cell(tmp_path):
    path = write_release(tmp_path / "r", units=6)
    games = pd.read_parquet(path / "games.parquet")
    games = games[~((games["layout"] == "pipeline") & (games["partner"] == "GAMMA"))]
    games.to_parquet(path / "games.parquet")
    analysis = analyse(AnalysisConfig(release=path))
    cell = _comparison(analysis, "1h1a", "pipeline", "IBTS", "GAMMA")
    assert cell.n == 0 and cell.note == "not enough data: no values for GAMMA"
    assert _comparison(analysis, "1h1a", "pipeline", "IBTS", "MEP").p_holm == \
        _comparison(analysis, "1h1a", "pipeline", "IBTS", "MEP").p  # a family of one
    write_report(analysis, tmp_path / "out")


def test_identical_scores_give_no_test_and_no_crash(tmp_path):
    path = write_release(tmp_path / "r", units=6)
    games = pd.read_parquet(path / "games.parquet").assign(points=100)
    games.to_parquet(path / "games.parquet")
    analysis = analyse(AnalysisConfig(release=path))
    assert all(not c.is_tested and "all differences zero" in c.note for c in analysis.comparisons)
    write_report(analysis, tmp_path / "out")


def add_measures(path, *, seed=1):
    """Give a written release a measures.parquet (and games an ai_seat): the AI's chain share is 0.2 higher with
    IBTS on pipeline (both conditions), nothing else differs."""
    rng = np.random.default_rng(seed)
    games = pd.read_parquet(path / "games.parquet")
    games["ai_seat"] = [2 if layout.endswith("_3") else 1 for layout in games["layout"]]
    rows = []
    for game in games.itertuples():
        share = 0.3 + (0.2 if game.partner == "IBTS" and game.layout.startswith("pipeline") else 0.0)
        share += rng.normal(0, 0.03)
        for seat in range(game.ai_seat + 1):
            mine = share if seat == game.ai_seat else (1 - share) / game.ai_seat
            given = [0] * (game.ai_seat + 1)
            if seat == game.ai_seat:
                given[0] = 4  # the AI takes 4 items from seat 0 in every game
            rows.append(dict(game_id=game.game_id, seat=seat, share=mine, idle=rng.uniform(0.1, 0.3),
                             hand_offs_given=int(rng.integers(0, 10)), team_concurrent=rng.uniform(0.5, 0.7),
                             hand_offs_from=given))
    games.to_parquet(path / "games.parquet", index=False)
    pd.DataFrame(rows).to_parquet(path / "measures.parquet", index=False)
    return path


def test_teamwork_measures_are_tested_like_the_score_and_reported_as_exploratory(tmp_path):
    root = add_measures(write_release(tmp_path / "release"))
    analysis = analyse(AnalysisConfig(release=root))
    found = {(c.condition, c.family, c.a, c.b): c for c in analysis.measure_comparisons}
    for condition, (flat, planted) in LAYOUTS.items():
        for baseline in ("MEP", "GAMMA"):
            assert found[condition, f"ai_share:{planted}", "IBTS", baseline].p_holm < 0.01
            assert found[condition, f"ai_share:{flat}", "IBTS", baseline].p_holm >= 0.05
    means = {(s.condition, s.family, s.partner): s.mean for s in analysis.measures}
    assert means["1h1a", "ai_share:pipeline", "IBTS"] == pytest.approx(0.5, abs=0.03)
    assert not any("measures.parquet" in note for note in analysis.notes)
    paths = write_report(analysis, tmp_path / "report")
    report = paths["report"].read_text()
    assert "## Teamwork measures (exploratory)" in report and "ai_share PL-2" in report
    assert paths["teamwork"].stat().st_size > 10_000 and "teamwork.png" in report
    work = analysis.seat_work["2h1a"]["IBTS"]
    assert work["roles"] == ["AI", "P1", "P2"] and work["hand_offs"][1][0] == 4.0  # P1 (seat 0) gives to the AI
    assert sum(work["share"]) == pytest.approx(1.0, abs=0.05)
    plain = analyse(AnalysisConfig(release=write_release(tmp_path / "old")))
    assert plain.measures == [] and any("no measures.parquet" in note for note in plain.notes)
