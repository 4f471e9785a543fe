#!/usr/bin/env bash
# Session 21: PL-3's seat 2 (the study's) trained there only, on the study's MEP pool with the study's PL-3 SP teams
# (sp/pipeline_3, which cook: self-play about 200) in half of the slots (teams 0-2, FCP's: 3 and 4 stay held out). Resumable: rerun it.
set -euo pipefail
cd /work/s21-frozen
source /work/main/.venv/bin/activate
R=$HOME/.cache/ibts/runs
S=$R/study
C=$R/s21
L=pipeline_3
OUT=/work/main/results/partners/candidates
until [ -f $S/sp/$L/done.json ]; do sleep 30; done
[ -f $C/pl3-mep-seat2-sp/done.json ] || nice -n 19 python -m training.algorithms.best_response --no-progress --threads 1 \
  --pool-run $S/mep_pool/$L --method mep --pool-teams 5 --total-env-steps 3000000 --seat 2 \
  --mix-pool-run $S/sp/$L --mix-pool-share 0.5 --mix-pool-teams 3 --run-dir $C/pl3-mep-seat2-sp
[ -f $C/zoo/pl3-mep-seat2-sp/meta.json ] || nice -n 19 python -m training.algorithms.export --run $C/pl3-mep-seat2-sp \
  --out $C/zoo/pl3-mep-seat2-sp --method mep --team 0 --episodes 2 --command "bash $C/pl3-mep-sp.sh"
[ -f $OUT/pl3-mep-seat2-sp.json ] || python -m training.evaluation.partner_check --layouts $L --replace MEP=$C/zoo/pl3-mep-seat2-sp --out $OUT/pl3-mep-seat2-sp
echo PL3 MEP SEAT2 SP DONE
