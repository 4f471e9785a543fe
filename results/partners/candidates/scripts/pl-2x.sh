#!/usr/bin/env bash
# Session 22: the study's pipeline recipe (random partners first, IBTS's teachers from the study's shared 2M warm-up
# with alpha = 0.05) at twice its best-response budget: MEP and GAMMA 10M env-steps (2M of them the warm-up) instead
# of 5M, IBTS's teachers 8M each after the warm-up instead of 3M (so 10M per learner, as MEP and GAMMA). The same
# pools, VAE, predictor, warm-up and seeds as the study's pipeline nodes. Two lanes (LANE=a: MEP, then teacher seat 0,
# then the distillation and the checks; LANE=b: GAMMA, then teacher seat 1). Resumable: rerun it.
set -euo pipefail
cd /work/s22-frozen
source /work/main/.venv/bin/activate
R=$HOME/.cache/ibts/runs
S=$R/study
D=$R/s22
L=pipeline
OUT=/work/main/results/partners/candidates
br() { nice -n 19 python -m training.algorithms.best_response --no-progress --threads 1 "$@"; }
teacher() {
  br --pool-run $S/ibts_pool/$L --method mep --seat $1 --predictor $S/predictor/$L --init-from $S/teacher_warmup/$L \
    --run-dir $D/pl2x-ibts-teacher/seat$1 --total-env-steps 8000000 --seed $((201 + $1)) --pool-teams 5 \
    --games-per-slot 8 --steer-alpha 0.05
}
if [ "${LANE:-a}" = a ]; then
  [ -f $D/pl2x-mep/done.json ] || br --pool-run $S/mep_pool/$L --method mep --run-dir $D/pl2x-mep \
    --total-env-steps 10000000 --pool-teams 5 --warmup-env-steps 2000000
  [ -f $D/pl2x-ibts-teacher/seat0/done.json ] || teacher 0
  until [ -f $D/pl2x-ibts-teacher/seat1/done.json ] && [ -f $D/pl2x-gamma/done.json ]; do sleep 30; done
  for m in mep gamma; do
    [ -f $D/zoo/pl2x-$m/meta.json ] || nice -n 19 python -m training.algorithms.export --run $D/pl2x-$m \
      --out $D/zoo/pl2x-$m --method $m --team 0 --episodes 5 --command "bash $D/pl-2x.sh"
  done
  [ -f $D/zoo/pl2x-ibts/meta.json ] || nice -n 19 python -m training.algorithms.distill \
    --teacher $D/pl2x-ibts-teacher/seat0 --teacher $D/pl2x-ibts-teacher/seat1 --out $D/zoo/pl2x-ibts \
    --command "bash $D/pl-2x.sh" --threads 1
  for m in mep gamma ibts; do
    M=$(echo $m | tr a-z A-Z)
    [ -f $OUT/pl2x-$m.json ] || python -m training.evaluation.partner_check --layouts $L \
      --replace $M=$D/zoo/pl2x-$m --out $OUT/pl2x-$m
  done
  echo PL 2X DONE
else
  [ -f $D/pl2x-gamma/done.json ] || br --pool-run $S/mep_pool/$L --method gamma --gamma-vae $S/gamma_vae/$L \
    --run-dir $D/pl2x-gamma --total-env-steps 10000000 --pool-teams 5 --gamma-pool-mix 0.5 --warmup-env-steps 2000000
  [ -f $D/pl2x-ibts-teacher/seat1/done.json ] || teacher 1
  echo PL 2X LANE B DONE
fi
