# Every target sets up what it needs: a fresh clone runs `make test` or `make bench` directly.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp

.PHONY: setup serve test lint-niced docs-niced test-soak test-pg-restart lint pytest docs docs-serve bench bench-training bench-server simulate-study human-data check-traces sweep llm-local llm-local-stop clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check torch==2.13.0
	$(PY) -m pip install --quiet --disable-pip-version-check -e '.[dev,train,server,pettingzoo,bench,study,llm,sweep,docs]'
	touch $(STAMP)

# .venv with every dependency (torch 2.13.0 CPU pinned); each target below makes it first when it is missing or stale.
setup: $(STAMP)

# The study server on 127.0.0.1:8000 (SQLite under ./data/) with the demo study open; prints the admin secret.
serve: $(STAMP)
	@secret=$${IBTS_ADMIN_SECRET:-$$($(PY) -c "import secrets; print(secrets.token_urlsafe(18))")}; \
	echo "ibts: open http://127.0.0.1:8000  (experimenter: http://127.0.0.1:8000/admin, admin secret: $$secret)"; \
	IBTS_ADMIN_SECRET=$$secret IBTS_STUDY_CONFIG=$${IBTS_STUDY_CONFIG:-study/configs/demo.toml} \
	$(PY) -m server --host 127.0.0.1 --port 8000

# pytest's workers often wait (on sockets, subprocesses, timeouts), so lint and the docs build run beside them at a
# lower priority rather than before or after; --output-sync=line keeps their lines whole and pytest's progress live.
test: $(STAMP)
	$(MAKE) --no-print-directory -j3 --output-sync=line pytest lint-niced docs-niced

lint-niced docs-niced: %-niced:
	nice -n 10 $(MAKE) --no-print-directory $*

# The documentation site (mkdocs.yml: tutorials, how-tos, reference with the API from the docstrings, results) into
# site/; --strict fails on any warning, so a page that breaks the build fails `make test`.
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict --quiet

docs-serve: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs serve --dev-addr 127.0.0.1:8001

pytest: $(STAMP)
	$(PY) -m pytest -q -rfEs -n 2 --durations=15 -m "not pg_restart and not soak"
	cd web && node --test test/

# The long randomized runs (`soak` marker): the websocket fuzz at full length. make test runs their quick versions.
test-soak: $(STAMP)
	IBTS_REQUIRE_POSTGRES= $(PY) -m pytest -q -rfEs -m soak  # no soak run is a PostgreSQL test (make test runs those)

# A PostgreSQL server restarted mid-game loses no acknowledged step: it restarts the local cluster, so it runs alone.
test-pg-restart: $(STAMP)
	$(PY) -m pytest -q -rfEs -m pg_restart tests/server/test_store_faults.py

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

# An experiments file's graph as Ray tasks: by default experiments/study.toml, the recipes of every trained agent
# in agents/zoo (many hours on 2 cores for the whole zoo; resumable: rerun after an interruption). Runs go to
# $IBTS_RUNS_DIR/<name>/<node id>; nodes that write into agents/zoo need a committed work tree. docs/experiments.md.
#   make sweep SWEEP_ARGS="--dry-run"                              the graph: every node's status and command
#   make sweep SWEEP_ARGS="--only pipeline"                        one layout's agents, every method, evaluated
#   make sweep SWEEP_ARGS="--only forced_coordination asymmetric_advantages pipeline"   the 2-agent settings
#   make sweep SWEEP_ARGS="--only '*_3'"                           the 3-agent settings
#   make sweep SWEEP_ARGS="--only export/pipeline/ibts"            one agent (here IBTS on pipeline) and its inputs
#   make sweep EXPERIMENT=experiments/smoke.toml                   every stage with tiny budgets (minutes)
EXPERIMENT ?= experiments/study.toml
sweep: $(STAMP)
	$(PY) -m training.experiments.sweep $(EXPERIMENT) $(SWEEP_ARGS)

# The paper's study with bot participants (10 units per condition, 400-step games), then release, verify and
# analysis: about 6 minutes on 2 cores. Writes $(SIM_DIR)/{release,report}.
SIM_DIR ?= $(or $(IBTS_RUNS_DIR),$(HOME)/.cache/ibts)/simulated-study
simulate-study: $(STAMP)
	rm -rf $(SIM_DIR)
	nice $(PY) -m study.simulate --out $(SIM_DIR) --units 10

# overcooked-ai's human trials: download the pinned sdist once (pip), convert both splits, replay every frame, then
# their teamwork measures and the human proxy's teams' beside them (results/human_data/).
human-data: $(STAMP)
	$(PY) -m overcooked.human_data import
	$(PY) -m overcooked.human_data replay --json results/human_data/replay.json
	$(PY) -m overcooked.human_data replay --delivery-reward 20 --json results/human_data/replay_delivery_reward_20.json
	$(PY) -m overcooked.human_data measures --out results/human_data/measures
	$(PY) -m training.evaluation.proxy_measures --out results/human_data/with_proxy

check-traces: $(STAMP)
	$(PY) -m overcooked check-trace tests/data/engine-traces/*.jsonl.gz tests/data/human_traces/*/*.jsonl.gz

# A real LLM for the LLM partners: llama.cpp's server with SmolLM2-135M on 127.0.0.1:8080, in its own venv (.venv-llm;
# the first run builds it, about 15 minutes). Prints the IBTS_LLM_* settings to export. Not part of `make test`.
llm-local:
	bash tools/llm_local.sh start

llm-local-stop:
	bash tools/llm_local.sh stop

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
