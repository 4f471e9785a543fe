#!/usr/bin/env bash
# Session 26: pl-ibts-combo.sh's teachers, then the distillation with --training-partners (as AA ships; from
# /work/main, which has the flag), checked in place of the shipped IBTS. Resumable.
set -euo pipefail
cd /work/main
source .venv/bin/activate
D=$HOME/.cache/ibts/runs/s26
L=pipeline
OUT=/work/main/results/partners/candidates
while pgrep -f "pl-ibts-random50-noise30/seat" >/dev/null; do sleep 30; done
[ -f $D/pl-ibts-random50-noise30/seat0/done.json ] && [ -f $D/pl-ibts-random50-noise30/seat1/done.json ]
B=$D/pl-ibts-random50-noise30/bundle
[ -f $B/meta.json ] || nice -n 19 python -m training.algorithms.distill --teacher $D/pl-ibts-random50-noise30/seat0 \
  --teacher $D/pl-ibts-random50-noise30/seat1 --out $B --command "bash $D/pl-ibts-combo.sh" --threads 1 --unstuck \
  --training-partners
[ -f $OUT/s26-pl-ibts-random50-noise30.json ] || nice -n 19 python -m training.evaluation.partner_check \
  --layouts $L --replace IBTS=$B --out $OUT/s26-pl-ibts-random50-noise30
echo PL IBTS COMBO DONE
