#!/usr/bin/env bash
# Session 26: the tables that read the shipped zoo, made again after pipeline's and AA's IBTS changed.
set -euo pipefail
cd /work/main
source .venv/bin/activate
nice -n 5 python -m training.evaluation.partner_check --layouts pipeline asymmetric_advantages --page docs/results/partner-check.md
nice -n 5 python -m training.evaluation.heldout --layout pipeline --methods mep gamma ibts --episodes 5
nice -n 5 python -m training.evaluation.heldout --layout asymmetric_advantages --methods ibts --episodes 5
nice -n 5 python -m training.evaluation.heldout --layout asymmetric_advantages --methods ibts --partners hproxy --episodes 10
nice -n 5 python -m training.evaluation.heldout --render --page docs/results/zoo.md > /dev/null
nice -n 5 python -m training.evaluation.paper_eval simulated --page docs/results/paper-evaluations.md
nice -n 5 python -m training.evaluation.paper_eval synthetic --partners personas --page docs/results/paper-evaluations.md
echo EVAL SHIP DONE
