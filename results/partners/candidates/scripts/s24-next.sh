#!/usr/bin/env bash
# Session 24, after fc3-randstart.sh: IBTS's randstart variant on FC-3 (three seeds); after the study's pipeline
# IBTS chain, the study's PL-3 MEP pool and best response (the baseline for PL-3's candidates). One sweep per
# experiment at a time (the sweep's lock).
set -euo pipefail
cd /work/s24-frozen
source /work/main/.venv/bin/activate
S=$HOME/.cache/ibts/runs/s24
(until grep -q "STUDY PL IBTS DONE" $S/study-pl-ibts.log; do sleep 30; done
 nice -n 19 python -m training.experiments.sweep experiments/study.toml --only mep/pipeline_3 --cpus 1 --no-progress \
   > $S/study-pl3.log 2>&1; echo STUDY PL3 DONE >> $S/study-pl3.log) &
until grep -q "FC3 RANDSTART DONE" $S/fc3-randstart.log; do sleep 30; done
nice -n 19 python -m training.experiments.sweep experiments/fair.toml --only evaluate/forced_coordination_3/seed0/ibts-randstart \
  evaluate/forced_coordination_3/seed1/ibts-randstart evaluate/forced_coordination_3/seed2/ibts-randstart --cpus 1 --no-progress
wait
echo NEXT DONE
