#!/usr/bin/env bash
# The job at the speed of its kernel: measures each row of the targets in
# docs/performance.md ("The whole job") on this machine, in interleaved
# rounds, and prints medians with min and max.
#
#   bash benches/job.sh [OUT_DIR]
#
# Environment:
#   ROUNDS=5          interleaved rounds (at least 3)
#   ALHAZEN_BIN=...   the binary (default: target/release/alhazen, built if missing)
#   PYTHON=...        a Python with numpy and the alhazen package (e.g.
#                     target/py-venv/bin/python after `bash .ci/run`); the
#                     Python rows are skipped without it
#   RENDER=1          also time `render scenes/large.toml` (about a minute a
#                     run on lavapipe)
#   RSS_POINTS=20000000  the size of the peak-RSS run
#
# What it runs (each row's figure is its median over the rounds):
#   1. `alhazen report --quick --sizes 2048`: the points kernels' ns per
#      receiver at 2048² (4 Mi receivers) and the job rows;
#   2. per round, in turn: `alhazen solve` on 1 point and on 4,000,000
#      random float32 points, on the GPU and with --backend cpu (whole
#      process, wall clock); the Python rows; the render;
#   3. the peak RSS of `alhazen solve` on RSS_POINTS points, both backends.
# A figure is only valid when the machine is quiet: the script prints the
# load average before and after, and every rustc, cargo or python process
# it sees besides its own.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-target/bench-job}"
mkdir -p "$out"
rounds="${ROUNDS:-5}"
bin="${ALHAZEN_BIN:-target/release/alhazen}"
if [ ! -x "$bin" ]; then
    cargo build --release
fi
export NODEVICE_SELECT=1

echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"
others=$(ps -eo pid,comm | grep -E ' (rustc|cargo|python3?)$' | grep -v " $$ " || true)
[ -n "$others" ] && printf 'other processes:\n%s\n' "$others"

[ -f "$out/p4m.npy" ] || python3 benches/points_npy.py 4000000 "$out/p4m.npy"
[ -f "$out/p1m.npy" ] || python3 benches/points_npy.py 1000000 "$out/p1m.npy"
[ -f "$out/p1.npy" ] || python3 benches/points_npy.py 1 "$out/p1.npy"

"$bin" report --quick --sizes 2048 --out "$out/report" >"$out/report.log" 2>&1

python3 - "$bin" "$out" "$rounds" "${PYTHON:-}" "${RENDER:-0}" <<'EOF'
import json, os, statistics, subprocess, sys, tempfile, time

bin, out, rounds, python, render = sys.argv[1], sys.argv[2], max(3, int(sys.argv[3])), sys.argv[4], sys.argv[5] == "1"
report = json.load(open(os.path.join(out, "report", "report.json")))

def kernel_ns(name):
    rows = [r for r in report["timing"] if r["name"] == name and r["receivers"] == "points" and r["size"] == 2048]
    return rows[0]["ns_per_receiver"] if rows else None

ns_gpu, ns_f64, ns_cpu = kernel_ns("gpu robust (default)"), kernel_ns("gpu f64 end to end"), kernel_ns("cpu f64 fast rayon")
sphere = ["--light", "10,0,6", "--sphere", "0,0,0,2"]

