#!/usr/bin/env bash
# Session 26: after the running fair sweep (ibts-shuffle, FC-3 seed 0): the study's new pipeline recipe at the fair
# budget (mep-, gamma-, ibts-warmup-noisy, seed 0: the only pipeline replicate whose pools are archived), then
# ibts-shuffle at FC-3 seeds 1 and 2. Runs from /work/s26d-frozen. Resumable (the sweep's resume).
set -euo pipefail
cd /work/s26d-frozen
source /work/main/.venv/bin/activate
while pgrep -f "sweep experiments/fair.toml" >/dev/null; do sleep 30; done
nice -n 19 python -m training.experiments.sweep experiments/fair.toml --only evaluate/pipeline/seed0/mep-warmup-noisy \
  evaluate/pipeline/seed0/gamma-warmup-noisy evaluate/pipeline/seed0/ibts-warmup-noisy --cpus 2 --no-progress
for s in; do  # seeds 1 and 2 left for a later session (compute)
  nice -n 19 python -m training.experiments.sweep experiments/fair.toml --only \
    evaluate/forced_coordination_3/seed$s/ibts-shuffle --cpus 2 --no-progress
done
echo FAIR QUEUE DONE
