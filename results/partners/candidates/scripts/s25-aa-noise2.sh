#!/usr/bin/env bash
# Session 25: AA's study recipe with partner noise 0.3 (--partner-noise) for all three methods: MEP at seed 1,
# GAMMA at seeds 0 and 1, IBTS's two teachers (from the study's shared warm-up, alpha = 0.05) and their
# distillation; and MEP with noise 0.5 at seed 0. Each is checked in place of the shipped agent. Resumable.
set -euo pipefail
cd /work/s25-frozen
source /work/main/.venv/bin/activate
S=$HOME/.cache/ibts/runs/study
D=$HOME/.cache/ibts/runs/s25
L=asymmetric_advantages
OUT=/work/main/results/partners/candidates
G="--gamma-vae $S/gamma_vae/$L --gamma-pool-mix 0.5"
br() {  # name method seed flags...
  name=$1 m=$2 seed=$3; shift 3; run=$D/$name
  [ -f $run/done.json ] || nice -n 19 python -m training.algorithms.best_response --pool-run $S/mep_pool/$L --method $m \
    --run-dir $run --no-progress --threads 1 --total-env-steps 5000000 --pool-teams 5 --warmup-env-steps 2000000 \
    --seed $seed "$@"
  [ -f $D/zoo/$name/meta.json ] || nice -n 19 python -m training.algorithms.export --run $run --out $D/zoo/$name \
    --method $m --team 0 --episodes 5 --unstuck --command "bash $D/aa-noise2.sh"
}
teacher() {  # seat seed
  run=$D/aa-ibts-noise30/seat$1
  [ -f $run/done.json ] || nice -n 19 python -m training.algorithms.best_response --pool-run $S/ibts_pool/$L --method mep \
    --seat $1 --predictor $S/predictor/$L --init-from $S/teacher_warmup/$L --run-dir $run --no-progress --threads 1 \
    --total-env-steps 3000000 --seed $2 --pool-teams 5 --games-per-slot 8 --steer-alpha 0.05 --partner-noise 0.3
}
check() {  # label name dir
  [ -f $OUT/s25-$2.json ] || (cd /work/main && nice -n 19 python -m training.evaluation.partner_check \
    --layouts $L --replace $1=$3 --out $OUT/s25-$2)
}
br aa-mep-noise30-seed1 mep 1 --partner-noise 0.3 & br aa-gamma-noise30 gamma 0 $G --partner-noise 0.3 & wait
check MEP aa-mep-noise30-seed1 $D/zoo/aa-mep-noise30-seed1 & check GAMMA aa-gamma-noise30 $D/zoo/aa-gamma-noise30 & wait
teacher 0 201 & teacher 1 202 & wait
B=$D/aa-ibts-noise30/bundle
[ -f $B/meta.json ] || nice -n 19 python -m training.algorithms.distill --teacher $D/aa-ibts-noise30/seat0 \
  --teacher $D/aa-ibts-noise30/seat1 --out $B --command "bash $D/aa-noise2.sh" --threads 1 --unstuck
check IBTS aa-ibts-noise30 $B
br aa-gamma-noise30-seed1 gamma 1 $G --partner-noise 0.3 & br aa-mep-noise50 mep 0 --partner-noise 0.5 & wait
check GAMMA aa-gamma-noise30-seed1 $D/zoo/aa-gamma-noise30-seed1 & check MEP aa-mep-noise50 $D/zoo/aa-mep-noise50 & wait
echo AA NOISE2 DONE
