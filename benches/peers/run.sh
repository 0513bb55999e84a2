#!/usr/bin/env bash
# The one command: flapscape against the peers (numpy, JAX, numba).
#
#   1. builds flapscape (release) and the peer_reference example;
#   2. creates benches/peers/.venv (setup.sh) if needed;
#   3. checks a few peer results, and flapscape's f32 paths (CPU, GPU), against
#      the CPU f64 reference (`flapscape simulate --json`, or the library
#      through examples/peer_reference.rs) and fails unless every one agrees
#      within its tolerance;
#   4. times numpy and JAX (float32) and flapscape (`flapscape bench --json`:
#      GPU, CPU f32x8, f32, f64; while `bench` is not implemented, the same
#      backends through examples/peer_reference.rs) and prints
#      simulation-steps/s and ratios;
#   5. times the numba peer (numba_peer.py) on a stop-hinge sweep against
#      `flapscape bench` at each SIMD level, side by side (numba_ratio.md).
#
# Environment (all optional):
#   PEERS_N="4096 16384 65536"   batch sizes timed
#   PEERS_CYCLES="1 1"           transient and averaged cycles of the timed runs
#                                (steps/s does not depend on them; the check
#                                uses the defaults 12 + 4)
#   PEERS_NUMPY_MAX_N=65536      largest batch numpy is timed at
#   NUMBA_N=65536                simulations of the numba stop-hinge sweep
#                                (12 cycles x 256 steps; 0 skips it)
#   BENCH_ARGS=""                extra arguments for `flapscape bench --json`
# Results land in benches/peers/results/ (not tracked).
set -euo pipefail
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"  # quiets Mesa's Wayland probe
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
out="$here/results"
mkdir -p "$out"
N_LIST="${PEERS_N:-4096 16384 65536}"
read -r TRANSIENT AVERAGE <<<"${PEERS_CYCLES:-1 1}"
NUMPY_MAX_N="${PEERS_NUMPY_MAX_N:-65536}"
STEPS=256

echo "== build (release)"
(cd "$root" && cargo build --release --quiet --bin flapscape --example peer_reference)
fs="$root/target/release/flapscape"
pref="$root/target/release/examples/peer_reference"

echo "== python environment"
"$here/setup.sh"
py="$here/.venv/bin/python"

echo "== agreement check (steps 256, transient 12, average 4)"
cases="$out/cases.json"
cat >"$cases" <<'EOF'
{"steps": 256, "transient": 12, "average": 4, "cases": [
 {"freq_hz": 120, "kappa": 0.5,  "hinge": "linear", "k0": 1.5},
 {"freq_hz": 150, "kappa": 0.35, "hinge": "linear", "k0": 1.5},
 {"freq_hz": 120, "kappa": 0.6,  "hinge": "stop",   "k0": 1.5, "stop_deg": 40},
 {"freq_hz": 100, "kappa": 0.4,  "hinge": "rigid",  "k0": 1.5},
 {"freq_hz": 200, "kappa": 0.55, "hinge": "linear", "k0": 3.0},
 {"freq_hz": 90,  "kappa": 0.45, "hinge": "stop",   "k0": 1.0, "stop_deg": 60},
 {"freq_hz": 120, "kappa": 0.4,  "hinge": "linear", "k0": 1.5, "aero": "dickinson1999"},
 {"freq_hz": 130, "kappa": 0.6,  "hinge": "linear", "k0": 1.5, "cop": "moving"},
 {"freq_hz": 120, "kappa": 0.4,  "hinge": "linear", "k0": 1.5, "added_mass": true},
 {"freq_hz": 100, "kappa": 0.45, "hinge": "rigid",  "k0": 1.5, "added_mass": true},
 {"freq_hz": 140, "kappa": 0.55, "hinge": "stop",   "k0": 1.5, "stop_deg": 40,
  "aero": "dickinson1999", "cop": "moving", "added_mass": true}
]}
EOF
ref="$out/reference.json"
# Prefer the real CLI; fall back to the library when `simulate` is missing.
if "$py" - "$fs" "$cases" >"$ref" 2>"$out/simulate.err" <<'PYEOF'
import json, subprocess, sys
fs, spec = sys.argv[1], json.load(open(sys.argv[2]))
recs = []
for c in spec["cases"]:
    cmd = [fs, "simulate", "--freq", str(c["freq_hz"]), "--kappa", str(c["kappa"]),
           "--hinge", c["hinge"], "--steps", str(spec["steps"]),
           "--transient", str(spec["transient"]), "--average", str(spec["average"]),
           "--precision", "f64", "--backend", "cpu", "--json"]
    if c["hinge"] != "rigid":  # the rigid hinge refuses a k0 it ignores
        cmd += ["--k0", str(c["k0"])]
    if c["hinge"] == "stop":
        cmd += ["--stop", str(c["stop_deg"])]
    # Model options (docs/model-options.md), only when a case sets them.
    cmd += ["--aero", c["aero"]] if "aero" in c else []
    cmd += ["--cop", c["cop"]] if "cop" in c else []
    cmd += ["--added-mass"] if c.get("added_mass") else []
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit("`flapscape simulate` failed: " + (r.stderr.strip().splitlines() or ["?"])[-1])
    rec = json.loads(r.stdout)
    recs.append(rec.get("summary", rec))  # a bare record, or one wrapped in "summary"
