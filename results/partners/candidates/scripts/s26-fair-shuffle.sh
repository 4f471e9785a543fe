#!/usr/bin/env bash
# Session 26: fair.toml's mep-shuffle and gamma-shuffle on FC-3 at seed 0 (then seeds 1 and 2), evaluated by the fair
# sweep; waits for pl-ibts-combo.sh's teachers. Runs from /work/s26c-frozen. Resumable (the sweep's resume).
set -euo pipefail
cd /work/s26c-frozen
source /work/main/.venv/bin/activate
while pgrep -f "pl-ibts-random50-noise30/seat" >/dev/null; do sleep 30; done
for s in 0 1 2; do
  nice -n 19 python -m training.experiments.sweep experiments/fair.toml --only \
    evaluate/forced_coordination_3/seed$s/mep-shuffle evaluate/forced_coordination_3/seed$s/gamma-shuffle --cpus 2 --no-progress
done
echo FAIR SHUFFLE DONE
