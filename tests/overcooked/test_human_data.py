"""overcooked-ai's human trials: conversion, replay, and the pinned-digest guard (on the shipped slice)."""

from __future__ import annotations

import gzip
import json
import pickle
from pathlib import Path

import pytest

from overcooked import human_data as hd
from overcooked.enums import Action
from overcooked.layouts import get_layout
from overcooked.trace import TraceFormatError, check_trace, read_trace

SLICE = Path(__file__).parents[1] / "data" / "human_trials_slice.jsonl.gz"
SHIPPED_TRACES = Path(__file__).parents[1] / "data" / "human_traces"


@pytest.fixture(scope="module")
def rows() -> list[dict]:
    return hd.read_rows(SLICE)


@pytest.fixture(scope="module")
def traces(rows, tmp_path_factory) -> list[Path]:
    out = tmp_path_factory.mktemp("traces")
    files = []
    for split in sorted({row["split"] for row in rows}):
        files += hd.convert([row for row in rows if row["split"] == split], split, out)
    return files


def test_the_slice_converts_into_one_trace_per_split_and_layout(rows, traces):
    names = sorted(f"{path.parent.name}/{path.name}" for path in traces)
    assert names == ["test/forced_coordination.jsonl.gz", "train/asymmetric_advantages.jsonl.gz",
                     "train/counter_circuit.jsonl.gz"]
    for path in traces:
        trace = read_trace(path)
        (episode,) = trace.episodes
        trial = [row for row in rows if f"{row['split']}-{row['layout_name']}-w{row['workerid_num']}"
                 == episode.record["trial_id"]]
        assert len(episode.steps) == len(trial) > 1000
        assert trace.rules.delivery_reward == 5 and trace.rules.cook_time == 20
        assert episode.record["worker"] == trial[0]["workerid_num"]
        assert [step["source"]["time_left"] for step in episode.steps] == [row["time_left"] for row in trial]
        # the data's own score column is the running sum of its rewards, and the steps keep those rewards
        assert sum(step["sparse_reward"] for step in episode.steps) == trial[-1]["score"] > 0


def _records(path: Path) -> list[dict]:
    with gzip.open(path, "rt") as handle:
        return [json.loads(line) for line in handle]


def test_the_conversion_reproduces_the_shipped_converted_slice(traces):
    shipped = sorted(SHIPPED_TRACES.glob("*/*.jsonl.gz"))
    assert [p.relative_to(SHIPPED_TRACES) for p in shipped] == sorted(p.relative_to(p.parents[1]) for p in traces)
    for path in traces:
        assert _records(path) == _records(SHIPPED_TRACES / path.parent.name / path.name), path


def test_every_transition_of_the_slice_replays_exactly(traces):
    for path in traces:
        result = hd.replay_file(path)
        assert result.transitions > 1000
        matches = (result.state_matches, result.reward_matches)
        assert matches == (result.transitions, result.transitions), result.examples
        assert check_trace(read_trace(path)) is None  # and a rollout from the first frame never leaves the data


def test_the_rewards_disagree_under_the_engine_default_exactly_on_deliveries(rows, traces):
    path = next(p for p in traces if p.parent.name == "test")
    result = hd.replay_file(path, delivery_reward=20)
    delivering = sum(1 for row in rows if row["split"] == "test" and row["reward"])
    assert result.state_matches == result.transitions
    assert dict(result.reward_mismatches) == {"data 5, engine 20 (a delivery)": delivering}


def test_a_changed_state_in_a_converted_trace_is_found(traces, tmp_path):
    path = traces[0]
    with gzip.open(path, "rt") as handle:
        records = [json.loads(line) for line in handle]
    step = next(r for r in records if r["type"] == "step" and r["t"] == 50)
    step["state"]["players"][0]["orient"] = (step["state"]["players"][0]["orient"] + 1) % 4
    broken = tmp_path / "broken.jsonl.gz"
    with gzip.open(broken, "wt") as handle:
        handle.writelines(json.dumps(r) + "\n" for r in records)
    mismatch = check_trace(read_trace(broken))
    assert mismatch is not None and mismatch.t == 50 and mismatch.field == "state.players[0].orient"
    assert hd.replay_file(broken).state_matches == hd.replay_file(path).transitions - 2  # into and out of t=50


def test_a_header_that_compares_an_unknown_field_is_refused(traces, tmp_path):
    with gzip.open(traces[0], "rt") as handle:
        lines = handle.readlines()
    header = json.loads(lines[0])
    header["compares"] = ["state", "soup_count"]
    bad = tmp_path / "bad.jsonl.gz"
    with gzip.open(bad, "wt") as handle:
        handle.writelines([json.dumps(header) + "\n", *lines[1:3]])
    with pytest.raises(TraceFormatError, match="soup_count"):
        read_trace(bad)


