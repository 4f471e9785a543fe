"""Questionnaire instruments as data: items, scale, anchors, reverse keys, licence and citation; scoring.

Three instruments follow the paper (appendix F): a team-effectiveness questionnaire after each block, NASA-TLX
after each block, and a public-domain Big-Five form (Mini-IPIP) once at the end. Sources and licences are in
`docs/study.md`; the team-effectiveness items are our own wording.

Examples:
    >>> scored = score_answers(NASA_TLX, {item.id: 50 for item in NASA_TLX.items})
    >>> raw_tlx(scored)
    50.0
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal


class AnswerError(ValueError):
    """Answers that do not fit an instrument; the message names the items and the problem."""


@dataclass(frozen=True)
class Item:
    """One question. `text` may hold `{partner}`, filled with the name the participant sees."""

    id: str
    text: str
    subscale: str
    is_reversed: bool = False
    """Scored as (minimum + maximum) - raw."""
    left: str = ""
    """Anchor of the low end for this item (NASA-TLX); empty: the scale's labels."""
    right: str = ""


@dataclass(frozen=True)
class Scale:
    kind: Literal["likert", "slider"]
    minimum: int
    maximum: int
    step: int = 1
    labels: tuple[str, ...] = ()
    """Likert: one label per point, low to high."""

    def accepts(self, value: object) -> bool:
        return (isinstance(value, int) and not isinstance(value, bool) and self.minimum <= value <= self.maximum
                and (value - self.minimum) % self.step == 0)

    def describe(self) -> str:
        steps = f" in steps of {self.step}" if self.step != 1 else ""
        return f"an integer from {self.minimum} to {self.maximum}{steps}"


@dataclass(frozen=True)
class Instrument:
    id: str
    version: str
    title: str
    instructions: str
    scale: Scale
    items: tuple[Item, ...]
    citation: str
    licence: str

    def wording(self, item: Item, partner: str) -> str:
        """The text shown for `item`, with the partner's shown name filled in (first letter capitalised)."""
        text = item.text.format(partner=partner)
        return text[:1].upper() + text[1:]


@dataclass(frozen=True)
class ScoredAnswer:
    item_id: str
    raw: int
    scored: int
    subscale: str


def score_answers(instrument: Instrument, answers: Mapping[str, object], *,
                  is_partial: bool = False) -> list[ScoredAnswer]:
    """Check and score answers by item id (reverse-keyed items flipped); every item is required unless partial.

    Raises:
        AnswerError: naming unknown items, missing items, and values off the scale.
    """
    known = {item.id: item for item in instrument.items}
    problems = []
    unknown = sorted(set(answers) - set(known))
    if unknown:
        problems.append(f"unknown item(s) {', '.join(unknown)}")
    missing = [item.id for item in instrument.items if item.id not in answers]
    if missing and not is_partial:
        problems.append(f"missing answer(s) to {', '.join(missing)} (all items are required)")
    bad = [f"{item_id}={value!r}" for item_id, value in answers.items()
           if item_id in known and not instrument.scale.accepts(value)]
    if bad:
        problems.append(f"{', '.join(bad)}: each answer must be {instrument.scale.describe()}")
    if problems:
        raise AnswerError(f"{instrument.id}: " + "; ".join(problems))
    scale = instrument.scale
    scored = []
    for item in instrument.items:
        if item.id in answers:
            raw = int(answers[item.id])  # type: ignore[call-overload]
            value = scale.minimum + scale.maximum - raw if item.is_reversed else raw
            scored.append(ScoredAnswer(item_id=item.id, raw=raw, scored=value, subscale=item.subscale))
    return scored


def subscale_means(scored: list[ScoredAnswer]) -> dict[str, float]:
    """The mean scored value per subscale (the composite used in the paper's figures)."""
    sums: dict[str, list[int]] = {}
    for answer in scored:
        sums.setdefault(answer.subscale, []).append(answer.scored)
    return {name: sum(values) / len(values) for name, values in sums.items()}


def raw_tlx(scored: list[ScoredAnswer]) -> float:
    """Raw TLX (Hart 2006): the unweighted mean of the six subscale ratings, 0-100, higher = more workload."""
    if sorted(a.subscale for a in scored) != sorted(TLX_SUBSCALES):
        raise AnswerError(f"raw TLX needs exactly one rating per subscale {', '.join(TLX_SUBSCALES)}")
    return sum(a.scored for a in scored) / len(scored)


AGREE_5 = ("Strongly disagree", "Disagree", "Neither agree nor disagree", "Agree", "Strongly agree")

_TEAM_ITEMS = (
    ("fluency_1", "{partner} and I worked together smoothly.", "fluency", False),
    ("fluency_2", "{partner} helped our team keep a good rhythm.", "fluency", False),
    ("fluency_3", "{partner} and I often got in each other's way.", "fluency", True),
    ("trust_1", "I could count on {partner} to do the right thing at the right time.", "trust", False),
    ("trust_2", "I trusted the choices {partner} made in the kitchen.", "trust", False),
    ("trust_3", "I had to keep an eye on {partner} in case it went wrong.", "trust", True),
    ("balance_1", "{partner} did a fair share of the work.", "work_balance", False),
    ("balance_2", "I had to carry most of the work myself.", "work_balance", True),
    ("satisfaction_1", "I am satisfied with how our team did.", "satisfaction", False),
    ("satisfaction_2", "I would like to work with {partner} again.", "satisfaction", False),
)
_HOFFMAN = ("Our wording, adapted from the subjective fluency, trust and relative-contribution scales of Hoffman, "
            "G. (2019). Evaluating fluency in human-robot collaboration. IEEE Transactions on Human-Machine Systems "
            "49(3), 209-218; on 5 points instead of the original 7.")

