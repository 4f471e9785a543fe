#!/usr/bin/env bash
# Session 26: fair.toml's ibts-shuffle on FC-3 (its three teachers with the counter shuffle, then the distillation),
# seeds 0-2, after fair-shuffle.sh. Runs from /work/s26c-frozen. Resumable (the sweep's resume).
set -euo pipefail
cd /work/s26c-frozen
source /work/main/.venv/bin/activate
while pgrep -f "fair-shuffle.sh" >/dev/null; do sleep 30; done
for s in 0 1 2; do
  nice -n 19 python -m training.experiments.sweep experiments/fair.toml --only \
    evaluate/forced_coordination_3/seed$s/ibts-shuffle --cpus 2 --no-progress
done
echo FAIR IBTS SHUFFLE DONE
