#!/usr/bin/env python3
"""Benchmark of the Python package against the Rust API and the CLI.

Times, on the same 1,000,000 float32 receivers (unit sphere, point light):

* ``Solver.solve`` on a warm Solver (device and pipeline kept);
* ``alhazen::solve()`` from Rust on a warm GpuSolver
  (``examples/solve_timing.rs``, one process per round, a warm-up solve
  before the timed one);
* ``alhazen solve`` with the ``.npy``/``.npz`` round trip: ``np.save`` of the
  points, the process (adapter, pipeline, read, solve, write) and ``np.load``
  of both arrays;
* ``alhazen solve`` alone on the same ``.npy`` file (the whole process,
  wall clock, output to a file): the CLI's whole run.

The rounds are interleaved (one run of each per round); the table gives
the median, min and max. With ``--report`` (a ``report.json`` of
``alhazen report``, e.g. from ``alhazen report --quick --sizes 2048``), the
warm ``Solver.solve`` is also divided by n times the points kernel's ns per
receiver in it (``gpu robust (default)``, or ``cpu f64 fast rayon`` for
``--backend cpu``, at the report's largest size): the issue's "Python at the
kernel's speed" target (<= 1.5), beside "the CLI's whole run ÷ Solver.solve"
(>= 3). On the GPU each solve's wall time is also divided by the kernel's
own time in that solve (its passes' timestamps), which a loaded machine
slows alike. Then the peak RSS of a 10,000,000-point solve in a
fresh process (``VmHWM`` of ``/proc/self/status``), against the size of its input and
output arrays.

Build first: ``cargo build --release --example solve_timing`` and
``cargo build --release`` at the repository root, ``pip install ./python``.

    python3 python/bench.py [--n 1000000] [--rounds 5] [--rss-n 10000000] [--backend gpu]
        [--report target/report/report.json] [--no-rust]
"""

from __future__ import annotations

import argparse
import atexit
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

# The installed package, not python/alhazen beside this script (which has no
# native module): Python puts the script's folder first on sys.path.
sys.path = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]
import alhazen  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
LIGHT = (3.0, 1.0, 7.5)  # the light of examples/solve_timing.rs


