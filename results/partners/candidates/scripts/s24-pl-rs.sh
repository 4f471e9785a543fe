#!/usr/bin/env bash
# Session 24: pipeline's study recipe (random partners for 2M of 5M) with random starts (probability 0.3), MEP and
# GAMMA at best-response seeds 0, 1 and 2 on the study's pools, each exported with the unstuck rule and put in the
# shipped agent's place in the partner check. The same recipe without random starts at the same seeds is
# session 23's pl-seeds.sh (seed 0 ships). Resumable: every step skips what exists.
set -euo pipefail
cd /work/s24-frozen
source /work/main/.venv/bin/activate
R=$HOME/.cache/ibts/runs
S=$R/study
D=$R/s24
L=pipeline
OUT=/work/main/results/partners/candidates
for m in mep gamma; do
  for s in 0 1 2; do
    run=$D/pl-$m-rs-seed$s
    extra=""; [ $m = gamma ] && extra="--gamma-vae $S/gamma_vae/$L --gamma-pool-mix 0.5"
    [ -f $run/done.json ] || nice -n 19 python -m training.algorithms.best_response --no-progress --threads 1 \
      --pool-run $S/mep_pool/$L --method $m $extra --run-dir $run --total-env-steps 5000000 --pool-teams 5 \
      --warmup-env-steps 2000000 --random-starts 0.3 --seed $s
    [ -f $D/zoo/pl-$m-rs-seed$s/meta.json ] || nice -n 19 python -m training.algorithms.export --run $run \
      --out $D/zoo/pl-$m-rs-seed$s --method $m --team 0 --episodes 5 --unstuck --command "bash $D/pl-rs.sh"
    label=$(echo $m | tr a-z A-Z)
    [ -f $OUT/pl24-$m-rs-seed$s.json ] || (cd /work/main && nice -n 19 python -m training.evaluation.partner_check \
      --layouts $L --replace $label=$D/zoo/pl-$m-rs-seed$s --out $OUT/pl24-$m-rs-seed$s)
  done
done
echo PL RS DONE
