#!/usr/bin/env bash
# Session 25: AA's study recipe with partner noise 0.3 and uniformly random partners in half of the slots together,
# for GAMMA (seed 0) and IBTS (both teachers with no steering reward beside the random partners, then the
# distillation); MEP's was aa-noise.sh's. Waits for aa-noise2.sh. Resumable.
set -euo pipefail
cd /work/s25-frozen
source /work/main/.venv/bin/activate
S=$HOME/.cache/ibts/runs/study
D=$HOME/.cache/ibts/runs/s25
L=asymmetric_advantages
OUT=/work/main/results/partners/candidates
while pgrep -f "aa-noise2.sh" >/dev/null; do sleep 30; done
R="--partner-noise 0.3 --scripted-partners random --scripted-mix 0.5"
gamma() {
  run=$D/aa-gamma-random50-noise30
  [ -f $run/done.json ] || nice -n 19 python -m training.algorithms.best_response --pool-run $S/mep_pool/$L --method gamma \
    --run-dir $run --no-progress --threads 1 --total-env-steps 5000000 --pool-teams 5 --warmup-env-steps 2000000 \
    --seed 0 --gamma-vae $S/gamma_vae/$L --gamma-pool-mix 0.5 $R
  [ -f $D/zoo/aa-gamma-random50-noise30/meta.json ] || nice -n 19 python -m training.algorithms.export --run $run \
    --out $D/zoo/aa-gamma-random50-noise30 --method gamma --team 0 --episodes 5 --unstuck --command "bash $D/aa-combo.sh"
}
teacher() {  # seat seed
  run=$D/aa-ibts-random50-noise30/seat$1
  [ -f $run/done.json ] || nice -n 19 python -m training.algorithms.best_response --pool-run $S/ibts_pool/$L --method mep \
    --seat $1 --predictor $S/predictor/$L --init-from $S/teacher_warmup/$L --run-dir $run --no-progress --threads 1 \
    --total-env-steps 3000000 --seed $2 --pool-teams 5 --games-per-slot 8 --steer-alpha 0.05 $R --no-steer-with-strangers
}
check() {  # label name dir
  [ -f $OUT/s25-$2.json ] || (cd /work/main && nice -n 19 python -m training.evaluation.partner_check \
    --layouts $L --replace $1=$3 --out $OUT/s25-$2)
}
teacher 0 201 & teacher 1 202 & wait
B=$D/aa-ibts-random50-noise30/bundle
[ -f $B/meta.json ] || nice -n 19 python -m training.algorithms.distill --teacher $D/aa-ibts-random50-noise30/seat0 \
  --teacher $D/aa-ibts-random50-noise30/seat1 --out $B --command "bash $D/aa-combo.sh" --threads 1 --unstuck
gamma & check IBTS aa-ibts-random50-noise30 $B & wait
check GAMMA aa-gamma-random50-noise30 $D/zoo/aa-gamma-random50-noise30
echo AA COMBO DONE
