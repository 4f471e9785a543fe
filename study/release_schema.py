"""The tables of a study release as code: every column's pyarrow type, unit, meaning and allowed values.

`study.release` writes and checks files against these; `codebook.md` and `schema.json` in each release are
generated from them. The columns that `study.analysis` relies on are fixed in `docs/release.md`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import pyarrow as pa

SOURCES = ("human", "agent", "agent_error", "timeout_fill", "absent_fill", "replacement")
"""Who gave a seat's action at a step (`replacement`: an agent that took a dropped participant's seat)."""
GAME_STATUSES = ("complete", "partial", "excluded")
TARGETS = ("ai_partner", "human_teammate", "self")
PARTICIPANT_STATUSES = ("active", "complete", "no_match", "partial", "dropped", "abandoned")
GAME_ID, UNIT, PARTICIPANT = r"^g\d{4,}$", r"^u\d{2,}$", r"^p\d{2,}$"
SHA256 = r"^[0-9a-f]{64}$"
NAME = r"^[A-Za-z0-9_.:/{}-]{1,128}$"


@dataclass(frozen=True)
class Column:
    """One column: name, pyarrow type, meaning, unit, and what its values may be."""

    name: str
    type: pa.DataType
    meaning: str
    unit: str = ""
    allowed: tuple[str, ...] = ()
    """Every (string) value, or every element of a list of strings, is one of these."""
    pattern: str = ""
    """Every string value matches this regular expression."""
    is_nullable: bool = False
    is_text: bool = False
    """Text written by the study or the engine (wording shown, JSON snapshots): not matched to a pattern, but still
    scanned for what the de-identification rules forbid."""

    def describe(self) -> dict[str, Any]:
        out: dict[str, Any] = {"name": self.name, "type": str(self.type), "meaning": self.meaning,
                               "nullable": self.is_nullable}
        if self.unit:
            out["unit"] = self.unit
        if self.allowed:
            out["allowed"] = list(self.allowed)
        if self.pattern:
            out["pattern"] = self.pattern
        return out


FILE_ENTRY = pa.struct([("path", pa.string()), ("sha256", pa.string())])
SEAT = pa.struct([("seat", pa.int32()), ("kind", pa.string()), ("participant", pa.string()),
                  ("agent_spec", pa.string()), ("agent_files", pa.list_(FILE_ENTRY)), ("is_replacement", pa.bool_())])

GAMES = (
    Column("game_id", pa.string(), "release game id (not the database id)", pattern=GAME_ID),
    Column("condition", pa.string(), "team-size condition: 1h1a (1 human + AI) or 2h1a (2 humans + AI)",
           pattern=NAME),
    Column("unit", pa.string(), "pseudonym of the counterbalancing unit: the participant in 1h1a, the team in 2h1a",
           pattern=UNIT),
    Column("block", pa.int32(), "0-based block index in the unit's partner order", "block"),
    Column("position_in_block", pa.int32(), "0-based kitchen index within the block", "game"),
    Column("layout", pa.string(), "engine layout name", pattern=NAME),
    Column("partner", pa.string(), "the partner method (label of the study config: MEP, GAMMA, IBTS)", pattern=NAME),
    Column("partner_shown", pa.string(), "the name participants saw for this partner", pattern=r"^[\w .-]{1,32}$"),
    Column("ai_seat", pa.int32(), "0-based seat of the AI partner", "seat"),
    Column("agent_spec", pa.string(), "the partner's agent spec (policy directory or scripted agent)", pattern=NAME),
    Column("agent_files", pa.list_(FILE_ENTRY), "sha256 of every file of the partner's policy directory, recorded "
           "when the game was created (empty for scripted agents)"),
    Column("seats", pa.list_(SEAT), "every seat: kind (human | agent), the participant pseudonym of a human seat, "
           "the spec and file hashes of an agent seat, and whether an agent replaced a dropped participant"),
    Column("grid", pa.list_(pa.string()), "the layout's ASCII grid, one string per row (the game is re-simulated "
           "from it, never from the name)"),
    Column("rules", pa.string(), "the engine's RulesConfig as JSON (cook_time, horizon, rewards)", is_text=True),
    Column("seed", pa.int64(), "the game's seed (agents are reset with it)"),
    Column("horizon", pa.int32(), "steps the game was to last", "steps"),
    Column("n_steps", pa.int32(), "steps played (rows in steps.parquet)", "steps"),
    Column("points", pa.int32(), "what participants saw: delivery reward x deliveries", "points"),
    Column("score", pa.int32(), "team score: all sparse + shaped rewards of every seat", "reward"),
    Column("deliveries", pa.int32(), "soups delivered", "soups"),
    Column("status", pa.string(), "complete (played to the horizon), partial (ended early) or excluded (the unit "
           "was excluded; only with --include-excluded)", allowed=GAME_STATUSES),
    Column("status_reason", pa.string(), "why a game is partial or excluded", is_nullable=True, is_text=True),
    Column("paused_s", pa.float64(), "total time the game was paused (a human seat missing)", "s"),
    Column("disconnections", pa.int32(), "number of times a human seat's connection dropped", "count"),
    Column("below_minimum", pa.list_(pa.int32()), "0-based human seats that fell short of the study's minimum play "
           "(manifest.json study.minimum_play: fewer actions sent by the participant, or a shorter game); a flag, "
           "the game is kept", "seat"),
    Column("server_commit", pa.string(), "git commit of the server that ran the game", pattern=r"^[\w.+-]{1,64}$"),
    Column("protocol_version", pa.int32(), "version of the game wire protocol"),
    Column("config_version", pa.string(), "the study config's version", pattern=r"^[\w.+-]{1,64}$"),
    Column("config_sha256", pa.string(), "sha256 of the study config as validated", pattern=SHA256),
)

STEPS = (
    Column("game_id", pa.string(), "release game id", pattern=GAME_ID),
    Column("t", pa.int32(), "0-based step index", "step"),
    Column("actions", pa.list_(pa.int8()), "the joint action, one engine Action id per seat: 0 north, 1 south, "
           "2 east, 3 west, 4 stay, 5 interact"),
    Column("sources", pa.list_(pa.string()), "who gave each seat's action", allowed=SOURCES),
    Column("latency_ms", pa.list_(pa.float64()), "each seat's decision latency from the step opening to its action "
           "(null where no action came: fills)", "ms"),
    Column("sparse", pa.list_(pa.int32()), "each seat's sparse (delivery) reward at this step", "reward"),
    Column("shaped", pa.list_(pa.int32()), "each seat's shaped reward at this step", "reward"),
    Column("team_score", pa.int32(), "team score so far: all sparse + shaped rewards up to and including this step",
           "reward"),
    Column("points", pa.int32(), "points so far as participants saw them (delivery reward x deliveries)", "points"),
    Column("deliveries", pa.int32(), "soups delivered so far", "soups"),
    Column("snapshot", pa.string(), "the engine's JSON snapshot of the state after this step (overcooked/snapshot.py)",
           is_text=True),
    # overcooked-ai 1.1.0 human data (src/overcooked_ai_py/data/human_data/clean_*_trials.pickle): same names,
    # same encodings, so tools written for that data read ours.
    Column("state", pa.string(), "overcooked-ai: the state before this step, as the Python repr of the 1.1.0 human "
           "data's state dict (players: position, orientation as [dx, dy], held_object; objects keyed 'x,y'; soups "
           "as state [ingredient, count, cooking tick])", is_text=True),
    Column("next_state", pa.string(), "overcooked-ai: the state after this step, same encoding", is_text=True),
    Column("joint_action", pa.string(), "overcooked-ai: the joint action as the Python repr of a list with one "
           "[dx, dy] per seat ([0, 0] stay) or 'INTERACT'", is_text=True),
    Column("reward", pa.float64(), "overcooked-ai: the team's sparse reward at this step", "reward"),
    Column("score", pa.float64(), "overcooked-ai: the team's sparse reward so far (= points; NOT team_score)",
           "reward"),
    Column("time_left", pa.float64(), "overcooked-ai: steps left after this one (our games are paced by steps, "
           "theirs by seconds)", "steps"),
    Column("time_elapsed", pa.float64(), "overcooked-ai: seconds since the game's first step opened, at this step's "
           "close", "s"),
    Column("cur_gameloop", pa.int64(), "overcooked-ai: the step index (= t)", "step"),
    Column("layout", pa.string(), "overcooked-ai: the grid as the Python repr of its list of rows", is_text=True),
    Column("layout_name", pa.string(), "overcooked-ai: the layout name", pattern=NAME),
    Column("round_type", pa.string(), "overcooked-ai: always 'main' (practice games are not released)",
           allowed=("main",)),
    Column("workerid_num", pa.int64(), "overcooked-ai: the unit's number (u07 -> 7); not a panel id"),
)

QUESTIONNAIRES = (
    Column("participant", pa.string(), "participant pseudonym", pattern=PARTICIPANT),
    Column("unit", pa.string(), "unit pseudonym, as in games", pattern=UNIT),
    Column("condition", pa.string(), "condition", pattern=NAME),
    Column("block", pa.int32(), "0-based block; null for instruments given once (Mini-IPIP)", is_nullable=True),
    Column("partner", pa.string(), "the block's partner method; null outside blocks", is_nullable=True, pattern=NAME),
    Column("target", pa.string(), "whom the item is about", allowed=TARGETS),
    Column("instrument", pa.string(), "instrument id (study/instruments.py)", pattern=NAME),
    Column("instrument_version", pa.string(), "instrument version", pattern=r"^[\w.+-]{1,32}$"),
    Column("item_id", pa.string(), "item id within the instrument", pattern=NAME),
    Column("wording", pa.string(), "the item text as shown (partner name filled in)", is_text=True),
    Column("subscale", pa.string(), "subscale of the item", pattern=NAME),
    Column("raw", pa.float64(), "the answer as given, on the instrument's scale"),
    Column("scored", pa.float64(), "the answer after reverse keying"),
)

PARTICIPANTS = (
    Column("participant", pa.string(), "participant pseudonym (stable within this release only)", pattern=PARTICIPANT),
    Column("condition", pa.string(), "condition", pattern=NAME),
    Column("unit", pa.string(), "unit pseudonym (the team in 2h1a)", pattern=UNIT),
    Column("team_seat", pa.int32(), "0 or 1: which of the team's humans", is_nullable=True),
    Column("status", pa.string(), "completion status", allowed=PARTICIPANT_STATUSES),
    Column("is_pilot", pa.bool_(), "a pilot participant (only with --include-pilot)"),
    Column("is_excluded", pa.bool_(), "excluded by the experimenter or the backfill rule (only with "
           "--include-excluded)"),
    Column("consent_version", pa.string(), "version of the consent text agreed to", is_nullable=True,
           pattern=r"^[\w.+-]{1,64}$"),
    Column("games_below_minimum", pa.int32(), "block games in which this participant fell short of the study's "
           "minimum play (games.below_minimum)", "games"),
)
DEMOGRAPHIC_PREFIX = "demographic_"
"""participants.parquet has one string column per number or choice question of the config's demographics and
final questions (`demographic_<id>`), and per free-text question the config marks `is_releasable`; other free text
is never released."""

PHASE_EVENTS = (
    Column("participant", pa.string(), "participant pseudonym", pattern=PARTICIPANT),
    Column("phase_index", pa.int32(), "0-based index in the condition's phase sequence"),
    Column("phase", pa.string(), "phase name (consent, practice, game:1:2, questionnaire:1:nasa_tlx, ...)",
           pattern=NAME),
    Column("kind", pa.string(), "what happened (entered, completed, matched, practice_game, ...)", pattern=NAME),
    Column("seconds", pa.float64(), "seconds since the participant's first event", "s"),
)

EXCLUSIONS = (
    Column("participant", pa.string(), "participant pseudonym", pattern=PARTICIPANT),
    Column("unit", pa.string(), "unit pseudonym", pattern=UNIT, is_nullable=True),
    Column("reason", pa.string(), "the recorded reason (experimenter's text or the backfill rule's)", is_text=True),
)

MEASURES = (
    Column("game_id", pa.string(), "release game id", pattern=GAME_ID),
    Column("seat", pa.int32(), "0-based seat", "seat"),
    Column("kind", pa.string(), "who played the seat: human or agent (an agent that replaced a person is agent)",
           allowed=("human", "agent")),
    Column("participant", pa.string(), "the participant pseudonym of a human seat", pattern=PARTICIPANT,
           is_nullable=True),
    *(Column(name, pa.int32(), meaning, "count") for name, meaning in (
        ("onions", "onions the seat took (from the box or a counter)"),
        ("potted", "onions it put in a pot"),
        ("dishes", "dishes it took (from the rack or a counter)"),
        ("soups", "soups it plated (from a pot) or took plated from a counter"),
        ("served", "soups it delivered"),
        ("chain", "onions + potted + dishes + soups + served: its soup-chain sub-tasks"))),
    Column("share", pa.float64(), "its part of the team's chain (null while the team did none)", "share",
           is_nullable=True),
    *(Column(name, pa.int32(), meaning, "count") for name, meaning in (
        ("put_down", "items it put on a counter"),
        ("picked_up", "items it took from a counter (its own or a teammate's)"),
        ("hand_offs_given", "items it put down that a teammate took"),
        ("hand_offs_received", "items a teammate put down that it took"))),
    Column("hand_offs_from", pa.list_(pa.int32()), "per seat k, the items seat k put down that this seat took "
           "(its own entry 0)", "count"),
    Column("enabled_by", pa.list_(pa.float64()), "interdependence: per seat k, the share of this seat's useful "
           "actions (chain sub-tasks and puts) that took an item seat k put down; null when it did nothing useful",
           "share", is_nullable=True),
    Column("idle", pa.float64(), "fluency: share of steps it neither moved, turned nor changed anything", "share"),
    *(Column(name, pa.int32(), meaning, "count") for name, meaning in (
        ("blocked", "moves that kept its cell (terrain or a teammate in the way)"),
        ("noop_interacts", "INTERACTs that changed nothing"),
        ("still", "steps with neither a new cell nor a new facing"))),
    Column("team_concurrent", pa.float64(), "fluency, team: share of steps in which every seat was active",
           "share"),
    Column("team_hand_off_wait", pa.float64(), "team: mean steps a handed-off item lay on its counter before the "
           "teammate took it (null without hand-offs)", "steps", is_nullable=True),
)
"""`measures.parquet`: one row per game and seat, recomputed from the actions (`overcooked.measures`, whose
docstring and docs/measures.md define each measure)."""

TABLES: dict[str, tuple[Column, ...]] = {
    "games": GAMES, "steps": STEPS, "questionnaires": QUESTIONNAIRES, "participants": PARTICIPANTS,
    "phase_events": PHASE_EVENTS, "exclusions": EXCLUSIONS, "measures": MEASURES,
}


def demographic_column(question: dict[str, Any]) -> Column:
    """The participants.parquet column of one releasable demographics or final question."""
    options = tuple(str(o) for o in question.get("options", ()))
    if question.get("kind") == "text":  # only questions the config marks releasable get here
        return Column(DEMOGRAPHIC_PREFIX + question["id"], pa.string(), f"answer to: {question['label']}",
                      is_nullable=True, is_text=True)
    return Column(DEMOGRAPHIC_PREFIX + question["id"], pa.string(), f"answer to: {question['label']}",
                  allowed=options, pattern="" if options else r"^-?\d+(\.\d+)?$", is_nullable=True)


def columns_of(table: str, demographics: list[dict[str, Any]]) -> tuple[Column, ...]:
    """The columns of `table` in a release whose manifest lists `demographics`."""
    if table == "participants":
        return PARTICIPANTS + tuple(demographic_column(q) for q in demographics)
    return TABLES[table]


def arrow_schema(columns: tuple[Column, ...]) -> pa.Schema:
    """The pyarrow schema of a table (every field nullable at the file level; the verifier checks nulls)."""
    return pa.schema([pa.field(c.name, c.type) for c in columns])
