#!/usr/bin/env bash
# How results/llm/synthetic_llm_fc3.* and fc3_cache.jsonl were made: SmolLM2-135M-Instruct served by
# `make llm-local` on the project's 2-core machine, the LLM partners at every other seat of forced_coordination_3,
# 30-step games (a real model takes about 1.7 s a request). tests/training/test_llm_replay.py replays the cache
# with these settings and no server, and gets the same scores. The agents are results/llm/zoo: the zoo's FC-3 MEP,
# GAMMA and IBTS as they were when the run was made (commit 2e57bfd), before the zoo played with the unstuck rule
# (session 23), so that the cache still holds every prompt; run it with --zoo agents/zoo for today's agents.
set -euo pipefail
cd "$(dirname "$0")/../.."
export IBTS_LLM_BASE_URL=http://127.0.0.1:8080/v1 IBTS_LLM_MODEL=smollm2-135m-instruct IBTS_LLM_CONSTRAIN=grammar \
  IBTS_LLM_CACHE=results/llm/fc3_cache.jsonl IBTS_LLM_MAX_CONCURRENT=2 IBTS_LLM_TIMEOUT_S=120
python -m training.evaluation.paper_eval synthetic --partners llm --settings forced_coordination_3 \
  --methods mep gamma ibts --episodes 1 --horizon 30 --zoo results/llm/zoo --out results/llm --name synthetic_llm_fc3
