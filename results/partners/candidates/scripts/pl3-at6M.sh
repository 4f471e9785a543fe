#!/usr/bin/env bash
# Session 21: PL-3's 12M-per-team MEP pool as it stood at 6.0M env-steps per team (update 470: its checkpoint copied
# to mep_pool-pl3-12M-at6M), and MEP best responses on it at the study's budget (3M): the paper's recipe
# (seat-agnostic) and seat 2 only. Checked in the shipped MEP's place, and with the SP held-out teams.
set -euo pipefail
cd /work/s21-frozen
source /work/main/.venv/bin/activate
R=$HOME/.cache/ibts/runs
C=$R/s21
L=pipeline_3
P=$C/mep_pool-pl3-12M-at6M
OUT=/work/main/results/partners/candidates
br() { nice -n 19 python -m training.algorithms.best_response --no-progress --threads 1 --pool-run $P --method mep --pool-teams 5 --total-env-steps 3000000 "$@"; }
[ -f $C/pl3-mep-6M/done.json ] || br --run-dir $C/pl3-mep-6M &
[ -f $C/pl3-mep-6M-seat2/done.json ] || br --seat 2 --run-dir $C/pl3-mep-6M-seat2 &
wait
for v in pl3-mep-6M pl3-mep-6M-seat2; do
  [ -f $C/zoo/$v/meta.json ] || nice -n 19 python -m training.algorithms.export --run $C/$v --out $C/zoo/$v --method mep --team 0 --episodes 2 --command "bash $C/pl3-at6M.sh"
  [ -f $OUT/$v.json ] || python -m training.evaluation.partner_check --layouts $L --replace MEP=$C/zoo/$v --out $OUT/$v
done
O=$OUT/pl3-6M-sp-heldout.md
if [ ! -f $O ]; then
  for p in sp-heldout-3 sp-heldout-4; do
    echo "<!-- made by: python -m training.evaluation.diagnose --layout $L --partner agents/zoo/$L/$p --episodes 4 --methods mep --policy 6M=\$IBTS_RUNS_DIR/s21/zoo/pl3-mep-6M 6M-seat2=\$IBTS_RUNS_DIR/s21/zoo/pl3-mep-6M-seat2 -->"
    echo
    nice python -m training.evaluation.diagnose --layout $L --partner agents/zoo/$L/$p --episodes 4 --methods mep --policy 6M=$C/zoo/pl3-mep-6M 6M-seat2=$C/zoo/pl3-mep-6M-seat2
    echo
  done > $O.tmp
  mv $O.tmp $O
fi
echo PL3 AT6M DONE
