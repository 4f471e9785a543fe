#!/usr/bin/env bash
# Session 24: fair FC-3 seed 0's MEP and GAMMA (not archived) trained again with their fair.toml commands, then
# evaluated with today's greedy cook and personas, as rebase.sh does for seeds 1 and 2.
set -euo pipefail
cd /work/s24-frozen
source /work/main/.venv/bin/activate
F=$HOME/.cache/ibts/runs/fair
B=$HOME/.cache/ibts/runs/s24/rebase
L=forced_coordination_3
[ -f $B/run/mep-seed0/done.json ] || nice -n 19 python -m training.algorithms.best_response --pool-run $F/mep_pool/$L/seed0 \
  --method mep --run-dir $B/run/mep-seed0 --no-progress --threads 1 --total-env-steps 3000000 --pool-teams 5 --seed 110
[ -f $B/run/gamma-seed0/done.json ] || nice -n 19 python -m training.algorithms.best_response --pool-run $F/mep_pool/$L/seed0 \
  --method gamma --gamma-vae $F/gamma_vae/$L/seed0 --run-dir $B/run/gamma-seed0 --no-progress --threads 1 \
  --total-env-steps 3000000 --pool-teams 5 --gamma-pool-mix 0.5 --seed 130
for m in mep gamma; do
  [ -f $B/$m-seed0/evaluation.json ] || nice -n 5 python -m training.evaluation.fair_eval --layout $L --policy $B/run/$m-seed0 \
    --method $m --team 0 --pool-run $F/sp/$L/seed0 --heldout-team 3 --heldout-team 4 --partner greedy --partner random \
    --partner persona:agreeable --partner persona:extraverted --partner persona:neurotic --out $B/$m-seed0/evaluation.json \
    --threads 1 --episodes 5 --seed 900
done
echo REBASE0 DONE
