#!/usr/bin/env bash
# Session 25: MEP's AA study recipe with every partner's action uniformly random with probability 0.3 a step
# (--partner-noise), alone and with random partners in half of the slots; seed 0. Waits for aa-gamma50.sh. Resumable.
set -euo pipefail
cd /work/s25-frozen
source /work/main/.venv/bin/activate
S=$HOME/.cache/ibts/runs/study
D=$HOME/.cache/ibts/runs/s25
L=asymmetric_advantages
OUT=/work/main/results/partners/candidates
while pgrep -f "aa-gamma50.sh" >/dev/null; do sleep 30; done
one() {  # name flags...
  name=$1; shift; run=$D/$name
  [ -f $run/done.json ] || nice -n 19 python -m training.algorithms.best_response --pool-run $S/mep_pool/$L --method mep \
    --run-dir $run --no-progress --threads 1 --total-env-steps 5000000 --pool-teams 5 --warmup-env-steps 2000000 "$@"
  [ -f $D/zoo/$name/meta.json ] || nice -n 19 python -m training.algorithms.export --run $run --out $D/zoo/$name \
    --method mep --team 0 --episodes 5 --unstuck --command "bash $D/aa-noise.sh"
}
one aa-mep-noise30 --partner-noise 0.3 & one aa-mep-random50-noise30 --partner-noise 0.3 --scripted-partners random --scripted-mix 0.5 & wait
for n in aa-mep-noise30 aa-mep-random50-noise30; do
  [ -f $OUT/s25-$n.json ] || (cd /work/main && nice -n 19 python -m training.evaluation.partner_check \
    --layouts $L --replace MEP=$D/zoo/$n --out $OUT/s25-$n)
done
echo AA NOISE DONE
