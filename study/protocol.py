"""The study protocol as data: a versioned config (TOML), its validation, and the phase sequence it implies.

The server walks `phases(config, condition)`; no handler holds protocol logic. A config is checked in two
steps: `parse_config` (shapes and types, with pydantic) and `validate_config` (layouts, seat counts, agents,
instruments), each raising `ConfigError` with every problem named.

Examples:
    >>> config = load_config(DEMO_CONFIG)
    >>> [p.name for p in phases(config, "1h1a")][:5]
    ['consent', 'demographics', 'instructions', 'practice', 'game:1:1']
"""

from __future__ import annotations

import hashlib
import json
import secrets
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

from pydantic import ConfigDict, TypeAdapter, ValidationError

from overcooked.layouts import LAYOUTS
from overcooked.rules import RulesConfig
from study.instruments import INSTRUMENTS

DEMO_CONFIG = Path(__file__).parent / "configs" / "demo.toml"
PAPER_CONFIG = Path(__file__).parent / "configs" / "paper.toml"
_STRICT = ConfigDict(extra="forbid")
MAX_GRACE_S = 3600.0
MAX_ABANDON_S = 7 * 24 * 3600.0


class ConfigError(ValueError):
    """A study config that cannot run; `problems` lists what is wrong, each naming its place in the config."""

    def __init__(self, problems: list[str]) -> None:
        super().__init__("invalid study config:\n  - " + "\n  - ".join(problems))
        self.problems = problems


@dataclass(frozen=True)
class QuestionConfig:
    """A demographics or final question (only what the config asks for is collected)."""

    __pydantic_config__ = _STRICT
    id: str
    label: str
    kind: Literal["number", "choice", "text"]
    options: tuple[str, ...] = ()
    """Choices of a `choice` question."""
    is_required: bool = True
    minimum: int | None = None
    maximum: int | None = None
    is_releasable: bool = False
    """A `text` answer goes into the dataset release (say so in the consent text); number and choice answers always
    do, free text never unless marked."""


@dataclass(frozen=True)
class ConditionConfig:
    """One team-size condition: `1h1a` (1 human + AI) or `2h1a` (2 humans + AI)."""

    __pydantic_config__ = _STRICT
    n_humans: int
    layouts: tuple[str, ...]
    """Played in this order in every block (the paper: FC -> PL -> AA)."""
    practice_layouts: tuple[str, ...]
    """Practice kitchens, played with the practice partner in every other seat."""
    partners: dict[str, str]
    """Partner label (MEP, GAMMA, IBTS) -> agent spec; `{layout}` in a spec is replaced by the layout name."""
    target_n: int
    """Units (participants in 1h1a, teams in 2h1a) to recruit."""
    after_block: tuple[str, ...] = ("team_effectiveness", "nasa_tlx")
    """Instrument ids answered after every block."""
    ai_seat: dict[str, int] = field(default_factory=dict)
    """The AI's seat per layout; default: the last seat."""

    def seat_of_ai(self, layout: str) -> int:
        return self.ai_seat.get(layout, LAYOUTS[layout].n_agents - 1 if layout in LAYOUTS else 0)

    def spec(self, label: str, layout: str) -> str:
        return self.partners[label].replace("{layout}", layout)


@dataclass(frozen=True)
class CompletionCodes:
    __pydantic_config__ = _STRICT
    complete: str
    no_match: str
    """Given when the waiting room times out."""
    partial: str
    """Given when the experimenter ends a team early."""
    per_participant: bool = False
    """Give each participant their own code: the code above, a dash and eight random characters. For panels where
    people type or paste the code they were shown (MTurk, SONA); the experimenter checks each against the
    completions list (`GET /api/admin/runs/{id}/completions`)."""

    def issue(self, code: str | None) -> str | None:
        """The code a participant is given for one of the codes above (their own with `per_participant`)."""
        if code is None or not self.per_participant:
            return code
        return f"{code}-{''.join(secrets.choice(CODE_ALPHABET) for _ in range(PERSONAL_LENGTH))}"


