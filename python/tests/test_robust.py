"""What a Python program meets beyond the arguments: memory that runs out,
Ctrl-C, threads sharing a Solver, the environment, the cores in use.

The memory and signal tests run the package in a child process (a low
address-space limit, a SIGINT), which reports on its stdout."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

import alhazen
from conftest import same_bits, scattered_points

LIGHT = (3.0, 1.0, 7.5)

# Run in the child: helpers and the backend's Solver, from argv.
CHILD_PRELUDE = """
import os, resource, sys, time
import numpy as np
import alhazen

def vm_size():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmSize:"):
                return int(line.split()[1]) * 1024

backend, precision = sys.argv[1], sys.argv[2]
solver = alhazen.Solver(backend=backend)
chunk = alhazen._alhazen.CHUNK_ROWS
normals = 4 if backend == "gpu" and precision == "f32" else 8
light = (0.0, 0.0, 3.0)
small = np.array([[2.0, 0.0, 2.0], [0.0, 0.0, -3.0], [0.1, 0.0, 0.2]])
before = solver.solve(small, light, precision=precision)

def still_usable():
    n, s = solver.solve(small, light, precision=precision)
    return bool(np.array_equal(n, before[0], equal_nan=True) and np.array_equal(s, before[1]))
"""

KINDS = [
    pytest.param(("cpu", "f64"), id="cpu"),
    pytest.param(("gpu", "f32"), id="gpu-f32"),
    pytest.param(("gpu", "f64"), id="gpu-f64"),
]


@pytest.fixture(params=KINDS)
def kind(request: pytest.FixtureRequest) -> tuple[str, str]:
    backend, precision = request.param
    if backend == "gpu":
        request.getfixturevalue("gpu_solver")
    return backend, precision


def child(code: str, backend: str, precision: str, **kw) -> subprocess.Popen[str]:
    script = CHILD_PRELUDE + textwrap.dedent(code)
    return subprocess.Popen([sys.executable, "-c", script, backend, precision],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def run_child(code: str, backend: str, precision: str) -> list[str]:
    p = child(code, backend, precision)
    out, err = p.communicate(timeout=300)
    assert p.returncode == 0, f"child exited with {p.returncode}:\n{out}\n{err}"
    return out.splitlines()


# --- memory ---------------------------------------------------------------------

MEMORY = """
solver.solve(np.broadcast_to(small[0], (chunk, 3)), light, precision=precision)  # warm
# Each case: rows, whether the outputs fit, and `extra` MiB more. The limit
# is what the process has, plus the outputs' size if they are to fit, plus
# `extra`; it is lifted after each case.
for case in sys.argv[3:]:
    rows, fit, extra = case.split(":")
    points = np.broadcast_to(np.array([2.0, 0.0, 2.0]), (int(rows), 3))
    limit = vm_size() + (fit == "fit") * int(rows) * (3 * normals + 1) + (int(extra) << 20)
    resource.setrlimit(resource.RLIMIT_AS, (limit, resource.RLIM_INFINITY))
    try:
        solver.solve(points, light, precision=precision)
        print("solved")
    except MemoryError as e:
        print("MemoryError:", e)
    resource.setrlimit(resource.RLIMIT_AS, (resource.RLIM_INFINITY, resource.RLIM_INFINITY))
    print("usable" if still_usable() else "broken")
