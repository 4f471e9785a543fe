#!/usr/bin/env bash
# Session 26: fair.toml's ibts-shuffle at FC-3 seed 0 distilled again with --training-shuffle (the first distillation,
# without it, moved to s26/ibts-shuffle-seed0-before) and evaluated; after fair-queue.sh. Runs from /work/s26e-frozen.
set -euo pipefail
cd /work/s26e-frozen
source /work/main/.venv/bin/activate
while pgrep -f "fair-queue.sh" >/dev/null; do sleep 30; done
nice -n 19 python -m training.experiments.sweep experiments/fair.toml --only evaluate/forced_coordination_3/seed0/ibts-shuffle \
  --cpus 2 --no-progress
echo FAIR IBTS SHUFFLE2 DONE
