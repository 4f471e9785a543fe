#!/usr/bin/env bash
# Session 26: pipeline's new study recipe (candidate runs adopted into the study's nodes; IBTS's distillation by the
# sweep) and AA's IBTS exported into the zoo. Run from /work/main with a clean tree.
set -euo pipefail
cd /work/main
source .venv/bin/activate
nice -n 10 python -m training.experiments.sweep experiments/study.toml --only export/pipeline/mep export/pipeline/gamma \
  export/pipeline/ibts export/asymmetric_advantages/ibts --cpus 2 --no-progress
echo SHIP PL DONE