"""


def test_memory_errors_are_memory_errors(kind):
    """A low address-space limit (RLIMIT_AS) in a child process. Rust aborts
    the process when an allocation fails; the package allocates its outputs
    through numpy and reserves, or checks it has, what one chunk needs
    before it solves, so that each of these is a MemoryError and the
    Solver still solves after it."""
    rows = 2 * alhazen._alhazen.CHUNK_ROWS
    cases = [
        # 6e8 broadcast rows: 7 or 14 GB of output, 4 GiB allowed.
        "600000000:no:4096",
        # The outputs fit, one chunk's working memory (or its points) does
        # not: 8 MiB is short of everything, 300 MiB of the 512 bytes a row
        # checked for (the most measured was 274 MiB a chunk, GPU f64).
        f"{rows}:fit:8",
        f"{rows}:fit:300",
        # Room for it: the check is not a refusal of every solve.
        f"{rows}:fit:1024",
    ]
    p = subprocess.run([sys.executable, "-c", CHILD_PRELUDE + MEMORY, *kind, *cases],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, f"the child died ({p.returncode}): {p.stdout}\n{p.stderr[-2000:]}"
    out = p.stdout.splitlines()
    assert out[0].startswith("MemoryError: Unable to allocate"), out
    assert out[2].startswith("MemoryError: cannot allocate"), out
    assert out[4].startswith("MemoryError: cannot allocate"), out
    assert out[6] == "solved", out
    assert out[1::2] == ["usable"] * 4, out


# --- Ctrl-C -----------------------------------------------------------------------

INTERRUPT = """
points = np.broadcast_to(np.array([2.0, 0.0, 2.0]), (16 * chunk, 3))
t = time.perf_counter()
solver.solve(points[:chunk], light, precision=precision)
print("chunk", time.perf_counter() - t, flush=True)
try:
    print("go", flush=True)
    solver.solve(points, light, precision=precision)
    print("finished", flush=True)
except KeyboardInterrupt:
    print("interrupted", flush=True)
print("usable" if still_usable() else "broken", flush=True)
"""


def test_ctrl_c_stops_a_solve_within_a_chunk(kind):
    """SIGINT two chunks' time into a 16-chunk solve: KeyboardInterrupt
    within about one chunk, not at the end, and the Solver still solves."""
    p = child(INTERRUPT, *kind)
    try:
        first = p.stdout.readline().split()
        assert first[0] == "chunk", (first, p.stderr.read())
        one = float(first[1])
        assert p.stdout.readline().strip() == "go"
        time.sleep(max(2 * one, 0.3))
        sent = time.perf_counter()
        p.send_signal(signal.SIGINT)
        answer = p.stdout.readline().strip()
        latency = time.perf_counter() - sent
        rest = p.stdout.read().split()
    finally:
        p.kill()
        p.wait()
    assert answer == "interrupted", (answer, p.stderr.read())
    # Measured on lavapipe: a chunk is 0.1 to 0.3 s; the rest of the solve
    # would be 13 chunks.
    assert latency < 3 * one + 0.3, f"KeyboardInterrupt {latency:.2f} s after SIGINT, a chunk is {one:.2f} s"
    assert rest == ["usable"]


WAITING = """
import threading
# Contiguous float32, whose rows are checked in milliseconds: the long
# solve (about 2 s) holds the GPU well before the short one asks for it.
t = time.perf_counter()
solver.solve(np.full((chunk, 3), [2.0, 0.0, 2.0], dtype=np.float32), light, precision=precision)
chunks = min(64, max(2, int(2.0 / (time.perf_counter() - t)) + 1))
points = np.full((chunks * chunk, 3), [2.0, 0.0, 2.0], dtype=np.float32)
long = threading.Thread(target=solver.solve, args=(points, light), kwargs={"precision": precision})
long.start()
time.sleep(0.5)
try:
    print("waiting", flush=True)
    solver.solve(small, light, precision=precision)
    print("solved", flush=True)
except KeyboardInterrupt:
    print("interrupted", long.is_alive(), flush=True)
long.join()
print("usable" if still_usable() else "broken", flush=True)
"""


def test_ctrl_c_while_waiting_for_the_gpu(gpu_solver):
    """A solve waiting for another thread's GPU solve stops at Ctrl-C; the
    other goes on, and the Solver still solves."""
    p = child(WAITING, "gpu", "f32")
    try:
        assert p.stdout.readline().strip() == "waiting", p.stderr.read()
        time.sleep(0.2)
        sent = time.perf_counter()
        p.send_signal(signal.SIGINT)
        answer = p.stdout.readline().split()
        latency = time.perf_counter() - sent
        rest = p.stdout.read().split()
    finally:
        p.kill()
        p.wait()
    assert answer == ["interrupted", "True"], answer
    assert latency < 1.0
    assert rest == ["usable"]


RENDER = """
import pathlib, tempfile
scene = open(sys.argv[3]).read().replace("resolution = [16, 8]", "resolution = [1024, 1024]")
out = pathlib.Path(tempfile.mkdtemp())
try:
    print("go", flush=True)
    alhazen.render(text=scene, out=out, backend=backend)
    print("finished", flush=True)
