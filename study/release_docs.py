"""The documents of a study release, generated from the code: `DATACARD.md`, `codebook.md` and `schema.json`.

The data card follows the sections of *Datasheets for Datasets* (Gebru et al., 2021); distribution and licence
are left for the experimenter to fill in.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from study.release_schema import DEMOGRAPHIC_PREFIX, TABLES, columns_of

TABLE_MEANING = {
    "games": "one row per block game (practice games are not released)",
    "steps": "one row per game step, with the overcooked-ai 1.1.0 human-data columns beside ours",
    "questionnaires": "one row per answered questionnaire item",
    "participants": "one row per released participant",
    "phase_events": "a participant's way through the phases, with times relative to their first event",
    "exclusions": "one row per exclusion (only with --include-excluded)",
    "measures": "one row per game and seat: teamwork measures recomputed from the actions (who did which part of "
                "the soup chain, hand-offs, interdependence, idle time, wasted actions; docs/measures.md)",
}

ENCODINGS = """## Encodings

- **Actions** (`steps.actions`): engine `Action` ids per seat: 0 north, 1 south, 2 east, 3 west, 4 stay,
  5 interact. overcooked-ai's `joint_action` writes the same as `[0, -1]`, `[0, 1]`, `[1, 0]`, `[-1, 0]`,
  `[0, 0]`, `'INTERACT'`.
- **Snapshots** (`steps.snapshot`, trajectory `state`): the engine's JSON schema (`overcooked/snapshot.py`):
  players with `pos` [x, y], `orient` (0 north, 1 south, 2 east, 3 west) and `held`; `counter_objects`;
  `pots` in layout order with `num_onions` and `cooking_tick` (-1 idle).
