#!/usr/bin/env bash
# Session 26: pipeline's IBTS with AA's shipped additions (the study's shared warm-up and alpha 0.05, then random
# partners in half of the slots and partner noise 0.3, no steering reward beside the random partners), both teachers,
# then the distillation, checked in place of the shipped IBTS. The study's pipeline IBTS pool, predictor and
# warm-up. Resumable.
set -euo pipefail
cd /work/s26-frozen
source /work/main/.venv/bin/activate
S=$HOME/.cache/ibts/runs/study
D=$HOME/.cache/ibts/runs/s26
L=pipeline
OUT=/work/main/results/partners/candidates
R="--partner-noise 0.3 --scripted-partners random --scripted-mix 0.5"
teacher() {  # seat seed
  run=$D/pl-ibts-random50-noise30/seat$1
  [ -f $run/done.json ] || nice -n 19 python -m training.algorithms.best_response --pool-run $S/ibts_pool/$L --method mep \
    --seat $1 --predictor $S/predictor/$L --init-from $S/teacher_warmup/$L --run-dir $run --no-progress --threads 1 \
    --total-env-steps 3000000 --seed $2 --pool-teams 5 --games-per-slot 8 --steer-alpha 0.05 $R --no-steer-with-strangers
}
teacher 0 201 & teacher 1 202 & wait
B=$D/pl-ibts-random50-noise30/bundle
[ -f $B/meta.json ] || nice -n 19 python -m training.algorithms.distill --teacher $D/pl-ibts-random50-noise30/seat0 \
  --teacher $D/pl-ibts-random50-noise30/seat1 --out $B --command "bash $D/pl-ibts-combo.sh" --threads 1 --unstuck
[ -f $OUT/s26-pl-ibts-random50-noise30.json ] || (cd /work/main && nice -n 19 python -m training.evaluation.partner_check \
  --layouts $L --replace IBTS=$B --out $OUT/s26-pl-ibts-random50-noise30)
echo PL IBTS COMBO DONE
