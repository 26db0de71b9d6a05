#!/usr/bin/env bash
# The report and the job rows on a machine with a real GPU (NVIDIA, Vulkan),
# in one call of a few minutes, and the PCIe-bandwidth fraction of the
# points job.
#
#   bash benches/device.sh [OUT_DIR]
#
# Environment:
#   ALHAZEN_BIN=...  the binary to run (default: target/release/alhazen,
#                    built with cargo when missing; a machine without the
#                    crates.io index needs it prebuilt and carried along)
#   PCIE_GBPS=64     the host-device bandwidth assumed, GB/s in one
#                    direction: 64 is PCIe 5.0 x16 (an H100's link), the
#                    theoretical figure; set the measured one if known
#   SIZES=2048       the report's grid sides (2048² is the job rows' 4 Mi)
#
# It prints the adapter (and nvidia-smi's view, where present), runs
# `alhazen report --quick --sizes $SIZES` (every kernel variant, the job
# rows), then `alhazen solve` on 4,000,000 float32 points on the GPU and on
# the CPU, 3 runs each, and computes for each GPU job row:
#   fraction = bytes per receiver × receivers ÷ wall time ÷ PCIE_GBPS,
# where the bytes are those between host and device (the receiver up,
# the normal and the status down: 36 bytes in f32, 68 in f64, from the
# report's `device_bytes_per_receiver`). Results go to OUT_DIR (report.md,
# report.json, device.txt).
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-${OUT:-target/bench-device}}"
mkdir -p "$out"
bin="${ALHAZEN_BIN:-target/release/alhazen}"
if [ ! -x "$bin" ]; then
    cargo build --release
fi
export NODEVICE_SELECT=1
pcie="${PCIE_GBPS:-64}"
{
    echo "date: $(date -u +%FT%TZ)"
    echo "load: $(cut -d' ' -f1-3 /proc/loadavg)"
    if command -v nvidia-smi >/dev/null 2>&1; then
        nvidia-smi --query-gpu=name,driver_version,pcie.link.gen.current,pcie.link.width.current,memory.total \
            --format=csv || true
    else
        echo "nvidia-smi: not found (no NVIDIA driver?)"
    fi
} | tee "$out/device.txt"

"$bin" report --quick --sizes "${SIZES:-2048}" --out "$out" 2>&1 | tee "$out/report.log" | grep -E '^adapter|^job|gpu robust \(default\)|gpu f64 end to end' || true

[ -f "$out/p4m.npy" ] || python3 benches/points_npy.py 4000000 "$out/p4m.npy"
for backend in gpu cpu; do
    for _ in 1 2 3; do
        "$bin" solve --light 10,0,6 --sphere 0,0,0,2 --points "$out/p4m.npy" \
            --out "$out/o.npz" --backend "$backend" 2>&1 | tail -1
    done
done | tee -a "$out/device.txt"
rm -f "$out/o.npz"

python3 - "$out/report.json" "$pcie" <<'EOF' | tee -a "$out/device.txt"
import json, sys
report, pcie = json.load(open(sys.argv[1])), float(sys.argv[2])
print(f"adapter: {report['adapter']}")
print(f"PCIe bandwidth assumed: {pcie:g} GB/s per direction (PCIE_GBPS)")
for j in report.get("jobs", []):
    line = f"{j['name']}: {j['count']} receivers, wall {j['wall']['median_ms']:.2f} ms"
    if j.get("kernel"):
        line += f", kernel {j['kernel']['median_ms']:.2f} ms, wall ÷ kernel {j['wall_over_kernel']:.2f}×"
    if j.get("device_bytes_per_receiver"):
        rate = j["device_bytes_per_receiver"] * j["count"] / (j["wall"]["median_ms"] * 1e-3) / 1e9
        line += f"; {rate:.1f} GB/s between host and device = {rate / pcie:.0%} of {pcie:g} GB/s (target ≥ 50 %)"
    print(line)
EOF