CODE_ALPHABET = "ABCDEFGHJKLMNPQRSTUVWXYZ23456789"
"""The characters of a personal completion code's suffix: no 0/O or 1/I to mistype."""
PERSONAL_LENGTH = 8
MAX_CODE_LENGTH = 64
"""The longest completion code the store keeps (suffix included)."""


@dataclass(frozen=True)
class MinimumPlay:
    """What a participant must do in a block game for it to count.

    A game short of it is flagged in the data (the release's `games.below_minimum`, the completions list), never
    refused or cut.
    """

    __pydantic_config__ = _STRICT
    actions: int = 0
    """Actions the participant sent themselves in the game (not filled in for them when they were late or away)."""
    seconds: float = 0.0
    """Wall time from the game's first step to its last [s]."""

    def short_seats(self, human_seats: list[int], sources: list[list[str]], seconds: float) -> list[int]:
        """The human seats that fell short in a game, from each step's sources (who gave each seat's action).

        Examples:
            >>> MinimumPlay(actions=2).short_seats([0, 1], [["human", "timeout_fill"], ["human", "human"]], 9.0)
            [1]
        """
        sent = {seat: sum(step[seat] == "human" for step in sources) for seat in human_seats}
        return [seat for seat in human_seats if sent[seat] < self.actions or seconds < self.seconds]


@dataclass(frozen=True)
class StudyConfig:
    """A whole study. `version` is stored with every run; change it whenever the protocol changes."""

    __pydantic_config__ = _STRICT
    name: str
    version: str
    seed: int
    """Seeds the partner-order shuffle and the games."""
    consent_version: str
    consent_text: str
    instructions: str
    conditions: dict[str, ConditionConfig]
    practice_partner: str
    completion_codes: CompletionCodes
    horizon: int = 400
    """Steps per block game."""
    practice_horizon: int = 100
    """Steps per practice game (practice is unlimited: the participant starts as many as they like)."""
    demographics: tuple[QuestionConfig, ...] = ()
    final_instruments: tuple[str, ...] = ("mini_ipip",)
    final_questions: tuple[QuestionConfig, ...] = ()
    replacement_agent: str = "greedy"
    """The agent the experimenter puts in a dropped seat (logged as a replacement)."""
    waiting_s: float = 300.0
    """A participant still unmatched after this long in the waiting room gets the no-match code [s]."""
    stale_s: float = 10.0
    """A participant not heard from for this long is offline and is not matched [s]."""
    grace_s: float | None = None
    """Dropout rule: a human seat disconnected (or never joined) this long pauses the game until it returns or the
    experimenter resumes, replaces the seat or ends the team [s]; None: the server's IBTS_GRACE_S."""
    abandon_after_s: float | None = None
    """Backfill rule: a unit (team) whose participants have shown no sign of life (heartbeat, answer, game action or
    connection) for this long is abandoned: its active members are excluded with the reason and get the partial
    code, its running games end, and its counterbalancing slot goes to the next unit [s]; None: units never time
    out (the experimenter ends them)."""
    minimum_play: MinimumPlay = MinimumPlay()
    """What a block game needs from a participant to count (flagged in the data, not enforced)."""
    min_practice_games: int = 0
    """Practice games a participant must finish before they may leave practice (0: practice may be skipped)."""
    completion_url: str | None = None
    """Where the completion page sends the participant (e.g. a panel's return link); `{code}` is filled in."""
    is_open_enrollment: bool = False
    """Anyone with the run's general link gets a new participant code (panel recruitment, the demo)."""

    @property
    def partner_labels(self) -> tuple[str, ...]:
        first = next(iter(self.conditions.values()))
        return tuple(first.partners)

    def to_json(self) -> dict[str, Any]:
        data = asdict(self)
        for name, default in _LATER_OPTIONAL.items():  # left out while unset, so older configs keep their hash
            if data[name] == default:
                del data[name]
        if not data["completion_codes"]["per_participant"]:
            del data["completion_codes"]["per_participant"]
        for question in (*data["demographics"], *data["final_questions"]):
            if not question["is_releasable"]:  # the same for a question's later optional flag
                del question["is_releasable"]
        return data

    @property
    def sha256(self) -> str:
        return hashlib.sha256(json.dumps(self.to_json(), sort_keys=True).encode()).hexdigest()


