#!/usr/bin/env bash
# Session 23: every artefact that plays the greedy cook or the personas, again after the greedy cook's fix (a6ed948).
set -euo pipefail
cd /work/main
source .venv/bin/activate
nice -n 5 python -m training.evaluation.partner_check --page docs/results/partner-check.md
echo PARTNER CHECK DONE
nice -n 5 python -m training.evaluation.heldout --layout forced_coordination --layout asymmetric_advantages --layout pipeline \
  --layout forced_coordination_3 --layout asymmetric_advantages_3 --layout pipeline_3 --partners greedy --page docs/results/zoo.md
echo HELDOUT DONE
nice -n 5 python -m training.evaluation.paper_eval simulated
nice -n 5 python -m training.evaluation.paper_eval synthetic --partners personas
nice -n 5 python -m training.evaluation.paper_eval render --page docs/results/paper-evaluations.md
echo PAPER EVAL DONE
