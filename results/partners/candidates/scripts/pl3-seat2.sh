#!/usr/bin/env bash
# Session 21: PL-3's seat 2 (the study's), trained there only: GAMMA on the study's pools (as MEP's pl3-mep-seat2),
# then MEP with the greedy cook at the partner seats of half of the slots (scripted partners in training: the greedy
# and persona checks are then not held out). Resumable: rerun it.
set -euo pipefail
cd /work/s21-frozen
source /work/main/.venv/bin/activate
R=$HOME/.cache/ibts/runs
S=$R/study
C=$R/s21
L=pipeline_3
OUT=/work/main/results/partners/candidates
br() { nice -n 19 python -m training.algorithms.best_response --no-progress --threads 1 --pool-run $S/mep_pool/$L --pool-teams 5 --total-env-steps 3000000 --seat 2 "$@"; }
check() {  # label run method
  [ -f $C/zoo/$2/meta.json ] || nice -n 19 python -m training.algorithms.export --run $C/$2 --out $C/zoo/$2 --method $3 --team 0 --episodes 2 --command "bash $C/pl3-seat2.sh"
  [ -f $OUT/$2.json ] || python -m training.evaluation.partner_check --layouts $L --replace $1=$C/zoo/$2 --out $OUT/$2
}
[ -f $C/pl3-gamma-seat2/done.json ] || br --method gamma --gamma-vae $S/gamma_vae/$L --gamma-pool-mix 0.5 --run-dir $C/pl3-gamma-seat2
check GAMMA pl3-gamma-seat2 gamma
[ -f $C/pl3-mep-seat2-greedy/done.json ] || br --method mep --scripted-partners greedy --scripted-mix 0.5 --run-dir $C/pl3-mep-seat2-greedy
check MEP pl3-mep-seat2-greedy mep
echo PL3 SEAT2 DONE
