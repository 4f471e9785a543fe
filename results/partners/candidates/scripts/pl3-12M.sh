#!/usr/bin/env bash
# Session 21: PL-3's MEP pool at 4x its study budget (12M env-steps per team, otherwise the study's mep_pool node),
# then MEP best responses on it at the study's budget (3M): the paper's recipe (seat-agnostic) and seat 2 only.
# Each is checked in the shipped MEP's place, and with the SP held-out teams. Resumable: rerun it.
set -euo pipefail
cd /work/s21-frozen
source /work/main/.venv/bin/activate
R=$HOME/.cache/ibts/runs
S=$R/study
C=$R/s21
L=pipeline_3
OUT=/work/main/results/partners/candidates
until [ -f $C/mep_pool-pl3-12M/done.json ]; do sleep 30; done
br() { nice -n 19 python -m training.algorithms.best_response --no-progress --threads 1 --pool-run $C/mep_pool-pl3-12M --method mep --pool-teams 5 --total-env-steps 3000000 "$@"; }
[ -f $C/pl3-mep-12M/done.json ] || br --run-dir $C/pl3-mep-12M &
[ -f $C/pl3-mep-12M-seat2/done.json ] || br --seat 2 --run-dir $C/pl3-mep-12M-seat2 &
wait
for v in pl3-mep-12M pl3-mep-12M-seat2; do
  [ -f $C/zoo/$v/meta.json ] || nice -n 19 python -m training.algorithms.export --run $C/$v --out $C/zoo/$v --method mep --team 0 --episodes 2 --command "bash $C/pl3-12M.sh"
  [ -f $OUT/$v.json ] || python -m training.evaluation.partner_check --layouts $L --replace MEP=$C/zoo/$v --out $OUT/$v
done
O=$OUT/pl3-12M-sp-heldout.md
if [ ! -f $O ]; then
  for p in sp-heldout-3 sp-heldout-4; do
    echo "<!-- made by: python -m training.evaluation.diagnose --layout $L --partner agents/zoo/$L/$p --episodes 4 --methods mep --policy 12M=\$IBTS_RUNS_DIR/s21/zoo/pl3-mep-12M 12M-seat2=\$IBTS_RUNS_DIR/s21/zoo/pl3-mep-12M-seat2 -->"
    echo
    nice python -m training.evaluation.diagnose --layout $L --partner agents/zoo/$L/$p --episodes 4 --methods mep --policy 12M=$C/zoo/pl3-mep-12M 12M-seat2=$C/zoo/pl3-mep-12M-seat2
    echo
  done > $O.tmp
  mv $O.tmp $O
fi
echo PL3 12M DONE