_LATER_OPTIONAL: dict[str, Any] = {"abandon_after_s": None, "minimum_play": {"actions": 0, "seconds": 0.0},
                                   "min_practice_games": 0}
"""Optional fields added after runs existed, with their defaults; `ensure_run` finds an open run by the config's
hash."""
_ADAPTER = TypeAdapter(StudyConfig)


def parse_config(data: Mapping[str, Any]) -> StudyConfig:
    """Types and shapes only; raise `ConfigError` naming each field that is wrong."""
    try:
        return _ADAPTER.validate_python(dict(data))
    except ValidationError as error:
        raise ConfigError([f"{'.'.join(str(p) for p in e['loc']) or 'config'}: {e['msg']}"
                           for e in error.errors()]) from None


def load_config(source: str | Path, *, agent_check: Callable[[str, str, int], str | None] | None = None
                ) -> StudyConfig:
    """Read a TOML file (or TOML text), parse and validate it."""
    text = source.read_text() if isinstance(source, Path) else source
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ConfigError([f"not valid TOML: {error}"]) from None
    config = parse_config(data)
    validate_config(config, agent_check=agent_check)
    return config


def validate_config(config: StudyConfig, *, agent_check: Callable[[str, str, int], str | None] | None = None) -> None:
    """Check that the study can run, collecting every problem before raising `ConfigError`.

    Layouts exist with the right seat counts, the AI's seat exists, partner sets agree, instruments exist, and
    (with `agent_check(spec, layout, seat) -> problem or None`) every agent loads for its layout and seat.
    """
    problems: list[str] = []
    if not config.conditions:
        problems.append("conditions: at least one condition is needed")
    labels = config.partner_labels if config.conditions else ()
    if not 1 <= len(labels) <= 4:
        problems.append(f"partners: 1 to 4 partner labels are needed for order counterbalancing, got {len(labels)}")
    for name, condition in config.conditions.items():
        where = f"conditions.{name}"
        if tuple(condition.partners) != labels:
            problems.append(f"{where}.partners: labels {list(condition.partners)} differ from {list(labels)} "
                            "(every condition needs the same partners, in the same order)")
        if condition.n_humans not in (1, 2):
            problems.append(f"{where}.n_humans: must be 1 or 2, got {condition.n_humans}")
        if condition.target_n < 1:
            problems.append(f"{where}.target_n: must be at least 1")
        if not condition.layouts:
            problems.append(f"{where}.layouts: at least one layout is needed")
        if not condition.practice_layouts:
            problems.append(f"{where}.practice_layouts: at least one practice layout is needed")
        for kind, layouts in (("layouts", condition.layouts), ("practice_layouts", condition.practice_layouts)):
            for layout in layouts:
                problems += _layout_problems(f"{where}.{kind}", layout, condition.n_humans + 1)
        for layout, seat in condition.ai_seat.items():
            if layout not in condition.layouts:
                problems.append(f"{where}.ai_seat: {layout!r} is not one of this condition's layouts")
            elif layout in LAYOUTS and not 0 <= seat < LAYOUTS[layout].n_agents:
                problems.append(f"{where}.ai_seat.{layout}: seat {seat} does not exist "
                                f"({layout} has seats 0..{LAYOUTS[layout].n_agents - 1})")
        for instrument in condition.after_block:
            problems += _instrument_problems(f"{where}.after_block", instrument)
            if instrument == "team_effectiveness_teammate" and condition.n_humans < 2:
                problems.append(f"{where}.after_block: {instrument!r} asks about a human teammate; "
                                f"{name} has {condition.n_humans} human")
        if agent_check is not None and not problems:
            for layout in condition.layouts:
                for label in condition.partners:
                    problem = agent_check(condition.spec(label, layout), layout, condition.seat_of_ai(layout))
                    if problem:
                        problems.append(f"{where}.partners.{label} on {layout}: {problem}")
            for layout in condition.practice_layouts:
                for seat in range(1, LAYOUTS[layout].n_agents):
                    for spec in {config.practice_partner, config.replacement_agent}:
                        problem = agent_check(spec.replace("{layout}", layout), layout, seat)
                        if problem:
                            problems.append(f"practice_partner/replacement_agent on {layout}: {problem}")
    for instrument in config.final_instruments:
        problems += _instrument_problems("final_instruments", instrument)
    for where, questions in (("demographics", config.demographics), ("final_questions", config.final_questions)):
        ids = [q.id for q in questions]
        if len(set(ids)) != len(ids):
            problems.append(f"{where}: question ids must be unique, got {ids}")
        problems += [f"{where}.{q.id}: a choice question needs options" for q in questions
                     if q.kind == "choice" and not q.options]
    if config.grace_s is not None and not 0 <= config.grace_s <= MAX_GRACE_S:
        problems.append(f"grace_s: must be between 0 and {MAX_GRACE_S:g} s (or left out for the server's "
                        f"IBTS_GRACE_S), got {config.grace_s:g}")
    if config.abandon_after_s is not None and not config.stale_s < config.abandon_after_s <= MAX_ABANDON_S:
        problems.append(f"abandon_after_s: must be longer than stale_s ({config.stale_s:g} s) and at most "
                        f"{MAX_ABANDON_S:g} s (or left out: units never time out), got {config.abandon_after_s:g}")
    if config.horizon < 1 or config.practice_horizon < 1:
        problems.append("horizon and practice_horizon must be at least 1 step")
    codes = config.completion_codes
    if len({codes.complete, codes.no_match, codes.partial}) != 3:
        problems.append("completion_codes: complete, no_match and partial must differ")
    longest = MAX_CODE_LENGTH - (PERSONAL_LENGTH + 1 if codes.per_participant else 0)
    if max(len(codes.complete), len(codes.no_match), len(codes.partial)) > longest:
        problems.append(f"completion_codes: at most {longest} characters each"
                        + (" (with per_participant's suffix)" if codes.per_participant else ""))
    if config.minimum_play.actions < 0 or config.minimum_play.seconds < 0:
        problems.append("minimum_play: actions and seconds must be at least 0")
    if config.minimum_play.actions > config.horizon:
        problems.append(f"minimum_play.actions: {config.minimum_play.actions} is more than a game's "
                        f"{config.horizon} steps")
    if config.min_practice_games < 0:
        problems.append("min_practice_games: must be at least 0")
    if problems:
        raise ConfigError(problems)


