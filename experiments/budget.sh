#!/usr/bin/env bash
# Does budget alone close the gap? One method's best response on one fair.toml replicate, retrained at k times
# its env-steps on the same pool and seed, then evaluated as the fair sweep evaluates it (docs/partners.md).
#   bash experiments/budget.sh mep forced_coordination_3 1 3000000 2 4    # MEP, FC-3 seed 1, 2x and 4x of 3M
# The pool must be in $IBTS_RUNS_DIR/fair (run or unpack the fair sweep's node first). Runs go to
# $IBTS_RUNS_DIR/budget/<method>/<setting>/seed<k>/x<multiple>; each step resumes where it stopped.
set -euo pipefail
method=$1 setting=$2 seed=$3 base=$4
shift 4
runs=${IBTS_RUNS_DIR:-$HOME/.cache/ibts/runs}
python=${PYTHON:-.venv/bin/python}
case $method in
  mep | hsp) ;;
  *) echo "budget.sh: method $method: mep or hsp (a best response to a pool's final teams)" >&2; exit 2 ;;
esac
# the pool and the seed the fair sweep gives this method's best response (training.experiments.methods, docs/experiments.md)
read -r pool br_seed < <($python -c "from training.experiments.methods import METHODS, derived_seed
print(METHODS['$method'].pool, derived_seed($seed, '$method'))")
for multiple in "$@"; do
  run=$runs/budget/$method/$setting/seed$seed/x$multiple
  if [ ! -f "$run/done.json" ]; then
    $python -m training.algorithms.best_response --pool-run "$runs/fair/$pool/$setting/seed$seed" --method mep \
      --run-dir "$run" --no-progress --threads 1 --total-env-steps $((base * multiple)) --pool-teams 5 \
      --seed "$br_seed"
  fi
  if [ ! -f "$run/evaluation.json" ]; then
    $python -m training.evaluation.fair_eval --layout "$setting" --policy "$run" --method "$method" --team 0 \
      --pool-run "$runs/fair/sp/$setting/seed$seed" --heldout-team 3 --heldout-team 4 --partner greedy \
      --partner random --partner persona:agreeable --partner persona:extraverted --partner persona:neurotic \
      --out "$run/evaluation.json" --threads 1 --episodes 5 \
      --seed "$($python -c "from training.experiments.methods import derived_seed; print(derived_seed($seed, 'evaluate'))")"
  fi
done
