#!/usr/bin/env bash
# Session 22: more seeds for pipeline's recipes: MEP at 10M (the study's recipe at 2x, as pl-2x.sh) with --seed 1, and
# GAMMA's shipped recipe (5M) with --seed 1; each checked in the shipped agent's place. Resumable.
set -euo pipefail
cd /work/s22-frozen
source /work/main/.venv/bin/activate
R=$HOME/.cache/ibts/runs
S=$R/study
D=$R/s22
L=pipeline
OUT=/work/main/results/partners/candidates
br() { nice -n 5 python -m training.algorithms.best_response --no-progress --threads 1 --pool-run $S/mep_pool/$L \
  --pool-teams 5 --warmup-env-steps 2000000 --seed 1 "$@"; }
[ -f $D/pl2x-mep-seed1/done.json ] || br --method mep --run-dir $D/pl2x-mep-seed1 --total-env-steps 10000000 &
[ -f $D/pl-gamma-seed1/done.json ] || br --method gamma --gamma-vae $S/gamma_vae/$L --gamma-pool-mix 0.5 \
  --run-dir $D/pl-gamma-seed1 --total-env-steps 5000000 &
wait
for v in pl2x-mep-seed1:mep pl-gamma-seed1:gamma; do
  run=${v%%:*}; m=${v##*:}; M=$(echo $m | tr a-z A-Z)
  [ -f $D/zoo/$run/meta.json ] || nice -n 5 python -m training.algorithms.export --run $D/$run --out $D/zoo/$run \
    --method $m --team 0 --episodes 5 --command "bash $D/pl-seeds2.sh"
  [ -f $OUT/$run.json ] || python -m training.evaluation.partner_check --layouts $L --replace $M=$D/zoo/$run \
    --out $OUT/$run &
done
wait
echo PL SEEDS2 DONE