def run(args):
    start = time.perf_counter()
    subprocess.run([bin, *args], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start

def solve(points, backend):
    return run(["solve", *sphere, "--points", os.path.join(out, points), "--out", os.path.join(out, "o.npz"), "--backend", backend])

py_solve = None
if python:
    py_solve = """
import sys, time, numpy as np, alhazen
points = np.load(sys.argv[1])
solver = alhazen.Solver(backend="gpu")
solver.solve(points, (10, 0, 6), sphere=((0, 0, 0), 2.0))
start = time.perf_counter()
solver.solve(points, (10, 0, 6), sphere=((0, 0, 0), 2.0))
print(time.perf_counter() - start)
"""

times = {k: [] for k in ["gpu1", "gpu4m", "cpu1", "cpu4m", "cli1m", "py1m", "render", "render_kernel"]}
for _ in range(rounds):
    times["gpu1"].append(solve("p1.npy", "gpu"))
    times["gpu4m"].append(solve("p4m.npy", "gpu"))
    times["cpu1"].append(solve("p1.npy", "cpu"))
    times["cpu4m"].append(solve("p4m.npy", "cpu"))
    if python:
        times["cli1m"].append(solve("p1m.npy", "gpu"))
        r = subprocess.run([python, "-c", py_solve, os.path.join(out, "p1m.npy")], check=True, capture_output=True, text=True)
        times["py1m"].append(float(r.stdout.split()[-1]))
    if render:
        with tempfile.TemporaryDirectory(dir=out) as d:
            times["render"].append(run(["render", "scenes/large.toml", "--backend", "gpu", "--out", d]))
            summary = json.load(open(os.path.join(d, "summary.json")))
            times["render_kernel"].append(summary["timing"]["gpu_kernel_s"])

def spread(v):
    return f"{statistics.median(v):.3f} s ({min(v):.3f} to {max(v):.3f})"

def ratio(v, basis):
    return statistics.median(v) / basis

print(f"\n{rounds} interleaved rounds; kernels from {out}/report/report.json (2048², points)")
print(f"| run | measured | ratio | must |\n|---|---|---|---|")
if ns_gpu:
    basis = statistics.median(times["gpu1"]) + 4e6 * ns_gpu * 1e-9
    print(f"| solve 4M f32, GPU, whole ÷ (1-point run {spread(times['gpu1'])} + 4M × {ns_gpu:.2f} ns) | {spread(times['gpu4m'])} | {ratio(times['gpu4m'], basis):.2f}× | ≤ 2× |")
if ns_cpu:
    basis = statistics.median(times["cpu1"]) + 4e6 * ns_cpu * 1e-9
    print(f"| solve 4M f32, --backend cpu, whole ÷ (1-point run {spread(times['cpu1'])} + 4M × {ns_cpu:.2f} ns) | {spread(times['cpu4m'])} | {ratio(times['cpu4m'], basis):.2f}× | ≤ 2× |")
if python and ns_gpu:
    print(f"| Python warm Solver.solve 1M f32 ÷ (1M × {ns_gpu:.2f} ns) | {spread(times['py1m'])} | {ratio(times['py1m'], 1e6 * ns_gpu * 1e-9):.2f}× | ≤ 1.5× |")
    print(f"| CLI whole run 1M ÷ Python warm Solver.solve 1M | {spread(times['cli1m'])} | {statistics.median(times['cli1m']) / statistics.median(times['py1m']):.2f}× faster | ≥ 3× |")
for r in report["timing"]:
    if r["name"] == "gpu f64 end to end" and r["receivers"] == "points" and r["size"] == 2048 and r["kernel"]:
        w, k = r["wall"], r["kernel"]
        print(f"| f64 GPU points at 2048², report wall ÷ kernel | {w['median_ms']:.1f} ms ÷ {k['median_ms']:.1f} ms | {w['median_ms'] / k['median_ms']:.2f}× | ≤ 1.3× |")
for j in report.get("jobs", []):
    if j["wall_over_kernel"]:
        print(f"| report job row: {j['name']}, {j['count']} receivers, wall ÷ kernel | {j['wall']['median_ms']:.1f} ms ÷ {j['kernel']['median_ms']:.1f} ms | {j['wall_over_kernel']:.2f}× | – |")
if render:
    ratios = [w / k for w, k in zip(times["render"], times["render_kernel"])]
    print(f"| render scenes/large.toml, wall ÷ timing.gpu_kernel_s | {spread(times['render'])} | {statistics.median(ratios):.2f}× ({min(ratios):.2f} to {max(ratios):.2f}) | ≤ 2× |")
EOF

n="${RSS_POINTS:-20000000}"
[ -f "$out/p$n.npy" ] || python3 benches/points_npy.py "$n" "$out/p$n.npy"
for backend in gpu cpu; do
    /usr/bin/time -f "%M" -o "$out/rss.txt" "$bin" solve --light 10,0,6 --sphere 0,0,0,2 \
        --points "$out/p$n.npy" --out "$out/o.npz" --backend "$backend" >/dev/null 2>&1
    echo "| $n points, --backend $backend, peak RSS | $(( $(cat "$out/rss.txt") / 1024 )) MiB | | ≤ 512 MiB |"
done
rm -f "$out/o.npz" "$out/p$n.npy"
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
