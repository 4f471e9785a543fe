#!/usr/bin/env bash
# Session 26: PL-3's MEP with partner noise 0.3 (a partner that strays drops items on other cells, so the learner
# meets hand-offs away from its pool's one convention), seat-agnostic as shipped and at the study's seat 2 only;
# the study's PL-3 MEP pool, seed 0, 3M env-steps. Waits for pl-combo.sh. Resumable.
set -euo pipefail
cd /work/s26-frozen
source /work/main/.venv/bin/activate
S=$HOME/.cache/ibts/runs/study
D=$HOME/.cache/ibts/runs/s26
L=pipeline_3
OUT=/work/main/results/partners/candidates
while pgrep -f "pl-combo.sh" >/dev/null; do sleep 30; done
br() {  # name flags...
  name=$1; shift; run=$D/$name
  [ -f $run/done.json ] || nice -n 19 python -m training.algorithms.best_response --pool-run $S/mep_pool/$L --method mep \
    --run-dir $run --no-progress --threads 1 --total-env-steps 3000000 --pool-teams 5 --seed 0 --partner-noise 0.3 "$@"
  [ -f $D/zoo/$name/meta.json ] || nice -n 19 python -m training.algorithms.export --run $run --out $D/zoo/$name \
    --method mep --team 0 --episodes 5 --unstuck --command "bash $D/pl3-noise.sh"
  [ -f $OUT/s26-$name.json ] || (cd /work/main && nice -n 19 python -m training.evaluation.partner_check \
    --layouts $L --replace MEP=$D/zoo/$name --out $OUT/s26-$name)
}
br pl3-mep-noise30
br pl3-mep-seat2-noise30 --seat 2
echo PL3 NOISE DONE
