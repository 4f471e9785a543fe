#!/usr/bin/env bash
# Session 26: pipeline's new study recipe with the learner's own copies in a quarter of the slots too, for GAMMA and
# IBTS (MEP's was pl-combo-self.sh): GAMMA's best response, IBTS's two teachers (the study's shared warm-up), the
# distillation with --training-partners (which leaves the copies out), each checked. Runs from /work/s26d-frozen.
set -euo pipefail
cd /work/s26d-frozen
source /work/main/.venv/bin/activate
S=$HOME/.cache/ibts/runs/study
D=$HOME/.cache/ibts/runs/s26
L=pipeline
OUT=/work/main/results/partners/candidates
R="--partner-noise 0.3 --scripted-partners random --scripted-mix 0.5 --self-play-share 0.25"
gamma() {
  name=pl-gamma-random50-noise30-self25; run=$D/$name
  [ -f $run/done.json ] || nice -n 19 python -m training.algorithms.best_response --pool-run $S/mep_pool/$L --method gamma \
    --run-dir $run --no-progress --threads 1 --total-env-steps 5000000 --pool-teams 5 --warmup-env-steps 2000000 \
    --seed 0 --gamma-vae $S/gamma_vae/$L --gamma-pool-mix 0.5 $R
  [ -f $D/zoo/$name/meta.json ] || nice -n 19 python -m training.algorithms.export --run $run --out $D/zoo/$name \
    --method gamma --team 0 --episodes 5 --unstuck --command "bash $D/pl-self-all.sh"
  [ -f $OUT/s26-$name.json ] || (cd /work/main && nice -n 19 python -m training.evaluation.partner_check \
    --layouts $L --replace GAMMA=$D/zoo/$name --out $OUT/s26-$name)
}
teacher() {  # seat seed
  run=$D/pl-ibts-random50-noise30-self25/seat$1
  [ -f $run/done.json ] || nice -n 19 python -m training.algorithms.best_response --pool-run $S/ibts_pool/$L --method mep \
    --seat $1 --predictor $S/predictor/$L --init-from $S/teacher_warmup/$L --run-dir $run --no-progress --threads 1 \
    --total-env-steps 3000000 --seed $2 --pool-teams 5 --games-per-slot 8 --steer-alpha 0.05 $R --no-steer-with-strangers
}
gamma & teacher 0 201 & teacher 1 202 & wait
B=$D/pl-ibts-random50-noise30-self25/bundle
[ -f $B/meta.json ] || nice -n 19 python -m training.algorithms.distill --teacher $D/pl-ibts-random50-noise30-self25/seat0 \
  --teacher $D/pl-ibts-random50-noise30-self25/seat1 --out $B --command "bash $D/pl-self-all.sh" --threads 1 --unstuck \
  --training-partners
[ -f $OUT/s26-pl-ibts-random50-noise30-self25.json ] || (cd /work/main && nice -n 19 python -m training.evaluation.partner_check \
  --layouts $L --replace IBTS=$B --out $OUT/s26-pl-ibts-random50-noise30-self25)
echo PL SELF ALL DONE
