#!/usr/bin/env bash
# Session 24: FC-3's MEP with HSP's teams in half of its best-response slots, as fair.toml's mep-hsp, but with the
# fifteen teams of all three replicates' HSP pools instead of its own replicate's five. Seeds and pools as fair.toml's
# mep-hsp (replicate k: MEP pool seed k, best-response seed 1000 k + 110); evaluated as its evaluate nodes, with
# today's greedy cook. mep-hsp itself is played again from its archived evaluate nodes for the baseline.
set -euo pipefail
cd /work/s24b-frozen
source /work/main/.venv/bin/activate
F=$HOME/.cache/ibts/runs/fair
D=$HOME/.cache/ibts/runs/s24/hsp15
A=/work/main/results/fair/runs
L=forced_coordination_3
mkdir -p $D
for k in 0 1 2; do
  h=$F/hsp_pool/$L/seed$k
  [ -f $h/result.json ] || { mkdir -p $h && tar xJf $A/hsp_pool/$L/seed$k.tar.xz -C $h; }
done
HSP=$F/hsp_pool/$L/seed0,$F/hsp_pool/$L/seed1,$F/hsp_pool/$L/seed2
for k in 0 1 2; do
  run=$D/run/mep-hsp15-seed$k
  [ -f $run/done.json ] || nice -n 19 python -m training.algorithms.best_response --pool-run $F/mep_pool/$L/seed$k \
    --method mep --mix-pool-run $HSP --run-dir $run --no-progress --threads 1 --total-env-steps 3000000 --pool-teams 5 \
    --mix-pool-share 0.5 --seed $((1000 * k + 110))
  [ -f $D/mep-hsp15-seed$k/evaluation.json ] || nice -n 5 python -m training.evaluation.fair_eval --layout $L \
    --policy $run --method mep --team 0 --pool-run $F/sp/$L/seed$k --heldout-team 3 --heldout-team 4 --partner greedy \
    --partner random --partner persona:agreeable --partner persona:extraverted --partner persona:neurotic \
    --out $D/mep-hsp15-seed$k/evaluation.json --threads 1 --episodes 5 --seed $((1000 * k + 900))
  src=$D/src/mep-hsp-seed$k; mkdir -p $src
  [ -f $src/evaluation.json ] || tar xJf $A/evaluate/$L/seed$k/mep-hsp.tar.xz -C $src
  [ -f $D/mep-hsp-seed$k/evaluation.json ] || nice -n 5 python -m training.evaluation.fair_eval --layout $L \
    --policy $src/policies/policy --method mep --partner sp-heldout-3=$src/policies/sp-heldout-3 \
    --partner sp-heldout-4=$src/policies/sp-heldout-4 --partner greedy --partner random --partner persona:agreeable \
    --partner persona:extraverted --partner persona:neurotic --episodes 5 --seed $((1000 * k + 900)) --out $D/mep-hsp-seed$k/evaluation.json
done
echo FC3 HSP15 DONE
