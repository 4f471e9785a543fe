#!/usr/bin/env bash
# Session 26: session 25's FC chain finished (IBTS's teachers and distillation by the study sweep, resumed), then the
# same teachers distilled again with `--partners training`, each checked in place of the shipped IBTS. Resumable.
set -euo pipefail
cd /work/s26-frozen
source /work/main/.venv/bin/activate
S=$HOME/.cache/ibts/runs/study
D=$HOME/.cache/ibts/runs/s26
L=forced_coordination
OUT=/work/main/results/partners/candidates
nice -n 19 python -m training.experiments.sweep experiments/study.toml --only distill/$L --cpus 2 --no-progress
cd /work/main
[ -f $OUT/s26-fc-ibts-base.json ] || nice -n 19 python -m training.evaluation.partner_check \
  --layouts $L --replace IBTS=$S/distill/$L/bundle --out $OUT/s26-fc-ibts-base
B=$D/fc-ibts-distill-training/bundle
[ -f $B/meta.json ] || nice -n 19 python -m training.algorithms.distill --teacher $S/teacher/$L/seat0 \
  --teacher $S/teacher/$L/seat1 --out $B --command "bash $D/fc-chain.sh" --threads 1 --unstuck --training-partners
[ -f $OUT/s26-fc-ibts-distill-training.json ] || nice -n 19 python -m training.evaluation.partner_check \
  --layouts $L --replace IBTS=$B --out $OUT/s26-fc-ibts-distill-training
echo FC CHAIN DONE