json.dump({"cpu_f64": recs, "source": "flapscape simulate --json"}, sys.stdout)
PYEOF
then
    echo "reference: flapscape simulate --precision f64 --backend cpu --json"
else
    echo "reference: 'flapscape simulate' unavailable ($(tail -n1 "$out/simulate.err")); using examples/peer_reference.rs (same library, CPU f64)"
    "$pref" check "$cases" >"$ref"
fi
# flapscape's other paths (CPU f32, f32x8, the GPU kernel) on the same cases.
"$pref" check "$cases" >"$out/backends_check.json"
"$py" "$here/peers.py" compare "$ref" "$out/backends_check.json"
"$py" "$here/peers.py" check "$cases" >"$out/peers_check.json"
"$py" "$here/peers.py" compare "$ref" "$out/peers_check.json"
"$py" "$here/numba_peer.py" check "$cases" >"$out/numba_check.json"
"$py" "$here/peers.py" compare "$ref" "$out/numba_check.json"

echo "== timing: steps $STEPS, transient $TRANSIENT, average $AVERAGE, N = $N_LIST"
"$py" "$here/peers.py" time --n $N_LIST --steps "$STEPS" --transient "$TRANSIENT" \
    --average "$AVERAGE" --numpy-max-n "$NUMPY_MAX_N" >"$out/peers_time.json"
bench="$out/flapscape_bench.json"
# shellcheck disable=SC2086
if "$fs" bench --json ${BENCH_ARGS:-} >"$bench" 2>"$out/bench.err"; then
    echo "flapscape: flapscape bench --json ${BENCH_ARGS:-}"
else
    echo "flapscape: 'flapscape bench' unavailable ($(tail -n1 "$out/bench.err"));"
    echo "  rows from examples/peer_reference.rs (the library's backends: gpu, cpu f32x8/f32/f64)"
    "$pref" bench $N_LIST --steps "$STEPS" --transient "$TRANSIENT" --average "$AVERAGE" >"$bench"
fi

echo "== table"
{
    echo "$(date -u '+%Y-%m-%d %H:%M UTC'); $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores;$(uptime | sed 's/.*load/ load/')"
    echo
} | tee "$out/table.md"
"$py" "$here/peers.py" table "$out/peers_time.json" "$bench" | tee -a "$out/table.md"

NUMBA_N="${NUMBA_N:-65536}"
if [[ "$NUMBA_N" != 0 ]]; then
    echo "== numba: stop-hinge sweep, N = $NUMBA_N, 8 + 4 cycles of $STEPS steps"
    backends=cpu_simd
    grep -qw avx512f /proc/cpuinfo && backends+=,cpu_simd_avx512
    grep -qw avx2 /proc/cpuinfo && backends+=,cpu_simd_avx2
    k=$("$py" -c "import math; print(int(math.log2($NUMBA_N)))")
    "$py" "$here/numba_peer.py" time --n "$NUMBA_N" --hinge stop --steps "$STEPS" \
        --transient 8 --average 4 >"$out/numba_time.json"
    "$fs" bench --json --hinge stop --sizes "$k..$k" --steps "$STEPS" --transient 8 \
        --average 4 --backends "$backends" --max-seconds 600 >"$out/stop_bench.json"
    "$py" "$here/numba_peer.py" ratio "$out/numba_time.json" "$out/stop_bench.json" \
        | tee "$out/numba_ratio.md"
fi
