# Every target sets up what it needs: a fresh clone runs `make test` or `make bench` directly.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp

.PHONY: serve test lint pytest bench bench-training bench-server simulate-study human-data check-traces zoo-2p zoo-3p ibts-2p ibts-3p sweep clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check torch==2.13.0
	$(PY) -m pip install --quiet --disable-pip-version-check -e '.[dev,train,server,pettingzoo,bench,study,llm,sweep]'
	touch $(STAMP)

# The study server on 127.0.0.1:8000 (SQLite under ./data/) with the demo study open; prints the admin secret.
serve: $(STAMP)
	@secret=$${IBTS_ADMIN_SECRET:-$$($(PY) -c "import secrets; print(secrets.token_urlsafe(18))")}; \
	echo "ibts: open http://127.0.0.1:8000  (experimenter: http://127.0.0.1:8000/admin, admin secret: $$secret)"; \
	IBTS_ADMIN_SECRET=$$secret IBTS_STUDY_CONFIG=$${IBTS_STUDY_CONFIG:-study/configs/demo.toml} \
	$(PY) -m server --host 127.0.0.1 --port 8000

test: lint pytest

pytest: $(STAMP)
	$(PY) -m pytest -q -rfEs -n 2
	cd web && node --test test/

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy
	$(VENV)/bin/lint-imports

bench: $(STAMP)
	$(PY) -m benchmarks.engine

bench-training: $(STAMP)
	$(PY) -m benchmarks.training

# The study's IBTS partner on FC-3, then the greedy agent for comparison, the capacity run, and agent inference.
bench-server: $(STAMP)
	$(PY) -m benchmarks.server --games 50 --steps 60 --pace 0.5
	$(PY) -m benchmarks.server --games 50 --steps 60 --pace 0.5 --agent greedy
	$(PY) -m benchmarks.server --games 10 --steps 100 --pace 0
	$(PY) -m benchmarks.agents

# An experiments file's whole graph as Ray tasks (the shipped zoo's recipes by default: many hours on 2 cores,
# resumable: rerun after an interruption). Runs under $IBTS_RUNS_DIR/<name>/; see docs/experiments.md.
# make sweep SWEEP_ARGS="--dry-run"   or   SWEEP_ARGS="--only pipeline_3"   or   EXPERIMENT=experiments/smoke.toml
EXPERIMENT ?= experiments/study.toml
sweep: $(STAMP)
	$(PY) -m training.sweep $(EXPERIMENT) $(SWEEP_ARGS)

# Trained agents (hours on 2 cores; resumable: rerun after an interruption).
zoo-2p: $(STAMP)
	for layout in forced_coordination asymmetric_advantages pipeline; do \
		nice $(PY) -m training.zoo --layout $$layout || exit 1; done

zoo-3p: $(STAMP)
	for layout in forced_coordination_3 asymmetric_advantages_3 pipeline_3; do \
		nice $(PY) -m training.zoo --layout $$layout || exit 1; done

# IBTS bundles (pool -> predictor -> seat teachers -> student; resumable, see docs/ibts.md).
# FC's pool was trained with the paper's classifier baseline, PL's and AA's with the marginal one (docs/ibts.md);
# PL-3's pool earns its intrinsic rewards only once it cooks (--shaping-after-score, docs/ibts.md).
ibts-2p: $(STAMP)
	nice $(PY) -m training.ibts --layout forced_coordination
	for layout in pipeline asymmetric_advantages; do \
		nice $(PY) -m training.ibts --layout $$layout --influence-baseline marginal || exit 1; done

ibts-3p: $(STAMP)
	nice $(PY) -m training.ibts --layout pipeline_3 --influence-baseline marginal --shaping-after-score 20
	for layout in forced_coordination_3 asymmetric_advantages_3; do \
		nice $(PY) -m training.ibts --layout $$layout --influence-baseline marginal || exit 1; done

# The paper's study with bot participants (10 units per condition, 400-step games), then release, verify and
# analysis: about 6 minutes on 2 cores. Writes $(SIM_DIR)/{release,report}.
SIM_DIR ?= $(or $(IBTS_RUNS_DIR),$(HOME)/.cache/ibts)/simulated-study
simulate-study: $(STAMP)
	rm -rf $(SIM_DIR)
	nice $(PY) -m study.simulate --out $(SIM_DIR) --units 10

# overcooked-ai's human trials: download the pinned sdist once (pip), convert both splits, replay every frame.
human-data: $(STAMP)
	$(PY) -m overcooked.human_data import
	$(PY) -m overcooked.human_data replay --json docs/human_data/replay.json
	$(PY) -m overcooked.human_data replay --delivery-reward 20 --json docs/human_data/replay_delivery_reward_20.json

check-traces: $(STAMP)
	$(PY) -m overcooked check-trace tests/data/engine-traces/*.jsonl.gz tests/data/human_traces/*/*.jsonl.gz

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
