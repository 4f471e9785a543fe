"""overcooked-ai's human-human trials (Carroll et al. 2019) as traces of this engine.

The `overcooked-ai==1.1.0` source distribution on PyPI ships two pandas DataFrames of human-human play,
`clean_train_trials.pickle` and `clean_test_trials.pickle` (one row per frame, about 1,200 frames per trial).
`fetch` downloads that sdist with pip into a cache, and `read_split` loads one split. Both check sha256
digests pinned here before anything is unpickled: unpickling runs code that the file chooses, so only the
pinned files, byte for byte, are ever given to `pickle`.

Every trial becomes one episode of a trace file (`overcooked.trace`'s schema, so `python -m overcooked
check-trace` replays it), one file per split and layout. The mapping (docs/human-data.md):

* layouts: `random0` is forced_coordination, `random3` is counter_circuit; the grid comes from the data;
* a trial is one (worker, layout) pair of a split; its frames in `cur_gameloop` order are its steps;
* positions stay [x, y]; an orientation vector is the action index of that direction; `joint_action`
  entries are direction vectors, [0, 0] (STAY) or "INTERACT";
* `objects` keyed "x,y": a soup on a pot cell is that pot, anything else is a counter object;
* a pot soup's state `[name, n, tick]`: fewer than 3 onions is an idle pot (tick -1 here, whatever the
  data counted), 3 onions is a pot cooking since `tick` steps, capped at the cook time (the data's tick
  keeps counting past it while the soup waits);
* a soup held or on a counter is a ready 3-onion soup;
* the data's sparse `reward` is 5 per delivered soup: the 2019 game's delivery reward, so the traces'
  rules say `delivery_reward: 5`.

Commands: `python -m overcooked.human_data import|replay|slice` (`--help` on each).
"""

from __future__ import annotations

import ast
import gzip
import hashlib
import json
import math
import os
import subprocess
import sys
import tarfile
import tempfile
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from overcooked.dynamics import step
from overcooked.enums import Action
from overcooked.layouts import Layout, LayoutError, parse_layout
from overcooked.measures import Tracker, seat_rows
from overcooked.rewards import compute_rewards
from overcooked.rules import RulesConfig
from overcooked.snapshot import Snapshot, SnapshotError, from_snapshot, to_snapshot
from overcooked.state import stack
from overcooked.trace import Trace, TraceFormatError, first_difference, read_trace

SDIST = "overcooked_ai-1.1.0.tar.gz"
SDIST_SHA256 = "478bf319274bdb6c5bede8048ee901d088912353111ab85e9fb2bf389c6ccddf"
_MEMBER = "overcooked_ai-1.1.0/src/overcooked_ai_py/data/human_data/clean_{split}_trials.pickle"
PICKLE_SHA256 = {
    "train": "28659cfd09ee033d82b56bed905b239f078877e1b09d1f1b916e4bc0480ca4fa",
    "test": "59979552a053f1efe762de976f37dd83e269d70d19b67613c61e856c86705666",
}
SPLITS = tuple(PICKLE_SHA256)

LAYOUT_NAMES = {
    "cramped_room": "cramped_room",
    "asymmetric_advantages": "asymmetric_advantages",
    "coordination_ring": "coordination_ring",
    "random0": "forced_coordination",
    "random3": "counter_circuit",
}
"""The data's `layout_name` -> this project's layout name."""

RULES = RulesConfig(delivery_reward=5)
"""The 2019 game's rules as far as the data shows them: 20-step cooking, 5 points a soup (see the module doc)."""

MDP_PARAMS: dict[str, Any] = {
    "start_all_orders": [{"ingredients": ["onion"] * 3}],
    "cook_time": RULES.cook_time,
    "delivery_reward": RULES.delivery_reward,
    "rew_shaping_params": {"PLACEMENT_IN_POT_REW": RULES.onion_in_pot_reward, "DISH_PICKUP_REWARD": 0,
                           "SOUP_PICKUP_REWARD": RULES.soup_pickup_reward},
    "old_dynamics": True,
}

