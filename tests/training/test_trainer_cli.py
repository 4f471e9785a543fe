"""The trainers' command lines: a bad flag or a missing run ends in one `error:` line and exit status 2."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from overcooked.layouts import get_layout
from training.cli import USAGE_ERROR, run_cli


def test_an_input_error_is_one_line_and_status_2(capsys: pytest.CaptureFixture[str]) -> None:
    def bad() -> None:
        raise ValueError("--partner-noise 2.0: a probability in (0, 1]")

    assert run_cli(bad) == USAGE_ERROR
    assert capsys.readouterr().err.startswith("error: --partner-noise 2.0: a probability in (0, 1]")


def test_a_missing_file_names_its_path(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run_cli(lambda: (tmp_path / "run" / "config.json").read_text()) == USAGE_ERROR
    assert f"No such file or directory: {tmp_path / 'run' / 'config.json'}" in capsys.readouterr().err


def test_an_unknown_layout_lists_the_known_ones(capsys: pytest.CaptureFixture[str]) -> None:
    assert run_cli(lambda: get_layout("no_such_layout")) == USAGE_ERROR
    assert capsys.readouterr().err.startswith("error: unknown layout 'no_such_layout'; known: ")


def test_the_command_status_passes_through() -> None:
    assert run_cli(lambda: 3) == 3
    assert run_cli(lambda: "a report") == 0


def test_other_errors_and_the_traceback_switch_raise(monkeypatch: pytest.MonkeyPatch) -> None:
    def broken() -> None:
        raise RuntimeError("a bug, not an input")

    with pytest.raises(RuntimeError):
        run_cli(broken)
    monkeypatch.setenv("IBTS_TRACEBACK", "1")
    with pytest.raises(ValueError):
        run_cli(lambda: int("not a number"))


@pytest.mark.parametrize(
    "module, flags",
    [
        ("training.algorithms.best_response", ["--pool-run", "{missing}", "--method", "mep", "--run-dir", "{out}"]),
        ("training.algorithms.mappo", ["study", "--run-dir", "{out}", "--reseed-dead-at", "1.5"]),
        ("training.algorithms.export", ["--run", "{missing}", "--out", "{out}", "--method", "mep"]),
        ("training.algorithms.predictor", ["--pool-run", "{missing}", "--out", "{out}"]),
        ("training.algorithms.gamma", ["--pool-run", "{missing}", "--out", "{out}"]),
        ("training.algorithms.distill", ["--teacher", "{missing}", "--out", "{out}"]),
        ("training.algorithms.bc", ["--layout", "no_such_layout", "--out", "{out}"]),
    ],
)
def test_each_trainer_reports_bad_input_without_a_traceback(module: str, flags: list[str], tmp_path: Path) -> None:
    argv = [f.format(missing=tmp_path / "missing", out=tmp_path / "out") for f in flags]
    done = subprocess.run([sys.executable, "-m", module, *argv], capture_output=True, text=True, timeout=120)
    assert done.returncode == USAGE_ERROR, done.stderr
    assert "Traceback" not in done.stderr
    assert done.stderr.strip().splitlines()[-1].startswith("error: "), done.stderr
    assert not (tmp_path / "out").exists()  # nothing half-written
