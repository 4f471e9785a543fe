#!/usr/bin/env bash
# Session 22: as pl3-hsp.sh for GAMMA: PL-3's seat 2 only, HSP's PL-3 teams (12M) in half of the slots, on the study's
# PL-3 MEP pool and VAE (otherwise the study's gamma node's flags), checked in the shipped GAMMA's place. Resumable.
set -euo pipefail
cd /work/s22-frozen
source /work/main/.venv/bin/activate
R=$HOME/.cache/ibts/runs
S=$R/study
C=$R/s21
D=$R/s22
L=pipeline_3
OUT=/work/main/results/partners/candidates
H=$C/hsp_pool-pl3-12M
until grep -q "PL3 HSP DONE" $D/pl3-hsp.log 2>/dev/null; do sleep 30; done
[ -f $D/pl3-gamma-seat2-hsp/done.json ] || nice -n 19 python -m training.algorithms.best_response --no-progress --threads 1 \
  --pool-run $S/mep_pool/$L --method gamma --gamma-vae $S/gamma_vae/$L --gamma-pool-mix 0.5 --pool-teams 5 \
  --total-env-steps 3000000 --seat 2 --mix-pool-run $H --mix-pool-share 0.5 --mix-pool-teams 5 --run-dir $D/pl3-gamma-seat2-hsp
[ -f $D/zoo/pl3-gamma-seat2-hsp/meta.json ] || nice -n 19 python -m training.algorithms.export --run $D/pl3-gamma-seat2-hsp \
  --out $D/zoo/pl3-gamma-seat2-hsp --method gamma --team 0 --episodes 2 --command "bash $D/pl3-hsp-gamma.sh"
[ -f $OUT/pl3-gamma-seat2-hsp.json ] || python -m training.evaluation.partner_check --layouts $L \
  --replace GAMMA=$D/zoo/pl3-gamma-seat2-hsp --out $OUT/pl3-gamma-seat2-hsp
echo PL3 HSP GAMMA DONE