_ACTIONS = {(0, -1): Action.NORTH, (0, 1): Action.SOUTH, (1, 0): Action.EAST, (-1, 0): Action.WEST,
            (0, 0): Action.STAY}
_FACING = {vector: int(action) for vector, action in _ACTIONS.items() if vector != (0, 0)}
_TRIAL_KEYS = ("workerid_num", "layout_name", "run", "round_num", "round_type", "is_leader", "completed",
               "cur_gameloop_total", "reward_norm_total")
"""Columns constant within a trial: kept once per episode. Every other column is kept per step."""


class HumanDataError(ValueError):
    """A download, file or row of the human data that cannot be used; the message names it."""


def default_cache() -> Path:
    """Where `fetch` keeps the sdist and the converted traces.

    `$IBTS_DATA_DIR/human_data`, else `$XDG_CACHE_HOME/ibts/human_data` (`~/.cache/ibts/human_data`).
    """
    if os.environ.get("IBTS_DATA_DIR"):
        return Path(os.environ["IBTS_DATA_DIR"]) / "human_data"
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "ibts" / "human_data"


def sha256_file(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def check_sha256(path: Path, expected: str) -> None:
    """Raise `HumanDataError` unless the file's sha256 is `expected`."""
    actual = sha256_file(path)
    if actual != expected:
        raise HumanDataError(f"{path}: sha256 {actual} is not the pinned {expected}; refusing to read it "
                             f"(delete it to download it again)")


def fetch(cache: Path | None = None) -> dict[str, Path]:
    """Download the pinned sdist with pip (once) and extract the two pickles; returns their paths by split.

    Every file is checked against its pinned digest, the sdist before it is opened and each pickle after
    it is extracted, so a file that was tampered with is refused here and never unpickled.
    """
    cache = cache or default_cache()
    cache.mkdir(parents=True, exist_ok=True)
    sdist = cache / SDIST
    if not sdist.exists():
        with tempfile.TemporaryDirectory(dir=cache) as scratch:
            command = [sys.executable, "-m", "pip", "download", "overcooked-ai==1.1.0", "--no-deps",
                       "--no-binary", ":all:", "--disable-pip-version-check", "-d", scratch]
            done = subprocess.run(command, capture_output=True, text=True)
            downloaded = Path(scratch) / SDIST
            if done.returncode or not downloaded.exists():
                raise HumanDataError(f"pip download of overcooked-ai==1.1.0 failed:\n{done.stderr[-2000:]}")
            check_sha256(downloaded, SDIST_SHA256)
            downloaded.replace(sdist)
    check_sha256(sdist, SDIST_SHA256)
    paths = {}
    with tarfile.open(sdist) as archive:
        for split, digest in PICKLE_SHA256.items():
            target = cache / f"clean_{split}_trials.pickle"
            if not target.exists() or sha256_file(target) != digest:
                source = archive.extractfile(_MEMBER.format(split=split))
                if source is None:
                    raise HumanDataError(f"{sdist}: no {_MEMBER.format(split=split)}")
                partial = target.with_suffix(".partial")
                partial.write_bytes(source.read())
                check_sha256(partial, digest)
                partial.replace(target)
            paths[split] = target
    return paths


def read_split(path: Path, split: str) -> list[dict[str, Any]]:
    """The rows of one pinned split pickle, as plain dicts (needs pandas, the `study` extra).

    The file's sha256 is checked against the pinned digest of `split` before it is unpickled.
    """
    if split not in PICKLE_SHA256:
        raise HumanDataError(f"unknown split {split!r}; known: {', '.join(SPLITS)}")
    check_sha256(path, PICKLE_SHA256[split])
    try:
        import pandas as pd
    except ImportError as error:
        raise HumanDataError("reading the human data needs pandas: pip install -e '.[study]'") from error
    frame = pd.read_pickle(path)  # safe: the bytes are the pinned file's
    records: list[dict[str, Any]] = frame.to_dict("records")
    return [{key: _plain(value) for key, value in row.items()} for row in records]


def _plain(value: Any) -> Any:
    """A JSON-ready Python value of a DataFrame cell (numpy scalars become int/float/bool; NaN becomes None)."""
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and math.isnan(value):
        return None
    if isinstance(value, float) and value.is_integer():
        return int(value)
    return value


@dataclass(frozen=True)
class Trial:
    """One human-human game: a split's rows of one (worker, layout) pair, in frame order."""

    split: str
    layout: Layout
    rows: list[dict[str, Any]]

    @property
    def worker(self) -> int:
        return int(self.rows[0]["workerid_num"])

    @property
    def source_layout(self) -> str:
        return str(self.rows[0]["layout_name"])

    @property
    def trial_id(self) -> str:
        """Stable across imports: split, the data's layout name and the worker id."""
        return f"{self.split}-{self.source_layout}-w{self.worker}"


def group_trials(rows: Iterable[dict[str, Any]], split: str) -> list[Trial]:
    """Split rows into trials, each checked: frames 0, 1, 2, ... and every next_state the next row's state."""
    groups: dict[tuple[int, str], list[dict[str, Any]]] = {}
    for row in rows:
        if row.get("layout_name") not in LAYOUT_NAMES:
            raise HumanDataError(f"{split}: row with unknown layout_name {row.get('layout_name')!r}; "
                                 f"known: {', '.join(LAYOUT_NAMES)}")
        groups.setdefault((int(row["workerid_num"]), row["layout_name"]), []).append(row)
    trials = []
    for (worker, name), members in sorted(groups.items(), key=lambda item: (item[0][1], item[0][0])):
        members.sort(key=lambda row: row["cur_gameloop"])
        where = f"{split} trial worker {worker} on {name}"
        if [row["cur_gameloop"] for row in members] != list(range(len(members))):
            raise HumanDataError(f"{where}: frames are not 0, 1, 2, ... in cur_gameloop")
        for k, (row, following) in enumerate(zip(members, members[1:], strict=False)):
            if row["next_state"] != following["state"]:
                raise HumanDataError(f"{where}: frame {k}'s next_state is not frame {k + 1}'s state")
        grid = [str(line) for line in ast.literal_eval(members[0]["layout"])]
        layout = parse_layout(grid, name=LAYOUT_NAMES[name])
        trials.append(Trial(split=split, layout=layout, rows=members))
    return trials


def convert_action(value: Any) -> int:
    """One player's `joint_action` entry (a direction vector, [0, 0] or "INTERACT") -> action index."""
    if value == "INTERACT":
        return int(Action.INTERACT)
    try:
        return int(_ACTIONS[(int(value[0]), int(value[1]))])
    except (KeyError, TypeError, IndexError, ValueError):
        raise HumanDataError(f"unknown action {value!r}") from None


def convert_joint_action(text: str) -> list[int]:
    return [convert_action(value) for value in ast.literal_eval(text)]


def _held(obj: dict[str, Any] | None, cook_time: int) -> dict[str, Any] | None:
    if obj is None:
        return None
    if obj["name"] == "soup":
        return {"name": "soup", "ingredients": ["onion"] * 3, "cooking_tick": cook_time, "is_ready": True}
    return {"name": obj["name"]}


def convert_state(raw: dict[str, Any] | str, layout: Layout, timestep: int, rules: RulesConfig = RULES) -> Snapshot:
    """One state of the data (the dict, or its text) -> this engine's snapshot (`overcooked.snapshot`)."""
    if isinstance(raw, str):
        raw = ast.literal_eval(raw)
    assert isinstance(raw, dict)
    ct = rules.cook_time
    players = []
    for player in raw["players"]:
        facing = tuple(int(v) for v in player["orientation"])
        if facing not in _FACING:
            raise HumanDataError(f"orientation {player['orientation']!r} is not a direction")
        players.append({"pos": [int(v) for v in player["position"]], "orient": _FACING[facing],
                        "held": _held(player.get("held_object"), ct)})
    pot_cells = {(int(x), int(y)) for x, y in layout.pot_pos}
    pots = {cell: (0, -1) for cell in pot_cells}
    counter_objects = []
    for obj in raw["objects"].values():
        cell = (int(obj["position"][0]), int(obj["position"][1]))
        if cell in pot_cells:
            name, onions, tick = obj["state"]
            if name != "onion" or obj["name"] != "soup":
                raise HumanDataError(f"pot at {list(cell)} holds {obj!r}, only onion soups are supported")
            pots[cell] = (int(onions), min(int(tick), ct) if onions == 3 else -1)
        else:
            counter_objects.append({"pos": list(cell), **_held(obj, ct)})  # type: ignore[dict-item]
    counter_objects.sort(key=lambda obj: (obj["pos"][1], obj["pos"][0]))
    # the canonical form of the snapshot schema: round-trip through the engine's state
    snapshot = {"timestep": timestep, "players": players, "counter_objects": counter_objects,
                "pots": [{"pos": [int(x), int(y)], "num_onions": pots[(int(x), int(y))][0],
                          "cooking_tick": pots[(int(x), int(y))][1]} for x, y in layout.pot_pos]}
    return to_snapshot(layout, from_snapshot(layout, snapshot, rules), rules)


def trial_records(trial: Trial, episode: int) -> list[dict[str, Any]]:
    """The trace records of one trial: its reset, one step per frame, its end."""
    layout, rows = trial.layout, trial.rows
    info = {key: rows[0][key] for key in _TRIAL_KEYS if key in rows[0]}
    records: list[dict[str, Any]] = [{
        "type": "reset", "episode": episode, "trial_id": trial.trial_id, "split": trial.split,
        "worker": trial.worker, "source_layout": trial.source_layout, "trial": info,
        "state": convert_state(rows[0]["state"], layout, 0),
    }]
    for t, row in enumerate(rows):
        reward = int(row["reward"])
        source = {key: value for key, value in row.items() if key not in (*_TRIAL_KEYS, "layout", "split")}
        records.append({
            "type": "step", "episode": episode, "t": t, "actions": convert_joint_action(row["joint_action"]),
            "sparse_reward": reward, "state": convert_state(row["next_state"], layout, t + 1), "source": source,
        })
    records.append({"type": "episode_end", "episode": episode, "steps": len(rows),
                    "score": int(rows[-1]["score"])})
    return records


def write_trace(path: Path, split: str, trials: Sequence[Trial]) -> None:
    """One trace file (`.jsonl.gz`) for trials of one split and layout."""
    layout = trials[0].layout
    header = {
        "type": "header", "schema_version": 1, "layout": layout.name,
        "layout_source": f"overcooked-ai 1.1.0 human data, layout_name {trials[0].source_layout!r}",
        "grid": list(layout.grid), "num_players": layout.n_agents, "dynamics": "old", "mdp_params": MDP_PARAMS,
        "horizon": max(len(trial.rows) for trial in trials), "episodes": len(trials),
        "source": {"distribution": SDIST, "sha256": SDIST_SHA256, "split": split,
                   "pickle_sha256": PICKLE_SHA256[split]},
        "compares": ["state", "sparse_reward"],
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_suffix(".partial")
    with gzip.open(partial, "wt") as handle:
        handle.write(json.dumps(header) + "\n")
        for episode, trial in enumerate(trials):
            for record in trial_records(trial, episode):
                handle.write(json.dumps(record) + "\n")
    partial.replace(path)


def by_layout(trials: Iterable[Trial]) -> dict[str, list[Trial]]:
    out: dict[str, list[Trial]] = {}
    for trial in trials:
        out.setdefault(trial.layout.name, []).append(trial)
    return out


@dataclass(frozen=True)
class Transition:
    """One frame of a trial: the state before, the joint action, the state after and the data's reward."""

    trial_id: str
    t: int
    before: Snapshot
    actions: list[int]
    after: Snapshot
    reward: int


def transitions(trace: Trace) -> list[Transition]:
    """Every frame of a converted trace file, each with the data's own state before it."""
    items = []
    for episode in trace.episodes:
        trial_id = str(episode.record.get("trial_id", episode.index))
        before = episode.reset
        for record in episode.steps:
            items.append(Transition(trial_id, int(record["t"]), before, list(record["actions"]), record["state"],
                                    int(record["sparse_reward"])))
            before = record["state"]
    return items


@dataclass
class ReplayResult:
    """Per transition: does the engine, started from the data's state, reach the data's next state and reward."""

    transitions: int = 0
    state_matches: int = 0
    reward_matches: int = 0
    reward_mismatches: Counter[str] = field(default_factory=Counter)
    """Disagreements by kind: "data 5, engine 20 (a delivery)"."""
    examples: list[str] = field(default_factory=list)
    """The first few disagreements, by trial and frame."""

    def to_dict(self) -> dict[str, Any]:
        return {"transitions": self.transitions, "state_matches": self.state_matches,
                "reward_matches": self.reward_matches, "reward_mismatches": dict(self.reward_mismatches),
                "examples": self.examples}


def replay_transitions(layout: Layout, items: Sequence[Transition], rules: RulesConfig = RULES,
                       keep: int = 5) -> ReplayResult:
    """Step every transition once, all as one batch, from the data's own state (not the engine's last one)."""
    result = ReplayResult(transitions=len(items))
    if not items:
        return result
    state = stack([from_snapshot(layout, item.before, rules) for item in items])
    actions = np.array([item.actions for item in items], dtype=np.int64)
    after, events = step(layout, state, actions, rules)
    sparse = compute_rewards(events, rules).sparse.sum(axis=1)
    delivered = [bool(row.any()) for row in np.asarray(events.soup_delivered)]
    for game, item in enumerate(items):
        found = first_difference(item.after, to_snapshot(layout, after, rules, game))
        if found is None:
            result.state_matches += 1
        elif len(result.examples) < keep:
            result.examples.append(f"{item.trial_id} t={item.t}: {found[0]}: data {found[1]!r}, engine {found[2]!r}")
        engine = int(sparse[game])
        if engine == item.reward:
            result.reward_matches += 1
            continue
        kind = "a delivery" if delivered[game] else "no delivery"
        result.reward_mismatches[f"data {item.reward}, engine {engine} ({kind})"] += 1
        if len(result.examples) < keep:
            result.examples.append(f"{item.trial_id} t={item.t}: reward: data {item.reward}, engine {engine}")
    return result


def replay_file(path: Path, delivery_reward: int | None = None) -> ReplayResult:
    """Replay a converted trace file transition by transition (optionally under another delivery reward)."""
    trace = read_trace(path)
    rules = trace.rules if delivery_reward is None else replace(trace.rules, delivery_reward=delivery_reward)
    return replay_transitions(trace.layout, transitions(trace), rules)


def convert(rows: Iterable[dict[str, Any]], split: str, out: Path) -> list[Path]:
    """Write `out/<split>/<layout>.jsonl.gz` for every layout of the rows; returns the files."""
    written = []
    for name, group in sorted(by_layout(group_trials(rows, split)).items()):
        path = out / split / f"{name}.jsonl.gz"
        write_trace(path, split, group)
        written.append(path)
    return written


def read_rows(path: Path) -> list[dict[str, Any]]:
    """Raw rows saved as JSON lines: `slice` writes them (the tests' sample), each with its `split` added."""
    with gzip.open(path, "rt") if path.suffix == ".gz" else open(path) as handle:
        return [json.loads(line) for line in handle if line.strip()]


def write_rows(path: Path, rows: Iterable[dict[str, Any]]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with gzip.open(path, "wt") as handle:
        for row in rows:
            handle.write(json.dumps(row, sort_keys=True) + "\n")


def import_all(cache: Path | None = None) -> list[Path]:
    """Fetch (once) and convert both splits into `<cache>/traces/<split>/<layout>.jsonl.gz`."""
    cache = cache or default_cache()
    pickles = fetch(cache)
    written = []
    for split in SPLITS:
        written += convert(read_split(pickles[split], split), split, cache / "traces")
    return written


def trace_files(cache: Path | None = None, split: str | None = None) -> list[Path]:
    """The converted trace files in a cache (after `import`), optionally of one split."""
    root = (cache or default_cache()) / "traces"
    return sorted(root.glob(f"{split or '*'}/*.jsonl.gz"))


MEASURED = ("share", "idle", "hand_offs_given", "blocked", "noop_interacts")
"""The per-seat measures the human-data table reports (`overcooked.measures`)."""
PER_STEPS = 400
"""Counts are reported per this many steps, the length of our games (a trial is about 1,200 frames)."""


def trial_measures(trace: Trace) -> list[dict[str, Any]]:
    """The teamwork measures of every trial of a trace file.

    Each frame is stepped from the data's own state (as `replay` does), in order, so that a hand-off is followed
    from its put to its take.
    """
    layout, rules = trace.layout, trace.rules
    out = []
    for episode in trace.episodes:
        tracker = Tracker(layout, 1)
        before = episode.reset
        for record in episode.steps:
            state = from_snapshot(layout, before, rules)
            after, events = step(layout, state, np.array([record["actions"]], dtype=np.int64), rules)
            tracker.step(state, after, events)
            before = record["state"]
        measures = tracker.result()
        steps = int(measures["steps"][0])
        seats = seat_rows(measures)
        out.append({"trial_id": str(episode.record.get("trial_id", episode.index)), "steps": steps,
                    "seats": seats, "concurrent": float(measures["concurrent"][0]),
                    "hand_off_wait": float(measures["hand_off_wait"][0]),
                    "max_share": max((s["share"] for s in seats if not math.isnan(s["share"])), default=math.nan)})
    return out


def measures_markdown(report: dict[str, list[dict[str, Any]]], ordered: bool = False) -> str:
    """Per layout (or per team: any row name), the mean over trials (and over both seats) of each measure.

    Rows are sorted by name, or in the report's order with `ordered`.
    """
    lines = ["| layout | trials | larger seat's chain share | idle share | concurrent | hand-offs / 400 steps | "
             "hand-off wait [steps] | blocked moves / 400 steps | no-op interacts / 400 steps |",
             "|---|---|---|---|---|---|---|---|---|"]

    def mean(values: Iterable[float]) -> float:
        kept = [v for v in values if not math.isnan(v)]
        return float(np.mean(kept)) if kept else math.nan

    def per_steps(trials: list[dict[str, Any]], field: str) -> float:
        return mean(sum(s[field] for s in t["seats"]) * PER_STEPS / t["steps"] for t in trials)

    for name, trials in (report.items() if ordered else sorted(report.items())):
        lines.append(f"| {name} | {len(trials)} | {mean(t['max_share'] for t in trials):.2f} | "
                     f"{mean(s['idle'] for t in trials for s in t['seats']):.2f} | "
                     f"{mean(t['concurrent'] for t in trials):.2f} | {per_steps(trials, 'hand_offs_given'):.1f} | "
                     f"{mean(t['hand_off_wait'] for t in trials):.1f} | {per_steps(trials, 'blocked'):.1f} | "
                     f"{per_steps(trials, 'noop_interacts'):.1f} |")
    return "\n".join(lines)


def _markdown(report: dict[str, dict[str, Any]]) -> str:
    lines = ["| file | transitions | state matches | reward matches | reward disagreements |", "|---|---|---|---|---|"]
    for name, r in report.items():
        kinds = "; ".join(f"{count} × {kind}" for kind, count in r["reward_mismatches"].items()) or "none"
        lines.append(f"| {name} | {r['transitions']} | {r['state_matches'] / r['transitions']:.2%} | "
                     f"{r['reward_matches'] / r['transitions']:.2%} | {kinds} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m overcooked.human_data", description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cache", type=Path, default=None,
                        help=f"download and trace directory (default {default_cache()})")
    commands = parser.add_subparsers(dest="command", required=True)
    commands.add_parser("import", help="download the pinned sdist (once) and convert both splits to traces")
    replay = commands.add_parser("replay", help="replay every converted transition and report matches per file")
    replay.add_argument("files", nargs="*", type=Path, help="trace files (default: every imported file)")
    replay.add_argument("--delivery-reward", type=int, default=None,
                        help="replay under another delivery reward (the engine's default is 20)")
    replay.add_argument("--json", type=Path, default=None, help="also write the report as JSON here")
    measured = commands.add_parser("measures", help="teamwork measures of every imported trial, per layout")
    measured.add_argument("--out", type=Path, default=None, help="write <out>.json and <out>.md")
    sample = commands.add_parser("slice", help="save the raw rows of a few trials (the tests' sample)")
    sample.add_argument("--out", type=Path, required=True)
    sample.add_argument("--trial", action="append", required=True,
                        help="trial id such as test-random0-w3 (repeatable)")
    args = parser.parse_args(argv)
    try:
        if args.command == "import":
            for path in import_all(args.cache):
                print(f"wrote {path}")
            return 0
        if args.command == "slice":
            wanted = set(args.trial)
            pickles = fetch(args.cache)
            trials = [trial for split in SPLITS for trial in group_trials(read_split(pickles[split], split), split)
                      if trial.trial_id in wanted]
            if missing := wanted - {trial.trial_id for trial in trials}:
                raise HumanDataError(f"no trial {sorted(missing)}")
            rows = [{**row, "split": trial.split} for trial in trials for row in trial.rows]
            write_rows(args.out, rows)
            print(f"wrote {len(rows)} rows of {len(wanted)} trials to {args.out}")
            return 0
        if args.command == "measures":
            files = trace_files(args.cache)
            if not files:
                raise HumanDataError("no trace files: run `python -m overcooked.human_data import` first")
            by_layout_name: dict[str, list[dict[str, Any]]] = {}
            for path in files:
                trace = read_trace(path)
                by_layout_name.setdefault(trace.layout.name, []).extend(trial_measures(trace))
            text = ("Teamwork measures (`overcooked.measures`, docs/measures.md) of overcooked-ai's human-human "
                    "trials, both splits, each frame stepped from the data's own state. Made with `python -m "
                    "overcooked.human_data measures --out results/human_data/measures`.\n\n"
                    + measures_markdown(by_layout_name) + "\n")
            print(text)
            if args.out:
                args.out.parent.mkdir(parents=True, exist_ok=True)
                args.out.with_suffix(".json").write_text(json.dumps(by_layout_name, indent=1) + "\n")
                args.out.with_suffix(".md").write_text(text)
            return 0
        files = args.files or trace_files(args.cache)
        if not files:
            raise HumanDataError("no trace files: run `python -m overcooked.human_data import` first")
        report = {}
        for path in files:
            report[f"{path.parent.name}/{path.name.removesuffix('.jsonl.gz')}"] = replay_file(
                path, args.delivery_reward).to_dict()
        print(_markdown(report))
        if args.json:
            args.json.write_text(json.dumps(report, indent=1) + "\n")
        perfect = all(r["state_matches"] == r["transitions"] for r in report.values())
        return 0 if perfect else 1
    except (HumanDataError, TraceFormatError, SnapshotError, LayoutError, OSError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
