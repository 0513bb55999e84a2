#!/usr/bin/env bash
# Run ON the GPU machine (the device tool), from the repository root, with
# .device/ carried (see prepare.sh). GPU checks, then the throughput table;
# everything lands in $OUT (or benches/device/out).
set -uo pipefail
out="${OUT:-benches/device/out}"
mkdir -p "$out"
fs=.device/flapscape
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"
if ! ldconfig -p | grep -q libvulkan; then
    for f in .device/gl/*.deb; do dpkg -x "$f" /; done
    ldconfig
fi
icd=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json
[ -f "$icd" ] && export VK_DRIVER_FILES="$icd"
{
    date -u
    nvidia-smi --query-gpu=name,driver_version,clocks.max.sm,memory.total --format=csv 2>&1
    nproc
} >"$out/machine.txt"
"$fs" devices >"$out/devices.txt" 2>&1
cat "$out/devices.txt"
# 1. Correctness on this card: GPU against the CPU reference (f32 twin and f64).
"$fs" validate --n 65536 >"$out/validate.txt" 2>&1
echo "validate exit $?" >>"$out/validate.txt"
tail -20 "$out/validate.txt"
# 2. Throughput, GPU against the CPU SIMD path (cpu_simd) on this machine's cores.
"$fs" bench --backends gpu,cpu_simd --sizes 12..24 --max-seconds 20 --json >"$out/bench.json" 2>"$out/bench.err"
"$fs" bench --backends gpu --sizes 16..24 --max-seconds 20 2>&1 | tee "$out/bench.txt"
# 3. The sweep a user runs: the 10⁶-simulation design map on this card.
"$fs" sweep results/paper/design_map_spec.json --out /tmp/design_map --backend gpu 2>&1 | tail -3 | tee "$out/sweep.txt"
# 4. Auto steps on this card (issue 20 item 4: warm-started rungs, each
#    invocation at its own step count): the same map with "steps": "auto",
#    to set against step 3's fixed 256 (wall time in each report's last line).
sed 's/^{/{"steps": "auto", /' results/paper/design_map_spec.json >/tmp/design_map_auto.json
"$fs" sweep /tmp/design_map_auto.json --out /tmp/design_map_auto --backend gpu 2>&1 | tail -3 | tee "$out/sweep_auto.txt"
