#!/usr/bin/env bash
# Session 24, after aa-random.sh: AA's study MEP recipe with uniformly random partners in half of the slots, and
# GAMMA's study recipe with them in a quarter (the study's GAMMA VAE trained again with its node's command).
set -euo pipefail
cd /work/s24b-frozen
source /work/main/.venv/bin/activate
S=$HOME/.cache/ibts/runs/study
D=$HOME/.cache/ibts/runs/s24
L=asymmetric_advantages
OUT=/work/main/results/partners/candidates
until [ -f $S/mep_pool/$L/done.json ]; do sleep 30; done
[ -f $S/gamma_vae/$L/result.json ] || nice -n 19 python -m training.algorithms.gamma --pool-run $S/mep_pool/$L \
  --out $S/gamma_vae/$L --threads 1
declare -A METHOD=([aa-mep-random50]=mep [aa-gamma-random25]=gamma [aa-gamma-base]=gamma)
declare -A FLAGS=([aa-mep-random50]="--scripted-partners random --scripted-mix 0.5"
                  [aa-gamma-random25]="--gamma-vae $S/gamma_vae/$L --gamma-pool-mix 0.5 --scripted-partners random --scripted-mix 0.25"
                  [aa-gamma-base]="--gamma-vae $S/gamma_vae/$L --gamma-pool-mix 0.5")
for name in aa-mep-random50 aa-gamma-random25 aa-gamma-base; do
  run=$D/$name; m=${METHOD[$name]}
  [ -f $run/done.json ] || nice -n 19 python -m training.algorithms.best_response --pool-run $S/mep_pool/$L --method $m \
    --run-dir $run --no-progress --threads 1 --total-env-steps 5000000 --pool-teams 5 --warmup-env-steps 2000000 ${FLAGS[$name]}
  [ -f $D/zoo/$name/meta.json ] || nice -n 19 python -m training.algorithms.export --run $run --out $D/zoo/$name \
    --method $m --team 0 --episodes 5 --unstuck --command "bash $D/aa-random2.sh"
  label=$(echo $m | tr a-z A-Z)
  [ -f $OUT/s24-$name.json ] || (cd /work/main && nice -n 19 python -m training.evaluation.partner_check \
    --layouts $L --replace $label=$D/zoo/$name --out $OUT/s24-$name)
done
echo AA RANDOM2 DONE
