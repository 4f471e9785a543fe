#!/usr/bin/env bash
# PL-3's MEP and GAMMA rebuilt on a MEP pool whose diversity bonus starts only once each team cooks
# (--shaping-after-score 20, as PL-3's IBTS pool; docs/ibts.md). One 1-thread lane; resumable.
cd "$(dirname "$0")/.."
set -e
P=runs/mep_pool_gated/pipeline_3
POOL="python -m training.mappo study --layout pipeline_3 --teams 5 --total-env-steps 3000000 --threads 1 --mep-lambda 0.01 --seed 100 --shaping-after-score 20 --run-dir $P"
MEP="python -m training.best_response --pool-run $P --method mep --pool-teams 5 --total-env-steps 3000000 --threads 1 --run-dir runs/mep_gated/pipeline_3"
VAE="python -m training.gamma --pool-run $P --out runs/gamma_vae_gated/pipeline_3 --threads 1"
GAMMA="python -m training.best_response --pool-run $P --method gamma --gamma-vae runs/gamma_vae_gated/pipeline_3 --gamma-pool-mix 0.5 --pool-teams 5 --total-env-steps 3000000 --threads 1 --run-dir runs/gamma_gated/pipeline_3"
N="nice -n 10 .venv/bin/"
mkdir -p runs
[ -f $P/done.json ] || $N$POOL --no-progress > runs/log_mep_pool_gated_pl3.txt 2>&1
[ -f runs/mep_gated/pipeline_3/done.json ] || $N$MEP --no-progress > runs/log_mep_gated_pl3.txt 2>&1
[ -f runs/gamma_vae_gated/pipeline_3/vae.json ] || $N$VAE > runs/log_gamma_vae_gated_pl3.txt 2>&1
[ -f runs/gamma_gated/pipeline_3/done.json ] || $N$GAMMA --no-progress > runs/log_gamma_gated_pl3.txt 2>&1
${N}python -m training.export --run runs/mep_gated/pipeline_3 --out agents/zoo/pipeline_3/mep --method mep \
  --command "$MEP  (pool: $POOL)"
${N}python -m training.export --run runs/gamma_gated/pipeline_3 --out agents/zoo/pipeline_3/gamma --method gamma \
  --command "$VAE && $GAMMA  (pool: $POOL)"
