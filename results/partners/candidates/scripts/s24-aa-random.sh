#!/usr/bin/env bash
# Session 24: AA's study seat waits beside the human proxy for a partner who never comes. Candidate: the study's
# AA MEP recipe (random partners for 2M of 5M) with uniformly random partners in a quarter of the slots for the
# whole run (--scripted-partners random --scripted-mix 0.25), so that doing the whole chain alone keeps paying.
# Random partners are in no column of the partner check. The study's MEP pool is trained again with its node's
# command, and the study's own best response beside the candidate is the baseline.
set -euo pipefail
cd /work/s24b-frozen
source /work/main/.venv/bin/activate
S=$HOME/.cache/ibts/runs/study
D=$HOME/.cache/ibts/runs/s24
L=asymmetric_advantages
OUT=/work/main/results/partners/candidates
[ -f $S/mep_pool/$L/done.json ] || nice -n 19 python -m training.algorithms.mappo study --layout $L \
  --run-dir $S/mep_pool/$L --no-progress --threads 1 --total-env-steps 5000000 --seed 100 --teams 5 --mep-lambda 0.01
declare -A FLAGS=([aa-mep-base]="" [aa-mep-random25]="--scripted-partners random --scripted-mix 0.25")
for name in aa-mep-random25 aa-mep-base; do
  run=$D/$name
  [ -f $run/done.json ] || nice -n 19 python -m training.algorithms.best_response --pool-run $S/mep_pool/$L --method mep \
    --run-dir $run --no-progress --threads 1 --total-env-steps 5000000 --pool-teams 5 --warmup-env-steps 2000000 ${FLAGS[$name]}
  [ -f $D/zoo/$name/meta.json ] || nice -n 19 python -m training.algorithms.export --run $run --out $D/zoo/$name \
    --method mep --team 0 --episodes 5 --unstuck --command "bash $D/aa-random.sh"
  [ -f $OUT/s24-$name.json ] || (cd /work/main && nice -n 19 python -m training.evaluation.partner_check \
    --layouts $L --replace MEP=$D/zoo/$name --out $OUT/s24-$name)
done
echo AA RANDOM DONE
