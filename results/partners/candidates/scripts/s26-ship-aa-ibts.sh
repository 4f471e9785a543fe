#!/usr/bin/env bash
# Session 26: AA's IBTS distilled again by the study sweep with training_partners (the shipped bundle's run moved to
# s26/study-aa-distill-before), exported into the zoo. Run from /work/main with a clean tree.
set -euo pipefail
cd /work/main
source .venv/bin/activate
nice -n 10 python -m training.experiments.sweep experiments/study.toml --only export/asymmetric_advantages/ibts --cpus 1 --no-progress
echo SHIP AA IBTS DONE