def _layout_problems(where: str, layout: str, n_seats: int) -> list[str]:
    if layout not in LAYOUTS:
        return [f"{where}: unknown layout {layout!r}"]
    if LAYOUTS[layout].n_agents != n_seats:
        return [f"{where}: {layout!r} has {LAYOUTS[layout].n_agents} seats; this condition needs {n_seats} "
                "(its humans + the AI)"]
    return []


def _instrument_problems(where: str, instrument: str) -> list[str]:
    if instrument not in INSTRUMENTS:
        return [f"{where}: unknown instrument {instrument!r} (known: {', '.join(sorted(INSTRUMENTS))})"]
    return []


PhaseKind = Literal["consent", "demographics", "instructions", "practice", "waiting", "game", "questionnaire",
                    "final", "complete"]


@dataclass(frozen=True)
class Phase:
    """One step of a participant's way through the study; blocks and games count from 0."""

    kind: PhaseKind
    block: int | None = None
    game: int | None = None
    layout: str | None = None
    instrument: str | None = None

    @property
    def name(self) -> str:
        if self.kind == "game":
            return f"game:{(self.block or 0) + 1}:{(self.game or 0) + 1}"
        if self.kind == "questionnaire":
            block = "final" if self.block is None else str(self.block + 1)
            return f"questionnaire:{block}:{self.instrument}"
        return self.kind


