#!/usr/bin/env bash
# Session 22: aa-bc.sh for IBTS: the study's AA teachers (from the study's shared 2M warm-up, alpha = 0.05, 3M each)
# with the train split's bc model at the partner seat of half of the slots and no steering reward there (the
# predictor knows the pool's teams only, as FC's seat-0 teacher), then the distillation; checked in IBTS's place.
set -euo pipefail
cd /work/s22-frozen
source /work/main/.venv/bin/activate
R=$HOME/.cache/ibts/runs
S=$R/study
D=$R/s22
L=asymmetric_advantages
OUT=/work/main/results/partners/candidates
BC=/work/s22-frozen/agents/zoo/$L/bc
for seat in 0 1; do
  [ -f $D/aa-ibts-bc-teacher/seat$seat/done.json ] || nice -n 19 python -m training.algorithms.best_response --no-progress \
    --threads 1 --pool-run $S/ibts_pool/$L --method mep --seat $seat --predictor $S/predictor/$L \
    --init-from $S/teacher_warmup/$L --run-dir $D/aa-ibts-bc-teacher/seat$seat --total-env-steps 3000000 \
    --seed $((201 + seat)) --pool-teams 5 --games-per-slot 8 --steer-alpha 0.05 --mix-pool-run $BC --mix-pool-share 0.5 \
    --no-steer-with-strangers &
done
wait
[ -f $D/zoo/aa-ibts-bc/meta.json ] || nice -n 19 python -m training.algorithms.distill --teacher $D/aa-ibts-bc-teacher/seat0 \
  --teacher $D/aa-ibts-bc-teacher/seat1 --out $D/zoo/aa-ibts-bc --command "bash $D/aa-ibts-bc.sh" --threads 1
[ -f $OUT/aa-ibts-bc.json ] || python -m training.evaluation.partner_check --layouts $L --replace IBTS=$D/zoo/aa-ibts-bc \
  --out $OUT/aa-ibts-bc
echo AA IBTS BC DONE
