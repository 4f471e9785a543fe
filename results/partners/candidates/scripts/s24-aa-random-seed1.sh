#!/usr/bin/env bash
# Session 24: aa-random.sh's MEP pair (the study's recipe, and with random partners in a quarter of the slots) at
# best-response seed 1, to see how much of the difference one seed makes.
set -euo pipefail
cd /work/s24b-frozen
source /work/main/.venv/bin/activate
S=$HOME/.cache/ibts/runs/study
D=$HOME/.cache/ibts/runs/s24
L=asymmetric_advantages
OUT=/work/main/results/partners/candidates
declare -A FLAGS=([aa-mep-base-seed1]="" [aa-mep-random25-seed1]="--scripted-partners random --scripted-mix 0.25")
for name in aa-mep-random25-seed1 aa-mep-base-seed1; do
  run=$D/$name
  [ -f $run/done.json ] || nice -n 19 python -m training.algorithms.best_response --pool-run $S/mep_pool/$L --method mep \
    --run-dir $run --no-progress --threads 1 --total-env-steps 5000000 --pool-teams 5 --warmup-env-steps 2000000 \
    --seed 1 ${FLAGS[$name]}
  [ -f $D/zoo/$name/meta.json ] || nice -n 19 python -m training.algorithms.export --run $run --out $D/zoo/$name \
    --method mep --team 0 --episodes 5 --unstuck --command "bash $D/aa-random-seed1.sh"
  [ -f $OUT/s24-$name.json ] || (cd /work/main && nice -n 19 python -m training.evaluation.partner_check \
    --layouts $L --replace MEP=$D/zoo/$name --out $OUT/s24-$name)
done
echo AA RANDOM SEED1 DONE
