#!/usr/bin/env bash
# Session 26 (left running at the end): FC-3's study chain trained here (MEP pool and best response, GAMMA's VAE and
# best response, IBTS's pool, predictor, teachers and distillation; experiments/study.toml as it stands), the base
# for the counter shuffle on FC-3. Runs from /work/s26f-frozen. Resumable (the sweep's resume).
set -euo pipefail
cd /work/s26f-frozen
source /work/main/.venv/bin/activate
L=forced_coordination_3
nice -n 19 python -m training.experiments.sweep experiments/study.toml --only mep/$L gamma/$L distill/$L --cpus 2 \
  --no-progress
echo FC3 CHAIN DONE
