import pytest

from study.instruments import (
    INSTRUMENTS,
    MINI_IPIP,
    NASA_TLX,
    TEAM_EFFECTIVENESS,
    TEAM_EFFECTIVENESS_TEAMMATE,
    AnswerError,
    raw_tlx,
    score_answers,
    subscale_means,
)


def test_reverse_keyed_items_are_flipped_on_the_scale():
    answers = {item.id: 5 for item in TEAM_EFFECTIVENESS.items}
    scored = {a.item_id: a for a in score_answers(TEAM_EFFECTIVENESS, answers)}
    assert scored["fluency_1"].scored == 5 and scored["fluency_3"].scored == 1 and scored["fluency_3"].raw == 5
    means = subscale_means(list(scored.values()))
    assert means["fluency"] == pytest.approx(11 / 3) and means["satisfaction"] == 5
    assert set(means) == {"fluency", "trust", "work_balance", "satisfaction"}


def test_mini_ipip_keys_match_donnellan_2006():
    reversed_numbers = [int(i.id.split("_")[1]) for i in MINI_IPIP.items if i.is_reversed]
    assert reversed_numbers == [6, 7, 8, 9, 10, 15, 16, 17, 18, 19, 20]
    scored = score_answers(MINI_IPIP, {item.id: 2 for item in MINI_IPIP.items})
    means = subscale_means(scored)
    assert means["extraversion"] == 3.0 and means["intellect"] == pytest.approx((2 + 4 + 4 + 4) / 4)


def test_raw_tlx_is_the_mean_of_six_ratings_with_performance_not_flipped():
    ratings = {"mental": 70, "physical": 5, "temporal": 50, "performance": 20, "effort": 65, "frustration": 30}
    scored = score_answers(NASA_TLX, ratings)
    assert raw_tlx(scored) == pytest.approx(40.0)
    assert next(a for a in scored if a.item_id == "performance").scored == 20
    perf = next(i for i in NASA_TLX.items if i.id == "performance")
    assert (perf.left, perf.right) == ("Perfect", "Failure")


@pytest.mark.parametrize("answers, expected", [
    ({"mental": 50}, "missing answer(s) to physical"),
    ({**{s: 50 for s in ("mental", "physical", "temporal", "performance", "effort")}, "frustration": 52},
     "frustration=52: each answer must be an integer from 0 to 100 in steps of 5"),
    ({**{s: 50 for s in ("mental", "physical", "temporal", "performance", "effort", "frustration")}, "joy": 5},
     "unknown item(s) joy"),
    ({s: "50" for s in ("mental", "physical", "temporal", "performance", "effort", "frustration")}, "'50'"),
])
def test_wrong_answers_are_refused_naming_the_item(answers, expected):
    with pytest.raises(AnswerError, match=expected.replace("(", r"\(").replace(")", r"\)")):
        score_answers(NASA_TLX, answers)


def test_partial_answers_are_scored_as_far_as_they_go():
    assert len(score_answers(NASA_TLX, {"mental": 50}, is_partial=True)) == 1
    with pytest.raises(AnswerError):
        score_answers(TEAM_EFFECTIVENESS, {"fluency_1": True}, is_partial=True)


def test_wording_names_the_partner_and_the_teammate_version_the_human():
    item = TEAM_EFFECTIVENESS.items[0]
    assert TEAM_EFFECTIVENESS.wording(item, "Partner B") == "Partner B and I worked together smoothly."
    teammate = TEAM_EFFECTIVENESS_TEAMMATE
    assert teammate.wording(teammate.items[0], "x").startswith("My human teammate")
    for instrument in INSTRUMENTS.values():
        assert instrument.citation and instrument.licence
        assert len({i.id for i in instrument.items}) == len(instrument.items)
