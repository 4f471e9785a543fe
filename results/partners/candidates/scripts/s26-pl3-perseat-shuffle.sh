#!/usr/bin/env bash
# Session 26: PL-3's MEP as one best response per seat, each trained at its seat only with the counter shuffle 0.1
# (seat 2's is pl3-shuffle.sh's), joined into one policy and checked. The study's PL-3 MEP pool, seed 0, 3M each.
# Runs from /work/s26e-frozen. Resumable.
set -euo pipefail
cd /work/s26e-frozen
source /work/main/.venv/bin/activate
S=$HOME/.cache/ibts/runs/study
D=$HOME/.cache/ibts/runs/s26
L=pipeline_3
OUT=/work/main/results/partners/candidates
br() {  # seat
  run=$D/pl3-mep-seat$1-shuffle10
  [ -f $run/done.json ] || nice -n 19 python -m training.algorithms.best_response --pool-run $S/mep_pool/$L --method mep \
    --run-dir $run --no-progress --threads 1 --total-env-steps 3000000 --pool-teams 5 --seed 0 --counter-shuffle 0.1 \
    --seat $1
}
br 0 & br 1 & wait
Z=$D/zoo/pl3-mep-perseat-shuffle10
[ -f $Z/meta.json ] || nice -n 19 python -m training.algorithms.export --seat-run $D/pl3-mep-seat0-shuffle10 \
  --seat-run $D/pl3-mep-seat1-shuffle10 --seat-run $D/pl3-mep-seat2-shuffle10 --out $Z --method mep --team 0 \
  --episodes 5 --unstuck --command "bash $D/pl3-perseat-shuffle.sh"
[ -f $OUT/s26-pl3-mep-perseat-shuffle10.json ] || (cd /work/main && nice -n 19 python -m training.evaluation.partner_check \
  --layouts $L --replace MEP=$Z --out $OUT/s26-pl3-mep-perseat-shuffle10)
echo PL3 PERSEAT SHUFFLE DONE
