#!/usr/bin/env bash
# Session 24: the study's IBTS chain on AA up to the shared warm-up (pool, predictor, teacher_warmup), for the next
# session's teachers with random partners in a share of their slots. Resumable (the sweep).
set -euo pipefail
cd /work/s24b-frozen
source /work/main/.venv/bin/activate
nice -n 19 python -m training.experiments.sweep experiments/study.toml --only teacher_warmup/asymmetric_advantages \
  predictor/asymmetric_advantages --cpus 1 --no-progress
echo AA IBTS BASE DONE
