#!/usr/bin/env bash
# Create benches/peers/.venv with pinned numpy, jax (CPU) and numba for
# peers.py and numba_peer.py.
# Idempotent: does nothing when the venv already has the pinned versions.
# `setup.sh adaptive`: also python-adaptive (for adaptive_map_a.py, the
# Learner2D peer of BENCHMARKS.md section 8; numpy alone suffices there).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="$here/.venv"
PY="${PYTHON:-python3}"
# Versions checked with `pip index versions` on 2026-12-12 (Python 3.11).
NUMPY_VERSION=2.4.6
JAX_VERSION=0.10.2
# numba checked with `pip install` on 2026-12-20 (with numpy 2.4.6).
NUMBA_VERSION=0.68.1
ADAPTIVE_VERSION=1.5.2
if [[ "${1:-}" == "adaptive" ]]; then
    [[ -x "$venv/bin/python" ]] || "$PY" -m venv "$venv"
    "$venv/bin/python" -m pip install --quiet "numpy==$NUMPY_VERSION" "adaptive==$ADAPTIVE_VERSION"
    "$venv/bin/python" -c 'import numpy, adaptive; print("setup.sh: numpy", numpy.__version__, "adaptive", adaptive.__version__)'
    exit 0
fi
if [[ -x "$venv/bin/python" ]] && "$venv/bin/python" - <<PYEOF 2>/dev/null
import numpy, jax, numba, sys
sys.exit(0 if (numpy.__version__ == "$NUMPY_VERSION" and jax.__version__ == "$JAX_VERSION"
               and numba.__version__ == "$NUMBA_VERSION") else 1)
PYEOF
then
    echo "setup.sh: $venv already has numpy $NUMPY_VERSION, jax $JAX_VERSION, numba $NUMBA_VERSION"
    exit 0
fi
"$PY" -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --upgrade pip
"$venv/bin/python" -m pip install --quiet "numpy==$NUMPY_VERSION" "jax==$JAX_VERSION" "jaxlib==$JAX_VERSION" \
    "numba==$NUMBA_VERSION"
"$venv/bin/python" -c 'import numpy, jax, numba; print("setup.sh: numpy", numpy.__version__, "jax", jax.__version__, jax.devices(), "numba", numba.__version__)'
