#!/usr/bin/env bash
# Session 25: the rest of FC's study chain trained again (GAMMA's VAE and per-seat best responses; IBTS's pool,
# predictor, per-seat teachers and distillation), for a base to set partner-noise candidates beside. Waits for
# fc-noise.sh. Resumable (the sweep's resume).
set -euo pipefail
cd /work/s25-frozen
source /work/main/.venv/bin/activate
L=forced_coordination
while pgrep -f "fc-noise.sh" >/dev/null; do sleep 30; done
nice -n 19 python -m training.experiments.sweep experiments/study.toml --only gamma/$L/seat0 gamma/$L/seat1 distill/$L \
  --cpus 2 --no-progress
echo FC CHAIN DONE
