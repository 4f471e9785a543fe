#!/usr/bin/env bash
# Session 26: PL-3's MEP with the counter shuffle (0.1 a step: items on hand-off counters moved to another free
# cell of their row), seat-agnostic as shipped and at the study's seat 2 only; the study's PL-3 MEP pool, seed 0,
# 3M env-steps. Runs from /work/s26b-frozen (the commit that adds the flag). Resumable.
set -euo pipefail
cd /work/s26b-frozen
source /work/main/.venv/bin/activate
S=$HOME/.cache/ibts/runs/study
D=$HOME/.cache/ibts/runs/s26
L=pipeline_3
OUT=/work/main/results/partners/candidates
br() {  # name flags...
  name=$1; shift; run=$D/$name
  [ -f $run/done.json ] || nice -n 19 python -m training.algorithms.best_response --pool-run $S/mep_pool/$L --method mep \
    --run-dir $run --no-progress --threads 1 --total-env-steps 3000000 --pool-teams 5 --seed 0 --counter-shuffle 0.1 "$@"
  [ -f $D/zoo/$name/meta.json ] || nice -n 19 python -m training.algorithms.export --run $run --out $D/zoo/$name \
    --method mep --team 0 --episodes 5 --unstuck --command "bash $D/pl3-shuffle.sh"
  [ -f $OUT/s26-$name.json ] || (cd /work/main && nice -n 19 python -m training.evaluation.partner_check \
    --layouts $L --replace MEP=$D/zoo/$name --out $OUT/s26-$name)
}
br pl3-mep-shuffle10 & br pl3-mep-seat2-shuffle10 --seat 2 & wait
echo PL3 SHUFFLE DONE
