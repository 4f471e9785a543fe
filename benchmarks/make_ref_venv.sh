#!/usr/bin/env bash
# Create (or refresh) the test-time reference venv .venv-ref with PyPI overcooked-ai 1.1.0.
# It is a REFERENCE ONLY: the ibts package never imports it. Idempotent: re-running is a no-op
# once the venv imports overcooked_ai_py.mdp.overcooked_mdp at version 1.1.0.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=.venv-ref
PY="${PYTHON:-python3}"   # needs Python 3.11 (numpy<2 has no wheels for newer Pythons)

[ -x "$VENV/bin/python" ] || "$PY" -m venv "$VENV"

check() {
  "$VENV/bin/python" - <<'PY' 2>/dev/null
import importlib.metadata as md
import overcooked_ai_py.mdp.overcooked_mdp  # noqa: F401  (the module the fixtures need)
assert md.version("overcooked-ai") == "1.1.0"
assert md.version("numpy").startswith("1.")
PY
}

if ! check; then
  "$VENV/bin/python" -m pip install --quiet overcooked-ai==1.1.0 "numpy<2" scipy
  check
fi
echo "ok: $VENV ($("$VENV/bin/python" -c 'import numpy; print("numpy", numpy.__version__)'))"
