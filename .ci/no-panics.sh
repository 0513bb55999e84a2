#!/usr/bin/env bash
# Fail when any flapscape run during the tests panicked (exit status 101):
# the binary writes one file per panic into $FLAPSCAPE_PANIC_DIR.
set -euo pipefail
dir="${1:?usage: no-panics.sh DIR}"
if [ -n "$(ls -A "$dir")" ]; then
    echo "flapscape panicked during the tests:" >&2
    cat "$dir"/* >&2
    exit 1
fi
echo "no flapscape run panicked"