except KeyboardInterrupt:
    print("interrupted", (out / "summary.json").is_file(), flush=True)
"""


def test_ctrl_c_in_a_render_is_raised_when_it_ends(tmp_path):
    """As documented: the render is not stopped part-way; KeyboardInterrupt
    comes after it, with its files written."""
    from test_arguments import SCENE
    scene = tmp_path / "scene.toml"
    scene.write_text(SCENE)
    p = subprocess.Popen([sys.executable, "-c", CHILD_PRELUDE + RENDER, "cpu", "f64", str(scene)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline().strip() == "go", p.stderr.read()
        time.sleep(0.1)
        p.send_signal(signal.SIGINT)
        answer = p.stdout.readline().split()
    finally:
        p.kill()
        p.wait()
    assert answer == ["interrupted", "True"], answer


# --- threads ------------------------------------------------------------------------

def test_four_threads_share_one_solver(solver):
    inputs = [scattered_points(150_000, seed=40 + i) for i in range(4)]
    expected = [solver.solve(p, LIGHT) for p in inputs]
    results: list[list[tuple[np.ndarray, np.ndarray]]] = [[] for _ in inputs]
    errors: list[BaseException] = []

    def work(i: int) -> None:
        try:
            for _ in range(3):
                results[i].append(solver.solve(inputs[i], LIGHT))
        except BaseException as e:  # noqa: BLE001 - reported below
            errors.append(e)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    reads = 0
    while any(t.is_alive() for t in threads):
        assert solver.backend in ("gpu", "cpu") and solver.adapter
        assert "alhazen.Solver" in repr(solver)
        reads += 1
    for t in threads:
        t.join()
    assert not errors, errors
    assert reads > 10
    for got, (n, s) in zip(results, expected):
        assert len(got) == 3
        for gn, gs in got:
            assert same_bits(gn, n) and same_bits(gs, s)


def long_points(solver: alhazen.Solver, seconds: float) -> np.ndarray:
    """Receivers that take `solver` about `seconds` to solve: contiguous
    float32, whose rows are checked in milliseconds, so that the solve holds
    the GPU (if any) almost at once."""
    chunk = alhazen._alhazen.CHUNK_ROWS
    points = np.full((chunk, 3), [2.0, 0.0, 2.0], dtype=np.float32)
    t = time.perf_counter()
    solver.solve(points, LIGHT)
    one = time.perf_counter() - t
    return np.tile(points, (min(64, max(2, int(seconds / one) + 1)), 1))


def overlap_of_a_short_solve(solver: alhazen.Solver) -> dict[str, float]:
    """A long solve (about 2 s) on one thread and, half a second into it, a
    short one on another: when the long one ended, when the short one began
    and ended."""
    points = long_points(solver, 2.0)
    times: dict[str, float] = {}

    def long() -> None:
        solver.solve(points, LIGHT)
        times["long end"] = time.perf_counter()

    t = threading.Thread(target=long)
    t.start()
    time.sleep(0.5)
    times["short start"] = time.perf_counter()
    solver.solve(points[:1000], LIGHT)
    times["short end"] = time.perf_counter()
    t.join()
    assert times["long end"] > times["short start"], "the long solve was too short to tell"
    return times


def test_gpu_solves_wait_their_turn(gpu_solver):
    times = overlap_of_a_short_solve(gpu_solver)
    assert times["short end"] > times["long end"]


def test_cpu_solves_run_side_by_side(cpu_solver):
    times = overlap_of_a_short_solve(cpu_solver)
    assert times["short end"] < times["long end"]


# --- the environment: messages and warnings in Python words -------------------------

def test_no_gpu_message_speaks_python(monkeypatch):
    monkeypatch.setenv("WGPU_BACKEND", "dx12")
    with pytest.raises(RuntimeError) as e:
        alhazen.Solver(backend="gpu")
    assert 'backend="cpu"' in str(e.value) and "--backend" not in str(e.value)
    from test_arguments import SCENE
    with pytest.raises(RuntimeError, match='backend="cpu"'):
        alhazen.render(text=SCENE, backend="gpu")


def test_the_auto_fallback_warns_at_the_callers_line(monkeypatch, tmp_path):
    monkeypatch.setenv("WGPU_BACKEND", "dx12")
    with pytest.warns(RuntimeWarning, match="falling back to the CPU reference") as w:
        assert alhazen.Solver(backend="auto").backend == "cpu"
    assert w[0].filename == __file__ and 'backend="cpu"' in str(w[0].message)
    with pytest.warns(RuntimeWarning) as w:
        alhazen.solve([[2.0, 0.0, 2.0]], LIGHT, backend="auto")
    assert [x.filename for x in w] == [__file__]
    from test_arguments import SCENE
    with pytest.warns(RuntimeWarning) as w:
        alhazen.render(text=SCENE, backend="auto")
    assert [x.filename for x in w] == [__file__]


@pytest.mark.parametrize("backend", ["auto", "gpu"])
def test_an_unknown_wgpu_backend_is_an_error(monkeypatch, backend):
    monkeypatch.setenv("WGPU_BACKEND", "bogus")
    message = "^invalid input: WGPU_BACKEND: unknown wgpu backend 'bogus'"
    with pytest.raises(ValueError, match=message):
        alhazen.Solver(backend=backend)
    with pytest.raises(ValueError, match=message):
        alhazen.solve([[2.0, 0.0, 2.0]], LIGHT, backend=backend)
    assert alhazen.Solver(backend="cpu").backend == "cpu"


def test_a_gpu_solve_prints_nothing(gpu_solver):
    """Mesa's device-selection layer prints XDG_RUNTIME_DIR lines without a
    Wayland display; the package sets NODEVICE_SELECT=1 on import."""
    env = {k: v for k, v in os.environ.items() if k not in ("NODEVICE_SELECT", "XDG_RUNTIME_DIR")}
    code = ("import alhazen, os; alhazen.solve([[2.0, 0.0, 2.0]], (0, 0, 3), backend='gpu'); "
            "print(os.environ['NODEVICE_SELECT'])")
    p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert p.stdout == "1\n" and p.stderr == ""
    # A value of the user's own is kept.
    env["NODEVICE_SELECT"] = "0"
    p = subprocess.run([sys.executable, "-c", "import alhazen, os; print(os.environ['NODEVICE_SELECT'])"],
                       env=env, capture_output=True, text=True, timeout=120)
    assert p.stdout == "0\n"


# --- the CPU backend uses the cores ----------------------------------------------------

CORES = """
import threading
def thread_cpu():
    ticks = os.sysconf("SC_CLK_TCK")
    out = {}
    for tid in os.listdir("/proc/self/task"):
        with open(f"/proc/self/task/{tid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        out[int(tid)] = (int(fields[11]) + int(fields[12])) / ticks
    return out
rng = np.random.default_rng(1)
d = rng.normal(size=(chunk, 3))
# 12 chunks: a CPU time of the pool well over the 0.1 s the test needs to
# tell (4 chunks took 0.07 to 0.27 s once the rows were read in place).
points = np.tile(d / np.linalg.norm(d, axis=1, keepdims=True) * 3.0, (12, 1))
solver.solve(points[:chunk], light)
me = threading.get_native_id()
a = thread_cpu()
solver.solve(points, light)
b = thread_cpu()
print(b[me] - a.get(me, 0.0), sum(b[k] - a.get(k, 0.0) for k in b if k != me))
"""


def test_the_cpu_backend_works_on_the_pool_not_the_calling_thread():
    """With two worker threads, the calling thread's share of the CPU time
    of a CPU solve bounds how many cores the solve can keep busy (Amdahl):
    a share s gives at most 2 / (1 + s) cores. CPU time, unlike wall time,
    does not depend on what else the machine runs. Measured on this 2-core
    machine: 0.61 when only the reflection solver ran on the pool (1.2 cores
    at best), 0.06 with every per-receiver pass there (1.9)."""
    env = {**os.environ, "RAYON_NUM_THREADS": "2"}
    p = subprocess.run([sys.executable, "-c", CHILD_PRELUDE + CORES, "cpu", "f64"], env=env,
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    caller, pool = map(float, p.stdout.split())
    share = caller / (caller + pool)
    assert pool > 0.1, "too short to tell"
    assert share < 0.25, f"the calling thread did {share:.0%} of the work"
