#!/usr/bin/env bash
# Remaining 2-agent jobs, two 1-thread jobs at a time; each waits for what it needs (done.json).
cd "$(dirname "$0")/.."  # resumable: finished runs are skipped by their done.json, others resume
M="nice -n 10 .venv/bin/python -m training.mappo study --teams 5 --total-env-steps 5000000 --threads 1 --no-progress"
B="nice -n 10 .venv/bin/python -m training.best_response --total-env-steps 5000000 --threads 1 --no-progress"
w() { echo "while [ ! -f runs/$1/done.json ]; do sleep 15; done;"; }
printf '%s\n' \
  "$(w sp/asymmetric_advantages) $M --layout forced_coordination --mep-lambda 0.01 --seed 100 --run-dir runs/mep_pool/forced_coordination > runs/log_mep_fc.txt 2>&1" \
  "$(w sp/pipeline) $M --layout asymmetric_advantages --mep-lambda 0.01 --seed 100 --run-dir runs/mep_pool/asymmetric_advantages > runs/log_mep_aa.txt 2>&1" \
  "$B --pool-run runs/sp/forced_coordination --method fcp --run-dir runs/fcp/forced_coordination > runs/log_fcp_fc.txt 2>&1" \
  "$M --layout pipeline --mep-lambda 0.01 --seed 100 --run-dir runs/mep_pool/pipeline > runs/log_mep_pl.txt 2>&1" \
  "$B --pool-run runs/sp/asymmetric_advantages --method fcp --run-dir runs/fcp/asymmetric_advantages > runs/log_fcp_aa.txt 2>&1" \
  "$B --pool-run runs/sp/pipeline --method fcp --run-dir runs/fcp/pipeline > runs/log_fcp_pl.txt 2>&1" \
  "$(w mep_pool/forced_coordination) $B --pool-run runs/mep_pool/forced_coordination --method mep --pool-teams 5 --run-dir runs/mep/forced_coordination > runs/log_mepbr_fc.txt 2>&1" \
  "$(w mep_pool/asymmetric_advantages) $B --pool-run runs/mep_pool/asymmetric_advantages --method mep --pool-teams 5 --run-dir runs/mep/asymmetric_advantages > runs/log_mepbr_aa.txt 2>&1" \
  "$(w mep_pool/pipeline) $B --pool-run runs/mep_pool/pipeline --method mep --pool-teams 5 --run-dir runs/mep/pipeline > runs/log_mepbr_pl.txt 2>&1" \
  | xargs -P 2 -I{} bash -c "{}"
echo all-done > runs/jobs_done.txt