def phases(config: StudyConfig, condition: str) -> tuple[Phase, ...]:
    """The phase sequence of a condition.

    consent -> demographics -> instructions -> practice -> [waiting] -> per block: its games, then its
    questionnaires -> final instruments -> final questions -> complete.
    """
    spec = config.conditions[condition]
    sequence: list[Phase] = [Phase("consent")]
    if config.demographics:
        sequence.append(Phase("demographics"))
    sequence += [Phase("instructions"), Phase("practice")]
    if spec.n_humans > 1:
        sequence.append(Phase("waiting"))
    for block in range(len(spec.partners)):
        sequence += [Phase("game", block=block, game=g, layout=layout) for g, layout in enumerate(spec.layouts)]
        sequence += [Phase("questionnaire", block=block, instrument=i) for i in spec.after_block]
    sequence += [Phase("questionnaire", instrument=i) for i in config.final_instruments]
    if config.final_questions:
        sequence.append(Phase("final"))
    sequence.append(Phase("complete"))
    return tuple(sequence)


@dataclass(frozen=True)
class Progress:
    """What the server knows about a participant's current phase, for `blocking_reason`."""

    has_consented: bool = False
    missing_answers: tuple[str, ...] = ()
    is_matched: bool = False
    is_game_finished: bool = False
    practice_left: int = 0
    """Practice games still to finish before practice may be left (`StudyConfig.min_practice_games`)."""


def blocking_reason(phase: Phase, progress: Progress) -> str | None:
    """Why the participant cannot leave `phase` yet, or None when they may go on (the completion rules)."""
    if phase.kind == "consent" and not progress.has_consented:
        return "consent has not been given"
    if phase.kind in ("demographics", "questionnaire", "final") and progress.missing_answers:
        return f"required answers missing: {', '.join(progress.missing_answers)}"
    if phase.kind == "waiting" and not progress.is_matched:
        return "no teammate yet"
    if phase.kind == "game" and not progress.is_game_finished:
        return "the game is not finished"
    if phase.kind == "practice" and progress.practice_left > 0:
        return f"{progress.practice_left} more practice game{'s' if progress.practice_left > 1 else ''} to finish first"
    if phase.kind == "complete":
        return "the study is complete"
    return None


def next_phase(sequence: tuple[Phase, ...], index: int, progress: Progress) -> int:
    """The index after `index` when the completion rules allow it; otherwise raise `ValueError` naming why."""
    reason = blocking_reason(sequence[index], progress)
    if reason:
        raise ValueError(f"cannot leave {sequence[index].name}: {reason}")
    return index + 1


def agent_problem(spec: str, layout: str, seat: int) -> str | None:
    """Why `spec` cannot play `seat` of `layout` (None when it loads and accepts the seat).

    A load check, not a game: the agent is reset with the default rules. A partner trained at another horizon
    than a game's warns when that game resets it (see `agents.policy.HorizonWarning`).
    """
    from agents.specs import AgentSpecError, load_agent

    try:
        agent = load_agent(spec)
        agent.reset(layout=LAYOUTS[layout], seat=seat, n_agents=LAYOUTS[layout].n_agents, seed=0, rules=RulesConfig())
    except (AgentSpecError, ValueError) as error:
        return str(error)
    return None
