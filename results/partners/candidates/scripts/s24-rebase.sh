#!/usr/bin/env bash
# Session 24: the fair FC-3 MEP and GAMMA evaluations of seeds 1 and 2 played again with today's greedy cook and
# personas (session 23 fixed the greedy cook), from the policies their archived evaluate nodes kept.
set -euo pipefail
cd /work/main
source .venv/bin/activate
B=$HOME/.cache/ibts/runs/s24/rebase
for s in 1 2; do for m in mep gamma; do
  d=$B/src/seed$s/$m; mkdir -p $d
  [ -f $d/evaluation.json ] || tar xJf results/fair/runs/evaluate/forced_coordination_3/seed$s/$m.tar.xz -C $d
  [ -f $B/$m-seed$s/evaluation.json ] || nice -n 5 python -m training.evaluation.fair_eval --layout forced_coordination_3 \
    --policy $d/policies/policy --method $m --partner sp-heldout-3=$d/policies/sp-heldout-3 \
    --partner sp-heldout-4=$d/policies/sp-heldout-4 --partner greedy --partner random --partner persona:agreeable \
    --partner persona:extraverted --partner persona:neurotic --episodes 5 --seed $((1000 * s + 900)) --out $B/$m-seed$s/evaluation.json
done; done
echo REBASE DONE
