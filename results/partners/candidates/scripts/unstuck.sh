#!/usr/bin/env bash
# Session 23: the study's shipped partners with the unstuck rule on (meta.json "unstuck": true; weights as shipped),
# checked in the shipped ones' place, one layout at a time.
set -euo pipefail
cd /work/main
source .venv/bin/activate
Z=$HOME/.cache/ibts/runs/s23/unstuck-zoo
OUT=/work/main/results/partners/candidates
for L in forced_coordination pipeline asymmetric_advantages forced_coordination_3 pipeline_3 asymmetric_advantages_3; do
  for m in mep gamma ibts; do
    [ -d $Z/$L/$m ] || { mkdir -p $Z/$L && cp -r agents/zoo/$L/$m $Z/$L/$m && python - "$Z/$L/$m/meta.json" <<'PY'
import json, sys
meta = json.load(open(sys.argv[1])); meta["unstuck"] = True; open(sys.argv[1], "w").write(json.dumps(meta, indent=2) + "\n")
PY
    }
  done
  [ -f $OUT/unstuck-$L.json ] || nice -n 5 python -m training.evaluation.partner_check --layouts $L \
    --replace MEP=$Z/$L/mep GAMMA=$Z/$L/gamma IBTS=$Z/$L/ibts --out $OUT/unstuck-$L
done
echo UNSTUCK DONE
