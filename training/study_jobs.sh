#!/usr/bin/env bash
# Phase 1: self-play and MEP populations; phase 2: best responses. Two 1-thread jobs at a time.
cd /work/main
while pgrep -f "run-dir runs/sp/forced_coordination " > /dev/null; do sleep 15; done
M="nice -n 10 .venv/bin/python -m training.mappo study --teams 5 --total-env-steps 5000000 --threads 1 --no-progress"
B="nice -n 10 .venv/bin/python -m training.best_response --total-env-steps 5000000 --threads 1 --no-progress"
printf '%s\n' \
  "$M --layout asymmetric_advantages --run-dir runs/sp/asymmetric_advantages > runs/log_sp_aa.txt 2>&1" \
  "$M --layout pipeline --run-dir runs/sp/pipeline > runs/log_sp_pl.txt 2>&1" \
  "$M --layout forced_coordination --mep-lambda 0.01 --seed 100 --run-dir runs/mep_pool/forced_coordination > runs/log_mep_fc.txt 2>&1" \
  "$M --layout asymmetric_advantages --mep-lambda 0.01 --seed 100 --run-dir runs/mep_pool/asymmetric_advantages > runs/log_mep_aa.txt 2>&1" \
  "$M --layout pipeline --mep-lambda 0.01 --seed 100 --run-dir runs/mep_pool/pipeline > runs/log_mep_pl.txt 2>&1" \
  | xargs -P 2 -I{} bash -c "{}"
printf '%s\n' \
  "$B --pool-run runs/sp/forced_coordination --method fcp --run-dir runs/fcp/forced_coordination > runs/log_fcp_fc.txt 2>&1" \
  "$B --pool-run runs/mep_pool/forced_coordination --method mep --pool-teams 5 --run-dir runs/mep/forced_coordination > runs/log_mepbr_fc.txt 2>&1" \
  "$B --pool-run runs/sp/asymmetric_advantages --method fcp --run-dir runs/fcp/asymmetric_advantages > runs/log_fcp_aa.txt 2>&1" \
  "$B --pool-run runs/mep_pool/asymmetric_advantages --method mep --pool-teams 5 --run-dir runs/mep/asymmetric_advantages > runs/log_mepbr_aa.txt 2>&1" \
  "$B --pool-run runs/sp/pipeline --method fcp --run-dir runs/fcp/pipeline > runs/log_fcp_pl.txt 2>&1" \
  "$B --pool-run runs/mep_pool/pipeline --method mep --pool-teams 5 --run-dir runs/mep/pipeline > runs/log_mepbr_pl.txt 2>&1" \
  | xargs -P 2 -I{} bash -c "{}"
echo all-done > runs/jobs_done.txt
