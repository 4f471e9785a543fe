#!/usr/bin/env bash
# Session 25: GAMMA's AA study recipe with uniformly random partners in half of the slots, best-response seeds 0 and 1
# (MEP's random half met greedy and the personas at the study's seat at both seeds in session 24). Waits for
# s24/aa-ibts-random.sh (the base IBTS chain) to finish. Resumable.
set -euo pipefail
cd /work/s24b-frozen
source /work/main/.venv/bin/activate
S=$HOME/.cache/ibts/runs/study
D=$HOME/.cache/ibts/runs/s25
L=asymmetric_advantages
OUT=/work/main/results/partners/candidates
while pgrep -f "aa-ibts-random.sh" >/dev/null; do sleep 30; done
G="--gamma-vae $S/gamma_vae/$L --gamma-pool-mix 0.5 --scripted-partners random --scripted-mix 0.5"
one() {  # name seed
  run=$D/$1
  [ -f $run/done.json ] || nice -n 19 python -m training.algorithms.best_response --pool-run $S/mep_pool/$L --method gamma \
    --run-dir $run --no-progress --threads 1 --total-env-steps 5000000 --pool-teams 5 --warmup-env-steps 2000000 \
    --seed $2 $G
  [ -f $D/zoo/$1/meta.json ] || nice -n 19 python -m training.algorithms.export --run $run --out $D/zoo/$1 \
    --method gamma --team 0 --episodes 5 --unstuck --command "bash $D/aa-gamma50.sh"
}
one aa-gamma-random50 0 & one aa-gamma-random50-seed1 1 & wait
for n in aa-gamma-random50 aa-gamma-random50-seed1; do
  [ -f $OUT/s25-$n.json ] || (cd /work/main && nice -n 19 python -m training.evaluation.partner_check \
    --layouts $L --replace GAMMA=$D/zoo/$n --out $OUT/s25-$n)
done
echo AA GAMMA50 DONE
