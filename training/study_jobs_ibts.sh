#!/usr/bin/env bash
# IBTS for every layout and the PL-3 influence-shaping ablation (three readings), in two 1-thread lanes. Resumable:
# finished steps are skipped (done.json / predictor.json), interrupted ones continue from their checkpoints.
# FC's pool used the paper's classifier baseline; the others use the marginal one (docs/ibts.md); PL-3's pool
# earns its intrinsic rewards only once it cooks (--shaping-after-score 20).
cd "$(dirname "$0")/.."
I="nice -n 10 .venv/bin/python -m training.ibts"
lane1() {
  $I --layout forced_coordination > runs/log_ibts_forced_coordination.txt 2>&1
  for L in pipeline asymmetric_advantages; do
    $I --layout $L --influence-baseline marginal > runs/log_ibts_$L.txt 2>&1
  done
}
lane2() {
  [ -f runs/ablation_is/pipeline_3/done.json ] || nice -n 10 .venv/bin/python -m training.mappo study \
    --layout pipeline_3 --teams 5 --total-env-steps 3000000 --threads 1 --no-progress --influence-lambda 5 \
    --run-dir runs/ablation_is/pipeline_3 > runs/log_ablation_is_pl3.txt 2>&1
  [ -f runs/ablation_is/pipeline_3_marginal/done.json ] || nice -n 10 .venv/bin/python -m training.mappo study \
    --layout pipeline_3 --teams 5 --total-env-steps 3000000 --threads 1 --no-progress --influence-lambda 5 \
    --influence-baseline marginal --run-dir runs/ablation_is/pipeline_3_marginal > runs/log_ablation_is_pl3_marginal.txt 2>&1
  [ -f runs/ablation_is/pipeline_3_team/done.json ] || nice -n 10 .venv/bin/python -m training.mappo study \
    --layout pipeline_3 --teams 5 --total-env-steps 3000000 --threads 1 --no-progress --influence-lambda 5 \
    --reward-sharing team --run-dir runs/ablation_is/pipeline_3_team > runs/log_ablation_is_pl3_team.txt 2>&1
  [ -f runs/ablation_is/pipeline_3_marginal_gated/done.json ] || nice -n 10 .venv/bin/python -m training.mappo study \
    --layout pipeline_3 --teams 5 --total-env-steps 3000000 --threads 1 --no-progress --influence-lambda 5 \
    --influence-baseline marginal --shaping-after-score 20 --run-dir runs/ablation_is/pipeline_3_marginal_gated \
    > runs/log_ablation_is_pl3_gated.txt 2>&1
  $I --layout pipeline_3 --influence-baseline marginal --shaping-after-score 20 > runs/log_ibts_pipeline_3.txt 2>&1
  for L in forced_coordination_3 asymmetric_advantages_3; do
    $I --layout $L --influence-baseline marginal > runs/log_ibts_$L.txt 2>&1
  done
}
mkdir -p runs
lane1 & lane2 & wait
