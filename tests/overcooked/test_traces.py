import gzip
import json
from pathlib import Path

import pytest

from overcooked.__main__ import main
from overcooked.trace import check_trace, read_trace

TRACES = sorted((Path(__file__).parents[1] / "data" / "engine-traces").glob("*.jsonl.gz"))


def test_traces_are_shipped():
    assert len(TRACES) >= 6
    players = {read_trace(path).layout.n_agents for path in TRACES}
    assert players == {2, 3, 4}


@pytest.mark.parametrize("path", TRACES, ids=lambda p: p.name)
@pytest.mark.parametrize("batched", [True, False], ids=["batched", "single"])
def test_trace_replays_exactly(path, batched):
    assert check_trace(read_trace(path), batched=batched) is None


def test_cli_passes_on_all_traces(capsys):
    assert main(["check-trace", *map(str, TRACES)]) == 0
    assert capsys.readouterr().out.count("ok ") == len(TRACES)


def _rewrite(path: Path, out: Path, edit) -> Path:
    lines = [json.loads(line) for line in gzip.open(path, "rt")]
    edit(lines)
    out.write_text("\n".join(json.dumps(line) for line in lines) + "\n")
    return out


def test_cli_reports_the_first_mismatch(tmp_path, capsys):
    def corrupt(lines):
        steps = [r for r in lines if r["type"] == "step"]
        steps[57]["state"]["players"][1]["orient"] = (steps[57]["state"]["players"][1]["orient"] + 1) % 4
        steps[90]["shaped_reward_by_agent"][0] += 3

    bad = _rewrite(TRACES[0], tmp_path / "bad.jsonl", corrupt)
    assert main(["check-trace", str(bad)]) == 1
    out = capsys.readouterr().out
    assert "episode 0, step t=57: state.players[1].orient" in out


def test_reward_mismatch_is_reported(tmp_path):
    def corrupt(lines):
        [r for r in lines if r["type"] == "step"][10]["sparse_reward_by_agent"][0] = 20

    mismatch = check_trace(read_trace(_rewrite(TRACES[0], tmp_path / "r.jsonl", corrupt)))
    assert mismatch is not None and mismatch.field == "step.sparse_reward_by_agent[0]" and mismatch.t == 10


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda h: h["mdp_params"].update(old_dynamics=False), "old_dynamics"),
        (lambda h: h["grid"].__setitem__(1, h["grid"][1][:-1] + "T"), "tomato"),
        (lambda h: h["mdp_params"].update(start_all_orders=[{"ingredients": ["onion", "onion"]}]), "3-onion"),
    ],
)
def test_unsupported_traces_are_refused(tmp_path, capsys, edit, message):
    bad = _rewrite(TRACES[0], tmp_path / "u.jsonl", lambda lines: edit(lines[0]))
    assert main(["check-trace", str(bad)]) == 1
    assert message in capsys.readouterr().err


def test_missing_file_is_an_error(capsys):
    assert main(["check-trace", "/nonexistent/trace.jsonl"]) == 1
    assert "cannot replay" in capsys.readouterr().err
