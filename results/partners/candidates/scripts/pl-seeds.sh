#!/usr/bin/env bash
# Session 22: the spread of the study's shipped pipeline recipe across best-response seeds: MEP's node (warm-up 2M of
# 5M on the study's MEP pool) again with --seed 1 and 2, each checked in the shipped MEP's place. Resumable.
set -euo pipefail
cd /work/s22-frozen
source /work/main/.venv/bin/activate
R=$HOME/.cache/ibts/runs
S=$R/study
D=$R/s22
L=pipeline
OUT=/work/main/results/partners/candidates
for s in 1 2; do
  [ -f $D/pl-mep-seed$s/done.json ] || nice -n 5 python -m training.algorithms.best_response --no-progress --threads 1 \
    --pool-run $S/mep_pool/$L --method mep --run-dir $D/pl-mep-seed$s --total-env-steps 5000000 --pool-teams 5 \
    --warmup-env-steps 2000000 --seed $s &
done
wait
for s in 1 2; do
  [ -f $D/zoo/pl-mep-seed$s/meta.json ] || nice -n 5 python -m training.algorithms.export --run $D/pl-mep-seed$s \
    --out $D/zoo/pl-mep-seed$s --method mep --team 0 --episodes 5 --command "bash $D/pl-seeds.sh"
  [ -f $OUT/pl-mep-seed$s.json ] || python -m training.evaluation.partner_check --layouts $L \
    --replace MEP=$D/zoo/pl-mep-seed$s --out $OUT/pl-mep-seed$s &
done
wait
echo PL SEEDS DONE
