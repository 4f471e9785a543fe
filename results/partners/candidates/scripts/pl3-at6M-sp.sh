#!/usr/bin/env bash
# Session 21: seat 2 only on PL-3's MEP pool at 6.0M (mep_pool-pl3-12M-at6M), with the study's PL-3 SP teams 0-2
# (another convention) in half of the slots. Checked in the shipped MEP's place. Resumable: rerun it.
set -euo pipefail
cd /work/s21-frozen
source /work/main/.venv/bin/activate
R=$HOME/.cache/ibts/runs
S=$R/study
C=$R/s21
L=pipeline_3
OUT=/work/main/results/partners/candidates
v=pl3-mep-6M-seat2-sp
[ -f $C/$v/done.json ] || nice -n 19 python -m training.algorithms.best_response --no-progress --threads 1 \
  --pool-run $C/mep_pool-pl3-12M-at6M --method mep --pool-teams 5 --total-env-steps 3000000 --seat 2 \
  --mix-pool-run $S/sp/$L --mix-pool-share 0.5 --mix-pool-teams 3 --run-dir $C/$v
[ -f $C/zoo/$v/meta.json ] || nice -n 19 python -m training.algorithms.export --run $C/$v --out $C/zoo/$v --method mep --team 0 --episodes 2 --command "bash $C/pl3-at6M-sp.sh"
[ -f $OUT/$v.json ] || python -m training.evaluation.partner_check --layouts $L --replace MEP=$C/zoo/$v --out $OUT/$v
echo PL3 AT6M SP DONE
