#!/usr/bin/env bash
# Session 26: AA's shipped IBTS teachers (the study's, random partners in half of the slots and noise 0.3) distilled
# again with `--training-partners` (named `--partners training` when this ran; the student's data from games with those partners too), checked in place of
# the shipped IBTS. Run from /work/main at the commit that adds the flag. Resumable.
set -euo pipefail
cd /work/main
source .venv/bin/activate
S=$HOME/.cache/ibts/runs/study
D=$HOME/.cache/ibts/runs/s26
L=asymmetric_advantages
OUT=/work/main/results/partners/candidates
B=$D/aa-ibts-distill-training/bundle
[ -f $B/meta.json ] || nice -n 19 python -m training.algorithms.distill --teacher $S/teacher/$L/seat0 \
  --teacher $S/teacher/$L/seat1 --out $B --command "bash $D/aa-distill-training.sh" --threads 1 --unstuck \
  --training-partners
[ -f $OUT/s26-aa-ibts-distill-training.json ] || nice -n 19 python -m training.evaluation.partner_check \
  --layouts $L --replace IBTS=$B --out $OUT/s26-aa-ibts-distill-training
echo AA DISTILL TRAINING DONE
