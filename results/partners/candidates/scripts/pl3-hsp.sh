#!/usr/bin/env bash
# Session 22: PL-3's seat 2 (the study's) trained there only, with HSP's PL-3 teams (12M env-steps per team, hand-off
# cells among the hidden-utility events) in half of the slots, as FC's seat 0 recipe; on the study's 3M MEP pool and on
# the 12M MEP pool of session 21. Each checked in the shipped MEP's place. Resumable: rerun it.
set -euo pipefail
cd /work/s21-frozen
source /work/main/.venv/bin/activate
R=$HOME/.cache/ibts/runs
S=$R/study
C=$R/s21
D=$R/s22
L=pipeline_3
OUT=/work/main/results/partners/candidates
H=$C/hsp_pool-pl3-12M
until [ -f $H/done.json ]; do sleep 30; done
br() { nice -n 19 python -m training.algorithms.best_response --no-progress --threads 1 --method mep --pool-teams 5 \
  --total-env-steps 3000000 --seat 2 --mix-pool-run $H --mix-pool-share 0.5 --mix-pool-teams 5 "$@"; }
[ -f $D/pl3-mep-seat2-hsp/done.json ] || br --pool-run $S/mep_pool/$L --run-dir $D/pl3-mep-seat2-hsp &
[ -f $D/pl3-mep12M-seat2-hsp/done.json ] || br --pool-run $C/mep_pool-pl3-12M --run-dir $D/pl3-mep12M-seat2-hsp &
wait
for v in pl3-mep-seat2-hsp pl3-mep12M-seat2-hsp; do
  [ -f $D/zoo/$v/meta.json ] || nice -n 19 python -m training.algorithms.export --run $D/$v --out $D/zoo/$v --method mep --team 0 --episodes 2 --command "bash $D/pl3-hsp.sh"
  [ -f $OUT/$v.json ] || python -m training.evaluation.partner_check --layouts $L --replace MEP=$D/zoo/$v --out $OUT/$v
done
echo PL3 HSP DONE