def test_state_mapping_on_a_hand_made_forced_coordination_state():
    layout = get_layout("forced_coordination")  # pots at (3, 0) and (4, 1); counter (2, 1); floor (3, 1), (1, 2)
    raw = {
        "players": [
            {"position": [3, 1], "orientation": [1, 0],
             "held_object": {"name": "soup", "position": [3, 1], "state": ["onion", 3, 27]}},
            {"position": [1, 2], "orientation": [0, -1], "held_object": {"name": "onion", "position": [1, 2]}},
        ],
        "objects": {
            "3,0": {"name": "soup", "position": [3, 0], "state": ["onion", 2, 0]},
            "4,1": {"name": "soup", "position": [4, 1], "state": ["onion", 3, 33]},
            "2,1": {"name": "dish", "position": [2, 1]},
        },
        "order_list": ["onion"], "pot_explosion": False,
    }
    snapshot = hd.convert_state(repr(raw), layout, timestep=7)
    assert snapshot["timestep"] == 7
    assert [p["orient"] for p in snapshot["players"]] == [Action.EAST, Action.NORTH]
    assert snapshot["players"][0]["held"] == {"name": "soup", "ingredients": ["onion"] * 3, "cooking_tick": 20,
                                              "is_ready": True}
    assert snapshot["players"][1]["held"] == {"name": "onion"}
    assert snapshot["counter_objects"] == [{"pos": [2, 1], "name": "dish"}]
    idle, ready = snapshot["pots"]
    assert (idle["status"], idle["num_onions"], idle["cooking_tick"]) == ("idle", 2, -1)
    assert (ready["status"], ready["num_onions"], ready["cooking_tick"]) == ("ready", 3, 20)  # 33 capped at 20


def test_actions_and_bad_values():
    assert hd.convert_joint_action("[[0, -1], 'INTERACT']") == [Action.NORTH, Action.INTERACT]
    assert hd.convert_joint_action("[[-1, 0], [0, 0]]") == [Action.WEST, Action.STAY]
    assert hd.convert_joint_action("[[1, 0], [0, 1]]") == [Action.EAST, Action.SOUTH]
    with pytest.raises(hd.HumanDataError, match="unknown action"):
        hd.convert_action([1, 1])
    with pytest.raises(hd.HumanDataError, match="orientation"):
        hd.convert_state({"players": [{"position": [3, 1], "orientation": [0, 0]}] * 2, "objects": {}},
                         get_layout("forced_coordination"), 0)


def test_trials_with_missing_or_unchained_frames_are_refused(rows):
    trial = [dict(row) for row in rows if row["split"] == "test"]
    with pytest.raises(hd.HumanDataError, match="frames are not 0, 1, 2"):
        hd.group_trials(trial[:10] + trial[11:], "test")
    trial[5]["next_state"] = next(row["state"] for row in trial if row["state"] != trial[6]["state"])
    with pytest.raises(hd.HumanDataError, match="frame 5's next_state"):
        hd.group_trials(trial, "test")
    with pytest.raises(hd.HumanDataError, match="unknown layout_name 'random9'"):
        hd.group_trials([{**trial[0], "layout_name": "random9"}], "test")


class _Payload:
    """A pickle that writes a file when it is loaded: what a tampered data file could do."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (Path.write_text, (self.marker, "pickle code ran"))


def test_a_pickle_that_is_not_the_pinned_file_is_never_unpickled(tmp_path):
    marker = tmp_path / "ran"
    tampered = tmp_path / "clean_train_trials.pickle"
    tampered.write_bytes(pickle.dumps(_Payload(marker)))
    pickle.loads(pickle.dumps(_Payload(tmp_path / "control")))  # the payload does run when unpickled...
    assert (tmp_path / "control").exists()
    with pytest.raises(hd.HumanDataError, match="is not the pinned"):
        hd.read_split(tampered, "train")
    assert not marker.exists()  # ...but read_split refused it before unpickling
    with pytest.raises(hd.HumanDataError, match="unknown split 'dev'"):
        hd.read_split(tampered, "dev")


def test_a_tampered_sdist_in_the_cache_is_refused_before_it_is_opened(tmp_path):
    (tmp_path / hd.SDIST).write_bytes(b"not the sdist")
    with pytest.raises(hd.HumanDataError, match="sha256 .* is not the pinned"):
        hd.fetch(tmp_path)


def test_the_command_line_replays_files_and_explains_a_missing_import(traces, tmp_path, capsys):
    assert hd.main(["replay", str(traces[0]), "--json", str(tmp_path / "report.json")]) == 0
    printed = capsys.readouterr().out
    assert "| test/forced_coordination | 1204 | 100.00% | 100.00% | none |" in printed
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["test/forced_coordination"]["state_matches"] == 1204
    assert hd.main(["--cache", str(tmp_path / "empty"), "replay"]) == 2
    assert "run `python -m overcooked.human_data import` first" in capsys.readouterr().err
    (tmp_path / "bad.jsonl").write_text("not a trace\n")
    assert hd.main(["replay", str(tmp_path / "bad.jsonl")]) == 2
    assert "bad.jsonl:1: not JSON" in capsys.readouterr().err


def test_the_measures_of_the_slice_count_every_trial_frame_and_delivery(rows, traces):
    trials = {(row["split"], row["workerid_num"], row["layout_name"]) for row in rows}
    assert sum(len(hd.trial_measures(read_trace(path))) for path in traces) == len(trials)
    for path in traces:
        trace = read_trace(path)
        measured = hd.trial_measures(trace)
        frames = [record for episode in trace.episodes for record in episode.steps]
        deliveries = sum(1 for record in frames if record["sparse_reward"])
        assert sum(t["steps"] for t in measured) == len(frames)
        assert sum(s["served"] for t in measured for s in t["seats"]) == deliveries > 0
        for trial in measured:
            shares = [s["share"] for s in trial["seats"]]
            assert sum(shares) == pytest.approx(1.0) and trial["max_share"] == max(shares)
            given = sum(s["hand_offs_given"] for s in trial["seats"])
            assert given == sum(s["hand_offs_received"] for s in trial["seats"])
            assert 0.0 <= trial["concurrent"] <= 1.0
    table = hd.measures_markdown({"forced_coordination": hd.trial_measures(read_trace(traces[0]))})
    assert table.splitlines()[2].startswith("| forced_coordination | ")
