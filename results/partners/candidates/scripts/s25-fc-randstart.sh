#!/usr/bin/env bash
# Session 25 (left queued at the end): FC's study seat (1) with random starts 0.3 (items on the hand-off counters
# at the start, so that (2, 1) is sometimes taken), otherwise its study recipe; joined with the study's seat-0 run
# and checked in place of the shipped MEP. Waits for aa-combo-seed1.sh. Resumable.
set -euo pipefail
cd /work/s25-frozen
source /work/main/.venv/bin/activate
S=$HOME/.cache/ibts/runs/study
D=$HOME/.cache/ibts/runs/s25
L=forced_coordination
OUT=/work/main/results/partners/candidates
while pgrep -f "aa-combo-seed1.sh" >/dev/null; do sleep 30; done
run=$D/fc-mep-randstart/seat1
[ -f $run/done.json ] || nice -n 19 python -m training.algorithms.best_response --pool-run $S/mep_pool/$L --method mep \
  --run-dir $run --no-progress --threads 1 --total-env-steps 5000000 --pool-teams 5 --warmup-env-steps 2000000 \
  --warmup-partners self --random-starts 0.3
[ -f $D/zoo/fc-mep-randstart/meta.json ] || nice -n 19 python -m training.algorithms.export --seat-run $S/mep/$L/seat0 \
  --seat-run $run --out $D/zoo/fc-mep-randstart --method mep --team 0 --episodes 5 --unstuck --command "bash $D/fc-randstart.sh"
[ -f $OUT/s25-fc-mep-randstart.json ] || (cd /work/main && nice -n 19 python -m training.evaluation.partner_check \
  --layouts $L --replace MEP=$D/zoo/fc-mep-randstart --out $OUT/s25-fc-mep-randstart)
echo FC RANDSTART DONE
