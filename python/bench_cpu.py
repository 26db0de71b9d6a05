#!/usr/bin/env python3
"""How many cores the CPU backend keeps busy from Python.

Each round runs two fresh processes, interleaved: one with one worker thread
(``RAYON_NUM_THREADS=1``) and one with the default pool (all cores). Each
solves the same ``--n`` float64 receivers on ``Solver(backend="cpu")`` once
to warm up, then ``--solves`` times, and reports for the timed solves:

* the wall time;
* the CPU time of the process, and of the calling thread alone (from
  ``/proc/self/task``): the calling thread's share is the serial part, which
  bounds the cores in use at ``cores / (1 + share * (cores - 1))``;
* the cores kept busy: CPU time / wall time.

The table gives the median and the spread (min to max) over the rounds,
and the speed-up of the pool over one thread. Run it on a quiet machine
(``uptime`` load < 0.3, no other build): busy cores and wall times depend
on what else runs; the calling thread's share does not.

    python3 python/bench_cpu.py [--n 4000000] [--solves 3] [--rounds 5]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys

CHILD = r"""
import json, os, sys, threading, time
import numpy as np
import alhazen

def thread_cpu():
    ticks = os.sysconf("SC_CLK_TCK")
    out = {}
    for tid in os.listdir("/proc/self/task"):
        with open(f"/proc/self/task/{tid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        out[int(tid)] = (int(fields[11]) + int(fields[12])) / ticks
    return out

n, solves = int(sys.argv[1]), int(sys.argv[2])
rng = np.random.default_rng(1)
d = rng.normal(size=(n, 3))
points = d / np.linalg.norm(d, axis=1, keepdims=True) * rng.uniform(0.5, 6.0, size=(n, 1))
solver = alhazen.Solver(backend="cpu")
solver.solve(points, (3.0, 1.0, 7.5))
me = threading.get_native_id()
a, t = thread_cpu(), time.perf_counter()
for _ in range(solves):
    solver.solve(points, (3.0, 1.0, 7.5))
wall, b = time.perf_counter() - t, thread_cpu()
caller = b[me] - a.get(me, 0.0)
total = sum(b[k] - a.get(k, 0.0) for k in b)
json.dump({"wall": wall, "cpu": total, "caller": caller, "load": os.getloadavg()[0]}, sys.stdout)
"""


def run(n: int, solves: int, threads: str | None) -> dict[str, float]:
    env = dict(os.environ)
    env.pop("RAYON_NUM_THREADS", None)
    if threads:
        env["RAYON_NUM_THREADS"] = threads
    out = subprocess.run([sys.executable, "-c", CHILD, str(n), str(solves)], env=env,
                         capture_output=True, text=True, check=True).stdout
    return json.loads(out)


def stats(xs: list[float], unit: str = "", scale: float = 1.0, digits: int = 2) -> str:
    f = f"{{:.{digits}f}}"
    m, lo, hi = (f.format(v * scale) for v in (statistics.median(xs), min(xs), max(xs)))
    return f"{m}{unit} ({lo} to {hi})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=4_000_000)
    ap.add_argument("--solves", type=int, default=3)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--json", help="also write the measurements here")
    args = ap.parse_args()
    cores = os.cpu_count() or 1
    rows: dict[str, list[dict[str, float]]] = {"one thread": [], "all cores": []}
    for _ in range(args.rounds):
        rows["one thread"].append(run(args.n, args.solves, "1"))
        rows["all cores"].append(run(args.n, args.solves, None))
    print(f"{args.solves} CPU solves of {args.n:,} float64 points, {args.rounds} interleaved rounds, "
          f"{cores} cores; load average {stats([r['load'] for r in sum(rows.values(), [])])}")
    print()
    print("| pool | wall, s | cores busy | calling thread's share of the CPU time |")
    print("|---|---|---|---|")
    for name, rs in rows.items():
        print(f"| {name} | {stats([r['wall'] for r in rs], digits=3)} | "
              f"{stats([r['cpu'] / r['wall'] for r in rs])} | "
              f"{stats([r['caller'] / r['cpu'] for r in rs], '%', 100, 0)} |")
    speedup = [a["wall"] / b["wall"] for a, b in zip(rows["one thread"], rows["all cores"])]
    share = statistics.median(r["caller"] / r["cpu"] for r in rows["all cores"])
    print()
    print(f"speed-up of all cores over one thread, per round: {stats(speedup)}; "
          f"the calling thread's share allows at most {cores / (1 + share * (cores - 1)):.2f} cores")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
