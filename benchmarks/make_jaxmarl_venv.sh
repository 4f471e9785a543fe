#!/usr/bin/env bash
# Create (or refresh) .venv-jaxmarl, the reference of the training benchmark: PyPI's jaxmarl 0.2.0 with
# jax on the CPU, and optax and distrax for its PureJaxRL-style IPPO (benchmarks/jaxmarl_ippo.py).
# It is a REFERENCE ONLY: the ibts package never imports it. Idempotent: once the venv imports
# jaxmarl 0.2.0, re-running is a no-op.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=.venv-jaxmarl
PY="${PYTHON:-python3}"

[ -x "$VENV/bin/python" ] || "$PY" -m venv "$VENV"

check() {
  "$VENV/bin/python" - <<'PY' 2>/dev/null
import importlib.metadata as md
import distrax, optax  # noqa: F401  (the IPPO reference's own needs)
from jaxmarl.environments.overcooked import Overcooked  # noqa: F401
assert md.version("jaxmarl") == "0.2.0"
PY
}

if ! check; then
  "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check jaxmarl==0.2.0 "jax[cpu]" optax distrax
  check
fi
echo "ok: $VENV (jax $("$VENV/bin/python" -c 'import jax; print(jax.__version__)'))"
