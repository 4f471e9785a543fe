#!/usr/bin/env bash
# IBTS with one warm-up shared by its teachers (docs/partners.md): a seat-agnostic learner plays uniformly random
# partners for WARMUP env-steps; every teacher starts from it (--init-from, its c_t inputs at zero) and trains
# against the IBTS pool with steering weight ALPHA (default 0.05; the paper's is 0.5) for the rest of the method's
# budget; then the distillation and the fair sweep's evaluation. The budget is the fair sweep's: WARMUP + one
# teacher per seat + 64,000 distillation env-steps per seat.
#   bash experiments/ibts_shared_warmup.sh pipeline 0 5000000 2000000 [ALPHA]
# The replicate's ibts_pool, predictor and sp nodes must be in $IBTS_RUNS_DIR/fair (run or unpack the fair sweep's
# nodes first). Runs go to $IBTS_RUNS_DIR/shared_warmup/<setting>/seed<k>: warmup<WARMUP>/, and
# budget<BUDGET>-alpha<ALPHA>/ with the teachers, the bundle and evaluation.json (runs of one warm-up share it);
# each step resumes where it stopped.
set -euo pipefail
setting=$1 seed=$2 budget=$3 warmup=$4 alpha=${5:-0.05}
runs=${IBTS_RUNS_DIR:-$HOME/.cache/ibts/runs}
python=${PYTHON:-.venv/bin/python}
fair=$runs/fair
base=$runs/shared_warmup/$setting/seed$seed
warm=$base/warmup$warmup
out=$base/budget$budget-alpha$alpha
seats=$($python -c "from overcooked.layouts import get_layout; print(get_layout('$setting').n_agents)")
read -r teacher_seed distill_seed eval_seed < <($python -c "from training.experiments.methods import derived_seed
print(derived_seed($seed, 'teacher'), derived_seed($seed, 'distill'), derived_seed($seed, 'evaluate'))")
per_teacher=$(( (budget - warmup - 64000 * seats) / seats ))
pool=$fair/ibts_pool/$setting/seed$seed
if [ ! -f "$warm/done.json" ]; then  # every env-step with random partners: the pool never plays
  $python -m training.algorithms.best_response --pool-run "$pool" --method mep --pool-teams 5 --run-dir "$warm" \
    --no-progress --threads 1 --total-env-steps "$warmup" --warmup-env-steps "$warmup" --seed "$teacher_seed"
fi
teachers=()
for seat in $(seq 0 $((seats - 1))); do
  run=$out/teacher/seat$seat
  teachers+=(--teacher "$run")
  if [ ! -f "$run/done.json" ]; then
    $python -m training.algorithms.best_response --pool-run "$pool" --method mep --seat "$seat" --predictor \
      "$fair/predictor/$setting/seed$seed" --run-dir "$run" --no-progress --threads 1 --total-env-steps \
      "$per_teacher" --pool-teams 5 --games-per-slot 8 --steer-alpha "$alpha" --init-from "$warm" \
      --seed $((teacher_seed + seat))
  fi
done
if [ ! -f "$out/bundle/meta.json" ]; then
  $python -m training.algorithms.distill "${teachers[@]}" --out "$out/bundle" --threads 1 --seed "$distill_seed" \
    --command "bash experiments/ibts_shared_warmup.sh $*"
fi
if [ ! -f "$out/evaluation.json" ]; then
  $python -m training.evaluation.fair_eval --layout "$setting" --policy "$out/bundle" --method ibts --team 0 \
    --pool-run "$fair/sp/$setting/seed$seed" --heldout-team 3 --heldout-team 4 --partner greedy --partner random \
    --partner persona:agreeable --partner persona:extraverted --partner persona:neurotic \
    --out "$out/evaluation.json" --threads 1 --episodes 5 --seed "$eval_seed"
fi
