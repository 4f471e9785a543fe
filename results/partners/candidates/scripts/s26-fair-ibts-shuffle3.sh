#!/usr/bin/env bash
# Session 26: fair.toml's ibts-shuffle (teachers shuffled, the student distilled under the shuffle) at FC-3 seeds 1
# and 2. Runs from /work/s26e-frozen. Resumable (the sweep's resume).
set -euo pipefail
cd /work/s26e-frozen
source /work/main/.venv/bin/activate
for s in 1 2; do
  nice -n 19 python -m training.experiments.sweep experiments/fair.toml --only \
    evaluate/forced_coordination_3/seed$s/ibts-shuffle --cpus 2 --no-progress
done
echo FAIR IBTS SHUFFLE3 DONE
