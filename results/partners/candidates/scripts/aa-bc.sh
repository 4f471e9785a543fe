#!/usr/bin/env bash
# Session 22: AA's study recipe (random partners first for 2M of 5M env-steps) with the train split's behaviour-cloned
# humans (agents/zoo/asymmetric_advantages/bc) at the partner seat of half of the slots after the warm-up, for MEP
# and GAMMA; otherwise the study's AA nodes' flags. The human proxy (the test split's clone) stays held out. Each is
# checked in the shipped agent's place. Resumable: rerun it.
set -euo pipefail
cd /work/s22-frozen
source /work/main/.venv/bin/activate
R=$HOME/.cache/ibts/runs
S=$R/study
D=$R/s22
L=asymmetric_advantages
OUT=/work/main/results/partners/candidates
BC=/work/s22-frozen/agents/zoo/$L/bc
br() { nice -n 19 python -m training.algorithms.best_response --no-progress --threads 1 --pool-run $S/mep_pool/$L \
  --total-env-steps 5000000 --pool-teams 5 --warmup-env-steps 2000000 --mix-pool-run $BC --mix-pool-share 0.5 "$@"; }
[ -f $D/aa-mep-bc/done.json ] || br --method mep --run-dir $D/aa-mep-bc &
[ -f $D/aa-gamma-bc/done.json ] || br --method gamma --gamma-vae $S/gamma_vae/$L --gamma-pool-mix 0.5 --run-dir $D/aa-gamma-bc &
wait
for m in mep gamma; do
  M=$(echo $m | tr a-z A-Z)
  [ -f $D/zoo/aa-$m-bc/meta.json ] || nice -n 19 python -m training.algorithms.export --run $D/aa-$m-bc \
    --out $D/zoo/aa-$m-bc --method $m --team 0 --episodes 5 --command "bash $D/aa-bc.sh"
  [ -f $OUT/aa-$m-bc.json ] || python -m training.evaluation.partner_check --layouts $L \
    --replace $M=$D/zoo/aa-$m-bc --out $OUT/aa-$m-bc
done
echo AA BC DONE
