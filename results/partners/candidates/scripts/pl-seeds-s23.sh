#!/usr/bin/env bash
# Session 23: the study's pipeline recipe for MEP and GAMMA at best-response seeds 0, 1 and 2, on the study's own pools
# (rebuilt by the sweep, experiments/study.toml). Each seed is scored twice:
#   * validation: partners no check uses (random, the study's held-out SP teams 3 and 4, FCP, HSP; training.evaluation.fair_eval,
#     5 games a partner and seat, seed 0);
#   * the partner check (greedy, personas) in the shipped agent's place.
# The question: does the validation score rank the seeds as the check does? Resumable: every step skips what exists.
set -euo pipefail
cd /work/s24b-frozen
source /work/main/.venv/bin/activate
R=$HOME/.cache/ibts/runs
S=$R/study
D=$R/s23
L=pipeline
Z=/work/main/agents/zoo/$L
OUT=/work/main/results/partners/candidates
wait_for() { until [ -f "$1" ]; do sleep 60; done; }
wait_for $S/mep_pool/$L/done.json
for s in 1 2; do
  [ -f $D/pl-mep-seed$s/done.json ] || nice -n 19 python -m training.algorithms.best_response --no-progress --threads 1 \
    --pool-run $S/mep_pool/$L --method mep --run-dir $D/pl-mep-seed$s --total-env-steps 5000000 --pool-teams 5 \
    --warmup-env-steps 2000000 --seed $s
done
wait_for $S/gamma_vae/$L/result.json
for s in 1 2; do
  [ -f $D/pl-gamma-seed$s/done.json ] || nice -n 19 python -m training.algorithms.best_response --no-progress --threads 1 \
    --pool-run $S/mep_pool/$L --method gamma --gamma-vae $S/gamma_vae/$L --run-dir $D/pl-gamma-seed$s \
    --total-env-steps 5000000 --pool-teams 5 --gamma-pool-mix 0.5 --warmup-env-steps 2000000 --seed $s
done
wait_for $S/mep/$L/done.json
wait_for $S/gamma/$L/done.json
for m in mep gamma; do
  for s in 0 1 2; do
    run=$D/pl-$m-seed$s; [ $s = 0 ] && run=$S/$m/$L
    [ -f $D/zoo/pl-$m-seed$s/meta.json ] || nice -n 19 python -m training.algorithms.export --run $run \
      --out $D/zoo/pl-$m-seed$s --method $m --team 0 --episodes 5 --unstuck --command "bash $D/pl-seeds.sh"
    [ -f $OUT/pl23-$m-seed$s-validation.json ] || nice -n 19 python -m training.evaluation.fair_eval --layout $L \
      --policy $run --method $m --partner random --partner sp-heldout-3=$Z/sp-heldout-3 --partner sp-heldout-4=$Z/sp-heldout-4 \
      --partner fcp=$Z/fcp --partner hsp=$Z/hsp --episodes 5 --out $D/eval/pl-$m-seed$s/evaluation.json \
      && cp $D/eval/pl-$m-seed$s/evaluation.json $OUT/pl23-$m-seed$s-validation.json
    label=$(echo $m | tr a-z A-Z)
    [ -f $OUT/pl23-$m-seed$s.json ] || (cd /work/main && nice -n 19 python -m training.evaluation.partner_check --layouts $L \
      --replace $label=$D/zoo/pl-$m-seed$s --out $OUT/pl23-$m-seed$s)
  done
done
echo PL SEEDS DONE
