#!/usr/bin/env bash
# Session 25: FC's study MEP recipe trained again (its MEP and HSP pools, then one best response per seat, by the
# study sweep), beside the same per-seat recipe with partner noise 0.3; both checked in place of the shipped MEP.
# FC's study seat (1) misses the personas' goal (0.84): beside the extraverted persona it waits at the onion
# dispenser with an onion while its one hand-off cell is full. Waits for aa-noise2.sh. Resumable.
set -euo pipefail
cd /work/s25-frozen
source /work/main/.venv/bin/activate
S=$HOME/.cache/ibts/runs/study
D=$HOME/.cache/ibts/runs/s25
L=forced_coordination
OUT=/work/main/results/partners/candidates
# (waited for aa-combo.sh)
nice -n 19 python -m training.experiments.sweep experiments/study.toml --only mep/$L/seat0 mep/$L/seat1 --cpus 2 --no-progress
seat() {  # seat flags...
  s=$1; shift; run=$D/fc-mep-noise30/seat$s
  [ -f $run/done.json ] || nice -n 19 python -m training.algorithms.best_response --pool-run $S/mep_pool/$L --method mep \
    --run-dir $run --no-progress --threads 1 --total-env-steps 5000000 --pool-teams 5 --partner-noise 0.3 "$@"
}
seat 0 --seat 0 --mix-pool-run $S/hsp_pool/$L --mix-pool-share 0.5 & seat 1 --warmup-env-steps 2000000 --warmup-partners self & wait
export_pair() {  # name seat0-run seat1-run
  [ -f $D/zoo/$1/meta.json ] || nice -n 19 python -m training.algorithms.export --seat-run $2 --seat-run $3 \
    --out $D/zoo/$1 --method mep --team 0 --episodes 5 --unstuck --command "bash $D/fc-noise.sh"
}
export_pair fc-mep-base $S/mep/$L/seat0 $S/mep/$L/seat1
export_pair fc-mep-noise30 $D/fc-mep-noise30/seat0 $D/fc-mep-noise30/seat1
for n in fc-mep-base fc-mep-noise30; do
  [ -f $OUT/s25-$n.json ] || (cd /work/main && nice -n 19 python -m training.evaluation.partner_check \
    --layouts $L --replace MEP=$D/zoo/$n --out $OUT/s25-$n)
done
echo FC NOISE DONE
