#!/usr/bin/env bash
# Session 26: pipeline's combo (warm-up 2M, random partners in half of the slots, noise 0.3) with the learner's own
# copies in a quarter of the slots too, for MEP at seed 0: the combo alone collapses in self-play (201 -> 5) and with
# the held-out SP teams. Waits for pl3-shuffle.sh. Runs from /work/s26b-frozen. Resumable.
set -euo pipefail
cd /work/s26b-frozen
source /work/main/.venv/bin/activate
S=$HOME/.cache/ibts/runs/study
D=$HOME/.cache/ibts/runs/s26
L=pipeline
OUT=/work/main/results/partners/candidates
while pgrep -f "pl3-shuffle.sh" >/dev/null; do sleep 30; done
name=pl-mep-random50-noise30-self25; run=$D/$name
[ -f $run/done.json ] || nice -n 19 python -m training.algorithms.best_response --pool-run $S/mep_pool/$L --method mep \
  --run-dir $run --no-progress --threads 1 --total-env-steps 5000000 --pool-teams 5 --warmup-env-steps 2000000 \
  --seed 0 --partner-noise 0.3 --scripted-partners random --scripted-mix 0.5 --self-play-share 0.25
[ -f $D/zoo/$name/meta.json ] || nice -n 19 python -m training.algorithms.export --run $run --out $D/zoo/$name \
  --method mep --team 0 --episodes 5 --unstuck --command "bash $D/pl-combo-self.sh"
[ -f $OUT/s26-$name.json ] || (cd /work/main && nice -n 19 python -m training.evaluation.partner_check \
  --layouts $L --replace MEP=$D/zoo/$name --out $OUT/s26-$name)
echo PL COMBO SELF DONE
