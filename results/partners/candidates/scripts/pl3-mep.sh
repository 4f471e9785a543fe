#!/usr/bin/env bash
# Session 21: PL-3's MEP best response per seat, each seat trained there only (--seat s), on the study's PL-3 MEP pool
# (the sweep's mep_pool/pipeline_3, seed 100, gated at 20). Seat 2 (the study's) first. Then one policy of the three
# runs and the partner check in the shipped MEP's place. Resumable: rerun it.
set -euo pipefail
cd /work/s21-frozen
source /work/main/.venv/bin/activate
R=$HOME/.cache/ibts/runs
S=$R/study
C=$R/s21
L=pipeline_3
OUT=/work/main/results/partners/candidates
until [ -f $S/mep_pool/$L/done.json ]; do sleep 30; done
br() { nice -n 19 python -m training.algorithms.best_response --no-progress --threads 1 --pool-run $S/mep_pool/$L --method mep --pool-teams 5 --total-env-steps 3000000 "$@"; }
for s in 2 1 0; do
  [ -f $C/pl3-mep-seat$s/done.json ] || br --seat $s --run-dir $C/pl3-mep-seat$s
done
[ -f $C/zoo/pl3-mep-perseat/meta.json ] || nice -n 19 python -m training.algorithms.export --seat-run $C/pl3-mep-seat0 \
  --seat-run $C/pl3-mep-seat1 --seat-run $C/pl3-mep-seat2 --out $C/zoo/pl3-mep-perseat --method mep --team 0 --episodes 5 \
  --command "bash $C/pl3-mep.sh"
[ -f $OUT/pl3-mep-perseat.json ] || python -m training.evaluation.partner_check --layouts $L --replace MEP=$C/zoo/pl3-mep-perseat --out $OUT/pl3-mep-perseat
echo PL3 MEP PERSEAT DONE
