#!/usr/bin/env bash
# Session 26: pipeline's study recipe (the 2M random warm-up) plus AA's shipped additions after it (uniformly random
# partners in half of the slots, partner noise 0.3), MEP and GAMMA at seed 0, on the study's pipeline pools.
# Resumable: each step is skipped when its output exists.
set -euo pipefail
cd /work/s26-frozen
source /work/main/.venv/bin/activate
S=$HOME/.cache/ibts/runs/study
D=$HOME/.cache/ibts/runs/s26
L=pipeline
OUT=/work/main/results/partners/candidates
R="--partner-noise 0.3 --scripted-partners random --scripted-mix 0.5"
br() {  # name method flags...
  name=$1 m=$2; shift 2; run=$D/$name
  [ -f $run/done.json ] || nice -n 19 python -m training.algorithms.best_response --pool-run $S/mep_pool/$L --method $m \
    --run-dir $run --no-progress --threads 1 --total-env-steps 5000000 --pool-teams 5 --warmup-env-steps 2000000 \
    --seed 0 "$@" $R
  [ -f $D/zoo/$name/meta.json ] || nice -n 19 python -m training.algorithms.export --run $run --out $D/zoo/$name \
    --method $m --team 0 --episodes 5 --unstuck --command "bash $D/pl-combo.sh"
  label=$(echo $m | tr a-z A-Z)
  [ -f $OUT/s26-$name.json ] || (cd /work/main && nice -n 19 python -m training.evaluation.partner_check \
    --layouts $L --replace $label=$D/zoo/$name --out $OUT/s26-$name)
}
br pl-mep-random50-noise30 mep & br pl-gamma-random50-noise30 gamma --gamma-vae $S/gamma_vae/$L --gamma-pool-mix 0.5 & wait
echo PL COMBO DONE
