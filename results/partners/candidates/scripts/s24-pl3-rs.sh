#!/usr/bin/env bash
# Session 24: PL-3's MEP with random starts (probability 0.3) on the study's PL-3 MEP pool (trained again by the
# study sweep): the paper's recipe (seat-agnostic) and the study's seat (2) only, seed 0 as the shipped node, each
# exported with the unstuck rule and put in the shipped MEP's place in the partner check; the study sweep's own
# best response (the shipped recipe trained again) is checked the same way as the baseline.
set -euo pipefail
cd /work/s24-frozen
source /work/main/.venv/bin/activate
R=$HOME/.cache/ibts/runs
S=$R/study
D=$R/s24
L=pipeline_3
OUT=/work/main/results/partners/candidates
until [ -f $S/mep/$L/done.json ]; do sleep 30; done
declare -A FLAGS=([pl3-mep-base]="" [pl3-mep-rs]="--random-starts 0.3" [pl3-mep-rs-seat2]="--random-starts 0.3 --seat 2")
for name in pl3-mep-base pl3-mep-rs pl3-mep-rs-seat2; do
  run=$D/$name; [ $name = pl3-mep-base ] && run=$S/mep/$L
  [ -f $run/done.json ] || nice -n 19 python -m training.algorithms.best_response --no-progress --threads 1 \
    --pool-run $S/mep_pool/$L --method mep --run-dir $run --total-env-steps 3000000 --pool-teams 5 ${FLAGS[$name]}
  [ -f $D/zoo/$name/meta.json ] || nice -n 19 python -m training.algorithms.export --run $run --out $D/zoo/$name \
    --method mep --team 0 --episodes 5 --unstuck --command "bash $D/pl3-rs.sh"
  [ -f $OUT/s24-$name.json ] || (cd /work/main && nice -n 19 python -m training.evaluation.partner_check \
    --layouts $L --replace MEP=$D/zoo/$name --out $OUT/s24-$name)
done
echo PL3 RS DONE
