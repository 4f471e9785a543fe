#!/usr/bin/env bash
# Session 25 (left queued at the end): MEP and GAMMA on AA with the shipped AA recipe but partner noise 0.5
# (noise 0.5 alone gave MEP's seat 0 529 beside the proxy); seed 0. Waits for fair-noise2.sh. Resumable.
set -euo pipefail
cd /work/s25-frozen
source /work/main/.venv/bin/activate
S=$HOME/.cache/ibts/runs/study
D=$HOME/.cache/ibts/runs/s25
L=asymmetric_advantages
OUT=/work/main/results/partners/candidates
while pgrep -f "fair-noise2.sh" >/dev/null; do sleep 30; done
R="--partner-noise 0.5 --scripted-partners random --scripted-mix 0.5"
br() {  # name method flags...
  name=$1 m=$2; shift 2; run=$D/$name
  [ -f $run/done.json ] || nice -n 19 python -m training.algorithms.best_response --pool-run $S/mep_pool/$L --method $m \
    --run-dir $run --no-progress --threads 1 --total-env-steps 5000000 --pool-teams 5 --warmup-env-steps 2000000 \
    --seed 0 "$@" $R
  [ -f $D/zoo/$name/meta.json ] || nice -n 19 python -m training.algorithms.export --run $run --out $D/zoo/$name \
    --method $m --team 0 --episodes 5 --unstuck --command "bash $D/aa-noise50.sh"
  label=$(echo $m | tr a-z A-Z)
  [ -f $OUT/s25-$name.json ] || (cd /work/main && nice -n 19 python -m training.evaluation.partner_check \
    --layouts $L --replace $label=$D/zoo/$name --out $OUT/s25-$name)
}
br aa-mep-random50-noise50 mep & br aa-gamma-random50-noise50 gamma --gamma-vae $S/gamma_vae/$L --gamma-pool-mix 0.5 & wait
echo AA NOISE50 DONE
