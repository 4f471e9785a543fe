#!/usr/bin/env bash
# Session 24: finish the study's IBTS chain on pipeline (teachers resume from their checkpoints, then distill, export).
set -euo pipefail
cd /work/s24-frozen
source /work/main/.venv/bin/activate
nice -n 19 python -m training.experiments.sweep experiments/study.toml --only distill/pipeline --cpus 1 --no-progress
echo STUDY PL IBTS DONE
