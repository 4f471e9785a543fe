#!/usr/bin/env bash
# Session 24: fair.toml's *-randstart variants on FC-3, three seeds each (MEP and GAMMA first), from a frozen worktree.
set -euo pipefail
cd /work/s24-frozen
source /work/main/.venv/bin/activate
nodes=()
for m in mep gamma; do for s in 0 1 2; do nodes+=("evaluate/forced_coordination_3/seed$s/$m-randstart"); done; done
nice -n 19 python -m training.experiments.sweep experiments/fair.toml --only "${nodes[@]}" --cpus 2 --no-progress
echo FC3 RANDSTART DONE
