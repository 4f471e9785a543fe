#!/usr/bin/env bash
# Session 24: more seeds for AA's random-partner share: GAMMA's study recipe with and without a random quarter at
# best-response seed 1, and MEP with a random half at seed 1.
set -euo pipefail
cd /work/s24b-frozen
source /work/main/.venv/bin/activate
S=$HOME/.cache/ibts/runs/study
D=$HOME/.cache/ibts/runs/s24
L=asymmetric_advantages
OUT=/work/main/results/partners/candidates
G="--gamma-vae $S/gamma_vae/$L --gamma-pool-mix 0.5"
declare -A METHOD=([aa-gamma-random25-seed1]=gamma [aa-gamma-base-seed1]=gamma [aa-mep-random50-seed1]=mep)
declare -A FLAGS=([aa-gamma-random25-seed1]="$G --scripted-partners random --scripted-mix 0.25"
                  [aa-gamma-base-seed1]="$G" [aa-mep-random50-seed1]="--scripted-partners random --scripted-mix 0.5")
for name in aa-mep-random50-seed1 aa-gamma-random25-seed1 aa-gamma-base-seed1; do
  run=$D/$name; m=${METHOD[$name]}
  [ -f $run/done.json ] || nice -n 19 python -m training.algorithms.best_response --pool-run $S/mep_pool/$L --method $m \
    --run-dir $run --no-progress --threads 1 --total-env-steps 5000000 --pool-teams 5 --warmup-env-steps 2000000 \
    --seed 1 ${FLAGS[$name]}
  [ -f $D/zoo/$name/meta.json ] || nice -n 19 python -m training.algorithms.export --run $run --out $D/zoo/$name \
    --method $m --team 0 --episodes 5 --unstuck --command "bash $D/aa-random3.sh"
  label=$(echo $m | tr a-z A-Z)
  [ -f $OUT/s24-$name.json ] || (cd /work/main && nice -n 19 python -m training.evaluation.partner_check \
    --layouts $L --replace $label=$D/zoo/$name --out $OUT/s24-$name)
done
echo AA RANDOM3 DONE
