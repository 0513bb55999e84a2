#!/usr/bin/env bash
# A Python environment for tests/python (xarray reading the Zarr store and
# the NetCDF export): target/pyenv, made once, reused while it imports.
#   .ci/python.sh          make or refresh the venv, print its python
#   .ci/python.sh test     also build the binary and run pytest on tests/python
set -euo pipefail
cd "$(dirname "$0")/.."

VENV=${FLAPSCAPE_PYENV:-target/pyenv}
PY=$VENV/bin/python
REQS=(numpy "zarr>=3.1" "xarray>=2025.1" scipy pytest)

if ! "$PY" -c "import numpy, zarr, xarray, scipy, pytest; assert int(zarr.__version__.split('.')[0]) >= 3" 2>/dev/null; then
    echo "python.sh: making $VENV (${REQS[*]})" >&2
    python3 -m venv "$VENV"
    "$PY" -m pip install --quiet --disable-pip-version-check "${REQS[@]}"
fi

if [[ ${1:-} == test ]]; then
    cargo build --release --quiet
    # -p no:cacheprovider: no .pytest_cache in the source tree.
    FLAPSCAPE_BIN=${FLAPSCAPE_BIN:-$PWD/target/release/flapscape} \
        "$PY" -m pytest -p no:cacheprovider -q tests/python
else
    echo "$PY"
fi