def points(n: int, seed: int = 1) -> np.ndarray:
    """(n, 3) float32 receivers 0.5 to 6 radii from the centre, made in
    chunks so that no float64 copy of the whole array exists."""
    rng = np.random.default_rng(seed)
    out = np.empty((n, 3), dtype=np.float32)
    step = 1 << 20
    for a in range(0, n, step):
        b = min(n, a + step)
        d = rng.normal(size=(b - a, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        out[a:b] = d * rng.uniform(0.5, 6.0, size=(b - a, 1))
    return out


# The child reads its peak RSS from VmHWM in /proc/self/status: getrusage's
# ru_maxrss would carry over the parent's peak across fork and exec.
RSS_CHILD = r"""
import sys, time, json
import alhazen
sys.path.append(sys.argv[4])
from bench import points

def hwm():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) * 1024

n, backend = int(sys.argv[1]), sys.argv[2]
solver = alhazen.Solver(backend=backend)
solver.solve(points(1000), (3.0, 1.0, 7.5))
base = hwm()
p = points(n)
t = time.perf_counter()
normal, status = solver.solve(p, (3.0, 1.0, 7.5))
t = time.perf_counter() - t
peak = hwm()
arrays = p.nbytes + normal.nbytes + status.nbytes
json.dump({"n": n, "peak": peak, "before": base, "arrays": arrays, "solve_s": t,
           "adapter": solver.adapter}, open(sys.argv[3], "w"))
"""


def kernel_ns(report: Path, backend: str) -> tuple[str, float]:
    """The points kernel's ns per receiver in ``report`` (a report.json):
    the default GPU kernel, or the fast CPU backend, at the largest size."""
    name = "cpu f64 fast rayon" if backend == "cpu" else "gpu robust (default)"
    rows = [r for r in json.loads(report.read_text())["timing"] if r["name"] == name and r["receivers"] == "points"]
    if not rows:
        raise SystemExit(f"{report}: no points row named {name!r}")
    row = max(rows, key=lambda r: r["size"])
    return f"{name} at {row['size']}²", float(row["ns_per_receiver"])


def stats(xs: list[float]) -> str:
    return f"{statistics.median(xs) * 1e3:.1f} ms ({min(xs) * 1e3:.1f} to {max(xs) * 1e3:.1f})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--rss-n", type=int, default=10_000_000)
    ap.add_argument("--backend", default="gpu", choices=["gpu", "cpu"])
    ap.add_argument("--bin", default=os.environ.get("ALHAZEN_BIN", REPO / "target/release/alhazen"))
    ap.add_argument("--example", default=REPO / "target/release/examples/solve_timing")
    ap.add_argument("--json", help="also write the measurements here")
    ap.add_argument("--report", type=Path, help="report.json whose points kernel row is the basis of the kernel ratio")
    ap.add_argument("--no-rust", dest="rust", action="store_false", help="skip the Rust solve() row")
    args = ap.parse_args()
    kernel = kernel_ns(args.report, args.backend) if args.report else None

    # The points and the CLI's outputs (under $TMPDIR), removed at exit.
    tmp = Path(tempfile.mkdtemp(prefix="alhazen-bench-"))
    atexit.register(shutil.rmtree, tmp, ignore_errors=True)
    p = points(args.n)
    src = tmp / "points.npy"
    np.save(src, p)
    solver = alhazen.Solver(backend=args.backend)
    solver.solve(p, LIGHT)  # warm-up: compiles the pipeline
    times: dict[str, list[float]] = {"python": [], "rust": [], "cli": [], "cli_run": [], "own_kernel": []}
    for _ in range(args.rounds):
        t = time.perf_counter()
        solver.solve(p, LIGHT)
        times["python"].append(time.perf_counter() - t)
        # The kernel's own time in that solve (GPU timestamps), where there is one.
        own = solver._native._last_kernel_s
        if own:
            times["own_kernel"].append(own)

        if args.rust:
            out = subprocess.run([str(args.example), str(src), "1", args.backend],
                                 capture_output=True, text=True, check=True).stdout
            times["rust"].append(float(out.split()[-1]))

        t = time.perf_counter()
        subprocess.run([str(args.bin), "solve", "--light", ",".join(map(str, LIGHT)),
                        "--points", str(src), "--out", str(tmp / "run.npz"),
                        "--backend", args.backend], capture_output=True, check=True)
        times["cli_run"].append(time.perf_counter() - t)

        t = time.perf_counter()
        np.save(tmp / "cli.npy", p)
        subprocess.run([str(args.bin), "solve", "--light", ",".join(map(str, LIGHT)),
                        "--points", str(tmp / "cli.npy"), "--out", str(tmp / "cli.npz"),
                        "--backend", args.backend], capture_output=True, check=True)
        with np.load(tmp / "cli.npz") as z:
            z["normal"], z["status"]
        times["cli"].append(time.perf_counter() - t)

    med = {k: statistics.median(v) for k, v in times.items() if v}
    print(f"adapter: {solver.adapter}; {args.n} float32 points, {args.rounds} interleaved rounds")
    print()
    print("| way | time, median (min to max) | vs Solver.solve |")
    print("|---|---|---|")
    print(f"| `Solver.solve` (warm) | {stats(times['python'])} | 1.00 |")
    if args.rust:
        print(f"| Rust `alhazen::solve()` (warm) | {stats(times['rust'])} | {med['rust'] / med['python']:.2f} |")
    print(f"| `alhazen solve` on the .npy (whole run) | {stats(times['cli_run'])} | {med['cli_run'] / med['python']:.2f} |")
    print(f"| `alhazen solve` + .npy/.npz round trip | {stats(times['cli'])} | {med['cli'] / med['python']:.2f} |")
    print()
    if args.rust:
        py_over_rust = med["python"] / med["rust"]
        print(f"Solver.solve / Rust solve(): {py_over_rust:.2f} (target <= 1.5: {'met' if py_over_rust <= 1.5 else 'MISSED'})")
    if kernel is not None:
        name, ns = kernel
        py_over_kernel = med["python"] / (args.n * ns * 1e-9)
        print(f"Solver.solve / ({args.n} x {ns:.2f} ns, {name!r} in {args.report}): {py_over_kernel:.2f} "
              f"(target <= 1.5: {'met' if py_over_kernel <= 1.5 else 'MISSED'})")
    if times["own_kernel"]:
        per_round = [w / k for w, k in zip(times["python"], times["own_kernel"])]
        print(f"Solver.solve / its own kernel time (GPU timestamps, {stats(times['own_kernel'])}): "
              f"{statistics.median(per_round):.2f} ({min(per_round):.2f} to {max(per_round):.2f}), "
              f"{statistics.median(times['own_kernel']) / args.n * 1e9:.2f} ns per receiver")
    cli_over_py = med["cli_run"] / med["python"]
    print(f"CLI whole run / Solver.solve: {cli_over_py:.2f} (target >= 3: {'met' if cli_over_py >= 3 else 'MISSED'})")

    result = {"times": times, "adapter": solver.adapter, "n": args.n}
    if args.rss_n:
        del p
        out = tmp / "rss.json"
        subprocess.run([sys.executable, "-c", RSS_CHILD, str(args.rss_n), args.backend, str(out),
                        str(Path(__file__).resolve().parent)], check=True)
        r = json.loads(out.read_text())
        ratio = r["peak"] / r["arrays"]
        print(f"peak RSS of a {r['n']:,}-point solve: {r['peak'] / 2**20:.0f} MiB "
              f"(after opening the GPU and a first solve, before the points were made: {r['before'] / 2**20:.0f} MiB); input + output arrays "
              f"{r['arrays'] / 2**20:.0f} MiB; ratio {ratio:.2f} (target <= 2.5: "
              f"{'met' if ratio <= 2.5 else 'MISSED'}); solve {r['solve_s']:.2f} s")
        result["rss"] = r
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
