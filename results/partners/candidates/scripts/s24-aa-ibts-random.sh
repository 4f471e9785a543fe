#!/usr/bin/env bash
# Session 24 (left running at the end): AA's study IBTS recipe (the shared warm-up, alpha = 0.05) with uniformly
# random partners in half of each teacher's slots and no steering reward there (the predictor never saw them), then
# the distillation, the export with the unstuck rule and the partner check; then the study's own IBTS chain on AA
# (the baseline, and a reproduction check of the shipped bundle). Resumable: every step skips what exists.
set -euo pipefail
cd /work/s24b-frozen
source /work/main/.venv/bin/activate
S=$HOME/.cache/ibts/runs/study
D=$HOME/.cache/ibts/runs/s24
L=asymmetric_advantages
OUT=/work/main/results/partners/candidates
teacher() {  # seat, seed
  run=$D/aa-ibts-random50/seat$1
  [ -f $run/done.json ] || nice -n 19 python -m training.algorithms.best_response --pool-run $S/ibts_pool/$L --method mep \
    --seat $1 --predictor $S/predictor/$L --init-from $S/teacher_warmup/$L --run-dir $run --no-progress --threads 1 \
    --total-env-steps 3000000 --seed $2 --pool-teams 5 --games-per-slot 8 --steer-alpha 0.05 \
    --scripted-partners random --scripted-mix 0.5 --no-steer-with-strangers
}
teacher 0 201 & teacher 1 202 & wait
B=$D/aa-ibts-random50/bundle
[ -f $B/meta.json ] || nice -n 19 python -m training.algorithms.distill --teacher $D/aa-ibts-random50/seat0 \
  --teacher $D/aa-ibts-random50/seat1 --out $B --command "bash $D/aa-ibts-random.sh" --threads 1 --unstuck
[ -f $OUT/s24-aa-ibts-random50.json ] || (cd /work/main && nice -n 19 python -m training.evaluation.partner_check \
  --layouts $L --replace IBTS=$B --out $OUT/s24-aa-ibts-random50)
nice -n 19 python -m training.experiments.sweep experiments/study.toml --only distill/$L --cpus 2 --no-progress
[ -f $OUT/s24-aa-ibts-base.json ] || (cd /work/main && nice -n 19 python -m training.evaluation.partner_check \
  --layouts $L --replace IBTS=$S/distill/$L/bundle --out $OUT/s24-aa-ibts-base)
echo AA IBTS RANDOM DONE
