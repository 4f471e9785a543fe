#!/usr/bin/env bash
# 3-agent self-play and MEP populations, then MEP best responses. Two 1-thread jobs at a time.
cd "$(dirname "$0")/.."  # resumable: finished runs are skipped by their done.json, others resume
M="nice -n 10 .venv/bin/python -m training.mappo study --teams 5 --total-env-steps 3000000 --threads 1 --no-progress"
B="nice -n 10 .venv/bin/python -m training.best_response --total-env-steps 3000000 --threads 1 --no-progress"
printf '%s\n' \
  "$M --layout forced_coordination_3 --run-dir runs/sp/forced_coordination_3 > runs/log_sp_fc3.txt 2>&1" \
  "$M --layout pipeline_3 --run-dir runs/sp/pipeline_3 > runs/log_sp_pl3.txt 2>&1" \
  "$M --layout asymmetric_advantages_3 --run-dir runs/sp/asymmetric_advantages_3 > runs/log_sp_aa3.txt 2>&1" \
  "$M --layout forced_coordination_3 --mep-lambda 0.01 --seed 100 --run-dir runs/mep_pool/forced_coordination_3 > runs/log_mep_fc3.txt 2>&1" \
  "$M --layout pipeline_3 --mep-lambda 0.01 --seed 100 --run-dir runs/mep_pool/pipeline_3 > runs/log_mep_pl3.txt 2>&1" \
  "$M --layout asymmetric_advantages_3 --mep-lambda 0.01 --seed 100 --run-dir runs/mep_pool/asymmetric_advantages_3 > runs/log_mep_aa3.txt 2>&1" \
  | xargs -P 2 -I{} bash -c "{}"
for layout in forced_coordination_3 pipeline_3 asymmetric_advantages_3; do
  echo "$B --pool-run runs/mep_pool/$layout --method mep --pool-teams 5 --run-dir runs/mep/$layout > runs/log_mepbr_$layout.txt 2>&1"
done | xargs -P 2 -I{} bash -c "{}"