- **overcooked-ai columns** (`state`, `next_state`, `joint_action`, `reward`, `score`, `time_left`,
  `time_elapsed`, `cur_gameloop`, `layout`, `layout_name`, `round_type`, `workerid_num`): names and encodings
  of the human data shipped in overcooked-ai 1.1.0 (`src/overcooked_ai_py/data/human_data/clean_*_trials.pickle`):
  states and actions are Python reprs (`ast.literal_eval` reads them); a state has `players` (`position`,
  `orientation` as [dx, dy], `held_object`), `objects` keyed `"x,y"` (soups with `state` = [ingredient, count,
  cooking tick], a pot's idle soup at tick 0), `order_list` None (unlimited onion soups) and `pot_explosion` False.
  `reward` is the team's sparse reward of the step and `score` its running sum, as there; `time_left` counts
  steps, not seconds (our games are paced by steps). Their columns `datetime` (a wall-clock time) and the index
  columns are left out; `workerid_num` is the unit's number, not a panel id.
- **Scores**: `games.score` and `steps.team_score` are the team score of the paper and of training (every sparse
  and shaped reward of every seat); `games.points` and `steps.points` are what participants saw (delivery
  reward x deliveries).
- **Sources** (`steps.sources`): human, agent, agent_error (the agent failed and STAY was played),
  timeout_fill (no key in time), absent_fill (STAY for a missing person), replacement (an agent in a dropped
  participant's seat).
- **Pseudonyms**: `u01`, ... (units), `p01`, ... (participants), `g0001`, ... (games), drawn at random for
  each release: stable within it, not linkable to participant codes or to another release.
"""


def _column_rows(table: str, demographics: list[dict[str, Any]]) -> list[str]:
    rows = ["| column | type | unit | meaning | allowed values |", "|---|---|---|---|---|"]
    for c in columns_of(table, demographics):
        allowed = ", ".join(c.allowed) if c.allowed else (f"`{c.pattern}`" if c.pattern else "")
        nullable = " (may be null)" if c.is_nullable else ""
        rows.append(f"| `{c.name}` | {c.type} | {c.unit} | {c.meaning}{nullable} | {allowed} |")
    return rows


def codebook(manifest: dict[str, Any]) -> str:
    demographics = manifest.get("demographics", [])
    lines = ["# Codebook", "", f"Release format {manifest['format']} v{manifest['format_version']}; generated "
             "from `study/release_schema.py`. `schema.json` holds the same as data.", ""]
    for table in TABLES:
        lines += [f"## {table}.parquet", "", TABLE_MEANING[table] + ".", "", *_column_rows(table, demographics), ""]
    lines += [f"Demographic columns (`{DEMOGRAPHIC_PREFIX}<id>`) come from the study config's number and choice "
              "questions; free-text questions are never released.", "", ENCODINGS]
    return "\n".join(lines)


def counts_table(manifest: dict[str, Any]) -> list[str]:
    """The data card's table of games per condition x layout x partner."""
    rows = ["| condition | layout | partner | games |", "|---|---|---|---|"]
    for condition, layouts in sorted(manifest["counts"].items()):
        for layout, partners in layouts.items():
            for partner, n in sorted(partners.items()):
                rows.append(f"| {condition} | {layout} | {partner} | {n} |")
    return rows


def datacard(manifest: dict[str, Any]) -> str:
    study, options = manifest["study"], manifest["options"]
    design = "\n".join(f"- `{name}`: {spec['n_humans']} human(s) + 1 AI, layouts {', '.join(spec['layouts'])}, "
                       f"partners {', '.join(spec['partners'])}, target {spec['target_n']} units"
                       for name, spec in manifest["design"].items())
    return "\n".join([
        f"# Data card: {study['name']} ({study['config_version']})", "",
        "Sections of *Datasheets for Datasets* (Gebru et al., 2021).", "",
        "## Motivation", "",
        "Trajectories and questionnaires of humans playing Overcooked with AI partners (MEP, GAMMA, IBTS), one human "
        "with one AI (1h1a) and two humans with one AI (2h1a), collected to compare the partners' teamwork with "
        "people.", "",
        "## Composition", "",
        f"{manifest['n_games']} games, {manifest['n_steps']} steps, {manifest['n_participants']} participants.", "",
        *counts_table(manifest), "",
        "Each game: every joint action, who gave it, decision latencies, rewards and the state after every step, "
        "re-simulable with the engine from the grid and rules it holds (`python -m study.release verify`). Columns: "
        "`codebook.md`.", "",
        "## Collection process", "",
        f"Study config {study['config_version']} (sha256 {study['config_sha256']}), software commit "
        f"{manifest['software_commit']}. Design:", "", design, "",
        "Each unit (participant in 1h1a, team in 2h1a) plays one block per partner in a counterbalanced order "
        "(seeded, by slot: `study/assign.py`), every layout once per block, and answers the block's questionnaires "
        "after it.", "",
        "## Preprocessing and exclusions", "",
        f"Pilot participants {'included' if options.get('include_pilot') else 'left out'}; excluded units "
        f"{'included (status excluded, with reason)' if options.get('include_excluded') else 'left out'}. "
        "Withdrawn participants' data never appears (in 2h1a the whole team is left out). Panel ids, participant "
        "codes, seat tokens, IP addresses, wall-clock times and free-text answers are not in the release; "
        "pseudonyms are drawn at random for each release.", "",
        "## Uses", "",
        "The paper's human-study analysis (`python -m study.analysis DIR --out REPORT`); behaviour modelling of "
        "humans with AI partners; tools written for overcooked-ai's human data (same `steps` columns).", "",
        "## Distribution", "",
        "Licence: _(to be filled in by the experimenter)_. Where published: _(to be filled in)_.", "",
        "## Maintenance", "",
        "Maintainer and contact: _(to be filled in)_. `manifest.json` names the software commit and config hash; "
        "a corrected release is a new directory with a new `created_at`.", ""])


def write_documents(root: Path, manifest: dict[str, Any]) -> None:
    demographics = manifest.get("demographics", [])
    schema = {"format": manifest["format"], "format_version": manifest["format_version"],
              "tables": {t: [c.describe() for c in columns_of(t, demographics)] for t in TABLES}}
    (root / "schema.json").write_text(json.dumps(schema, indent=2) + "\n")
    (root / "codebook.md").write_text(codebook(manifest))
    (root / "DATACARD.md").write_text(datacard(manifest))