TEAM_EFFECTIVENESS = Instrument(
    id="team_effectiveness", version="1", title="Your AI partner",
    instructions="Think about the three kitchens you just played with {partner}. How much do you agree?",
    scale=Scale(kind="likert", minimum=1, maximum=5, labels=AGREE_5),
    items=tuple(Item(id=i, text=t, subscale=s, is_reversed=r) for i, t, s, r in _TEAM_ITEMS),
    citation=_HOFFMAN, licence="Items written for this project (CC BY 4.0 with the repository).",
)

TEAM_EFFECTIVENESS_TEAMMATE = Instrument(
    id="team_effectiveness_teammate", version="1", title="Your human teammate",
    instructions="Now think about your human teammate in the same three kitchens. How much do you agree?",
    scale=TEAM_EFFECTIVENESS.scale,
    items=tuple(Item(id=i, text=t.replace("{partner}", "my human teammate"), subscale=s, is_reversed=r)
                for i, t, s, r in _TEAM_ITEMS),
    citation=_HOFFMAN, licence=TEAM_EFFECTIVENESS.licence,
)

TLX_SUBSCALES = ("mental", "physical", "temporal", "performance", "effort", "frustration")
_TLX = (
    ("mental", "Mental demand: how mentally demanding was the task?", "Very low", "Very high"),
    ("physical", "Physical demand: how physically demanding was the task?", "Very low", "Very high"),
    ("temporal", "Temporal demand: how hurried or rushed was the pace of the task?", "Very low", "Very high"),
    ("performance", "Performance: how successful were you in accomplishing what you were asked to do?",
     "Perfect", "Failure"),
    ("effort", "Effort: how hard did you have to work to accomplish your level of performance?",
     "Very low", "Very high"),
    ("frustration", "Frustration: how insecure, discouraged, irritated, stressed, and annoyed were you?",
     "Very low", "Very high"),
)

NASA_TLX = Instrument(
    id="nasa_tlx", version="raw-1", title="Workload (NASA-TLX)",
    instructions="Rate the three kitchens you just played with {partner} on each scale.",
    # Performance runs Perfect (0) to Failure (100), so higher is more workload on every subscale; not reversed.
    scale=Scale(kind="slider", minimum=0, maximum=100, step=5),
    items=tuple(Item(id=i, text=t, subscale=i, left=low, right=high) for i, t, low, high in _TLX),
    citation="Hart, S. G. & Staveland, L. E. (1988). Development of NASA-TLX; raw TLX: Hart, S. G. (2006). "
             "NASA-Task Load Index (NASA-TLX); 20 years later. Proc. HFES 50, 904-908.",
    licence="NASA Ames, distributed for use by other researchers.",
)

ACCURATE_5 = ("Very inaccurate", "Moderately inaccurate", "Neither accurate nor inaccurate", "Moderately accurate",
              "Very accurate")
_IPIP = (
    ("Am the life of the party.", "extraversion", False),
    ("Sympathize with others' feelings.", "agreeableness", False),
    ("Get chores done right away.", "conscientiousness", False),
    ("Have frequent mood swings.", "neuroticism", False),
    ("Have a vivid imagination.", "intellect", False),
    ("Don't talk a lot.", "extraversion", True),
    ("Am not interested in other people's problems.", "agreeableness", True),
    ("Often forget to put things back in their proper place.", "conscientiousness", True),
    ("Am relaxed most of the time.", "neuroticism", True),
    ("Am not interested in abstract ideas.", "intellect", True),
    ("Talk to a lot of different people at parties.", "extraversion", False),
    ("Feel others' emotions.", "agreeableness", False),
    ("Like order.", "conscientiousness", False),
    ("Get upset easily.", "neuroticism", False),
    ("Have difficulty understanding abstract ideas.", "intellect", True),
    ("Keep in the background.", "extraversion", True),
    ("Am not really interested in others.", "agreeableness", True),
    ("Make a mess of things.", "conscientiousness", True),
    ("Seldom feel blue.", "neuroticism", True),
    ("Do not have a good imagination.", "intellect", True),
)

MINI_IPIP = Instrument(
    id="mini_ipip", version="1", title="About you",
    instructions="Describe yourself as you generally are now, not as you wish to be in the future. Describe yourself "
                 "as you honestly see yourself, in relation to other people you know of the same sex as you are, and "
                 "roughly your same age.",
    scale=Scale(kind="likert", minimum=1, maximum=5, labels=ACCURATE_5),
    items=tuple(Item(id=f"ipip_{n}", text=t, subscale=s, is_reversed=r) for n, (t, s, r) in enumerate(_IPIP, 1)),
    citation="Donnellan, M. B., Oswald, F. L., Baird, B. M. & Lucas, R. E. (2006). The Mini-IPIP scales. "
             "Psychological Assessment 18(2), 192-203.",
    licence="IPIP items are in the public domain.",
)

INSTRUMENTS: dict[str, Instrument] = {i.id: i for i in (TEAM_EFFECTIVENESS, TEAM_EFFECTIVENESS_TEAMMATE, NASA_TLX,
                                                         MINI_IPIP)}
