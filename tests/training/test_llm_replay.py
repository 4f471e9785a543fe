"""The committed LLM run (results/llm, SmolLM2-135M on this machine) replays offline from its cache, exactly."""

from __future__ import annotations

import json
import re
import shlex
import shutil
from pathlib import Path

from training.evaluation import paper_eval

ROOT = Path(__file__).parents[2]
RUN = ROOT / "results" / "llm" / "fc3_run.sh"
RESULT = ROOT / "results" / "llm" / "synthetic_llm_fc3.json"
CACHE = ROOT / "results" / "llm" / "fc3_cache.jsonl"


def run_settings() -> tuple[dict[str, str], list[str]]:
    """The IBTS_LLM_* settings the run script exports and the paper_eval arguments it passes."""
    text = RUN.read_text().replace("\\\n", " ")
    exports = dict(re.findall(r"(IBTS_LLM_\w+)=(\S+)", text))
    command = next(line for line in text.splitlines() if "training.evaluation.paper_eval" in line)
    return exports, shlex.split(command)[3:]


def test_the_committed_llm_run_replays_offline_to_the_same_scores(tmp_path, monkeypatch):
    live = json.loads(RESULT.read_text())
    exports, argv = run_settings()
    assert argv[argv.index("--out") + 1] == "results/llm"
    cache = tmp_path / "cache.jsonl"
    shutil.copy(CACHE, cache)  # the replay may not touch the committed file
    for name in ("IBTS_LLM_BASE_URL", "IBTS_LLM_API_KEY", "IBTS_LLM_TOKEN_BUDGET"):
        monkeypatch.delenv(name, raising=False)
    for name, value in exports.items():
        if name != "IBTS_LLM_BASE_URL":  # offline: every reply must come from the cache
            monkeypatch.setenv(name, value)
    monkeypatch.setenv("IBTS_LLM_CACHE", str(cache))
    argv[argv.index("--out") + 1] = str(tmp_path)
    assert paper_eval.main(argv) == 0
    replayed = json.loads((tmp_path / "synthetic_llm_fc3.json").read_text())
    assert replayed["scores"] == live["scores"]
    assert replayed["horizon"] == live["horizon"] == 30
    stats = replayed["llm"]
    assert stats["failures"] == live["llm"]["failures"] and stats["cache_hits"] + stats["failures"] == stats["requests"]
    assert stats["requests"] == live["llm"]["requests"] and stats["replies"] == live["llm"]["replies"]


def test_the_run_script_names_a_model_and_a_cache_in_the_results():
    exports, _ = run_settings()
    assert exports["IBTS_LLM_CACHE"] == "results/llm/fc3_cache.jsonl" and exports["IBTS_LLM_CONSTRAIN"] == "grammar"
    assert json.loads(RESULT.read_text())["llm"]["model"] == exports["IBTS_LLM_MODEL"]
