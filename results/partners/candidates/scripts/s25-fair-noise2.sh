#!/usr/bin/env bash
# Session 25: fair.toml's gamma-noise and ibts-noise on FC-3, seeds 0-2 (after fc-noise.sh). Resumable.
set -euo pipefail
cd /work/s25-frozen
source /work/main/.venv/bin/activate
while pgrep -f "fc-noise.sh" >/dev/null; do sleep 30; done
nice -n 19 python -m training.experiments.sweep experiments/fair.toml --cpus 1 --no-progress --only \
  evaluate/forced_coordination_3/seed{0,1,2}/gamma-noise evaluate/forced_coordination_3/seed{0,1,2}/ibts-noise
echo FAIR NOISE2 DONE
