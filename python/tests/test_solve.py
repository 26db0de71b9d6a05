"""alhazen.solve and alhazen.Solver: agreement with `alhazen solve`, the
reflection law in numpy, dtypes and orders, n = 0, memory, the GIL."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

import alhazen
from conftest import cli_solve, same_bits, scattered_points

SPHERE = ((0.5, -1.25, 2.0), 1.75)
POINT_LIGHT = (3.0, 1.0, 7.5)
DIRECTION = (-0.3, 0.4, 0.8)
CASES = [
    pytest.param(POINT_LIGHT, False, id="point"),
    pytest.param(DIRECTION, True, id="directional"),
]


def expected_dtype(backend: str) -> np.dtype:
    return np.dtype(np.float32 if backend == "gpu" else np.float64)


@pytest.mark.parametrize("light,directional", CASES)
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_agrees_with_cli_bit_for_bit(cli, tmp_path, solver, backend, light, directional, dtype):
    points = scattered_points(3000, seed=7, centre=SPHERE[0], radius=SPHERE[1]).astype(dtype)
    normal, status = solver.solve(points, light, sphere=SPHERE, directional=directional)
    n_cli, s_cli = cli_solve(cli, tmp_path, points, light, sphere=SPHERE,
                             directional=directional, backend=backend)
    assert normal.dtype == expected_dtype(backend) and status.dtype == np.uint8
    assert same_bits(normal, n_cli)
    assert same_bits(status, s_cli)
    # The test can fail: all three statuses occur.
    assert set(np.unique(status)) == {0, 1, 2}


def test_module_solve_is_a_solver_solve(cli, tmp_path, backend):
    points = scattered_points(500, seed=3)
    normal, status = alhazen.solve(points, (0, 0, 3), backend=backend)
    n_cli, s_cli = cli_solve(cli, tmp_path, points, (0, 0, 3), backend=backend)
    assert same_bits(normal, n_cli) and same_bits(status, s_cli)


def test_cpu_f64_is_the_reference(cli, tmp_path, cpu_solver):
    points = scattered_points(1000, seed=5)
    for precision in ("f32", "f64"):
        normal, status = cpu_solver.solve(points, POINT_LIGHT, precision=precision)
        assert normal.dtype == np.float64
        n_cli, s_cli = cli_solve(cli, tmp_path, points, POINT_LIGHT, backend="cpu")
        assert same_bits(normal, n_cli) and same_bits(status, s_cli)


def test_gpu_f64_is_the_cli_f64_end_to_end(cli, tmp_path, gpu_solver):
    # An Earth-sized sphere, where f32 receivers would be off by metres.
    sphere = ((0.0, 0.0, 0.0), 6.371e6)
    rng = np.random.default_rng(11)
    d = rng.standard_normal((2000, 3))
    points = d / np.linalg.norm(d, axis=1, keepdims=True) * (6.371e6 + rng.uniform(1, 1e5, (2000, 1)))
    light = (0.0, 1.0e7, 2.4e7)
    normal, status = gpu_solver.solve(points, light, sphere=sphere, precision="f64")
    assert normal.dtype == np.float64 and status.dtype == np.uint8
    n_cli, s_cli = cli_solve(cli, tmp_path, points, light, sphere=sphere, precision="f64")
    assert same_bits(normal, n_cli) and same_bits(status, s_cli)
    lit = status == 0
    assert lit.sum() > 100
    assert np.abs(np.linalg.norm(normal[lit], axis=1) - 1).max() <= 4 * np.finfo(np.float64).eps


def reflection_residuals(points, normal, status, light, sphere, directional):
    """Independent check of the reflection law at the lit receivers, in
    numpy: |cos θin − cos θout| (the angles of incidence and reflection) and
    |N · (in × out)| (N coplanar with the rays to L and S).

    A tilt δ of N moves P by Rδ, which turns the ray to a receiver (or a
    light) at distance d from P by about Rδ/d: both residuals are scaled by
    d/(d + R) of the nearer of the two, so that they measure N's error
    whatever the distance. Returns (lit, N, law, coplanar)."""
    c, r = np.asarray(sphere[0], dtype=np.float64), float(sphere[1])
    lit = status == 0
    n = normal[lit].astype(np.float64)
    p = c + r * n
    s = points[lit].astype(np.float64)
    if directional:
        w_in = np.broadcast_to(np.asarray(light, float) / np.linalg.norm(light), p.shape)
        d_in = np.full(len(p), np.inf)
    else:
        w_in = np.asarray(light, float) - p
        d_in = np.linalg.norm(w_in, axis=1)
        w_in = w_in / d_in[:, None]
    w_out = s - p
    d_out = np.linalg.norm(w_out, axis=1)
    w_out = w_out / d_out[:, None]
    d = np.minimum(d_in, d_out)
    scale = d / (d + r)
    cos_in = np.einsum("ij,ij->i", w_in, n)
    cos_out = np.einsum("ij,ij->i", w_out, n)
    assert np.all(cos_in > 0) and np.all(cos_out > 0), "a ray leaves from the dark side"
    law = np.abs(cos_in - cos_out) * scale
    coplanar = np.abs(np.einsum("ij,ij->i", n, np.cross(w_in, w_out))) * scale
    return lit, n, law, coplanar


# Bounds at the measured level with a margin: on lavapipe the worst of
# these 20 000 scattered receivers was 5.8e-7 (f32 kernel, coplanarity
# 1.1e-7) and 2.4e-14 (the f64 reference, coplanarity 3.3e-16).
LAW_BOUND = {"gpu": 2e-6, "cpu": 1e-13}


@pytest.mark.parametrize("light,directional", CASES)
def test_reflection_law_in_numpy(solver, backend, light, directional):
    points = scattered_points(20000, seed=11, centre=SPHERE[0], radius=SPHERE[1])
    normal, status = solver.solve(points, light, sphere=SPHERE, directional=directional)
    lit, n, law, coplanar = reflection_residuals(points, normal, status, light, SPHERE, directional)
    assert lit.sum() > 5000
    worst = max(law.max(), coplanar.max())
    assert worst < LAW_BOUND[backend], worst
    # Contracts: unit normals where lit, NaN exactly where not.
    eps = np.finfo(normal.dtype).eps
    assert np.max(np.abs(np.linalg.norm(n, axis=1) - 1)) < 8 * eps
    assert np.all(np.isnan(normal[~lit]))
    assert not np.any(np.isnan(normal[lit]))
    assert set(np.unique(status)) <= {0, 1, 2}


def test_reflection_law_check_can_fail(cpu_solver):
    """The numpy check rejects a normal turned by 1e-5 rad in the plane of
    S and L (the law), or out of it (coplanarity)."""
    points = scattered_points(2000, seed=2)
    normal, status = cpu_solver.solve(points, POINT_LIGHT)
    lit = status == 0
    p = normal[lit]
    out_of_plane = np.cross(np.asarray(POINT_LIGHT) - p, points[lit] - p)
    out_of_plane /= np.linalg.norm(out_of_plane, axis=1, keepdims=True)
    in_plane = np.cross(out_of_plane, p)
    for turn, which in ((in_plane, 0), (out_of_plane, 1)):
        bad = normal.copy()
        bad[lit] += 1e-5 * turn
        bad /= np.linalg.norm(bad, axis=1, keepdims=True)
        residuals = reflection_residuals(points, bad, status, POINT_LIGHT, ((0, 0, 0), 1.0), False)
        assert np.median(residuals[2 + which]) > LAW_BOUND["gpu"]


def layouts(points: np.ndarray):
    yield "f64 C", np.ascontiguousarray(points)
    yield "f64 F", np.asfortranarray(points)
    yield "f64 strided", np.repeat(points, 2, axis=0)[::2]
    yield "f64 big-endian", points.astype(">f8")
    yield "list", points.tolist()
    yield "tuple rows", [tuple(r) for r in points]


def test_dtypes_and_orders(solver, backend):
    points = scattered_points(700, seed=13)
    base_n, base_s = solver.solve(points, POINT_LIGHT)
    for name, p in layouts(points):
        n, s = solver.solve(p, POINT_LIGHT)
        assert same_bits(n, base_n), name
        assert same_bits(s, base_s), name
        assert n.flags.c_contiguous and s.shape == (len(points),)
    p32 = points.astype(np.float32)
    n32, s32 = solver.solve(p32, POINT_LIGHT)
    assert n32.dtype == expected_dtype(backend)
    # float32 receivers widen exactly, so they solve as their float64 copy.
    for name, p in [("f32 C", p32), ("f32 F", np.asfortranarray(p32)),
                    ("f32 strided", np.repeat(p32, 3, axis=0)[1::3]),
                    ("f32 big-endian", p32.astype(">f4")), ("f32 as f64", p32.astype(np.float64))]:
        n, s = solver.solve(p, POINT_LIGHT)
        assert same_bits(n, n32), name
        assert same_bits(s, s32), name


def test_more_rows_than_a_chunk(cpu_solver):
    """Rows past the first chunk land where they belong."""
    chunk = alhazen._alhazen.CHUNK_ROWS
    points = scattered_points(chunk + 1000, seed=17)
    n, s = cpu_solver.solve(points, POINT_LIGHT)
    tail_n, tail_s = cpu_solver.solve(points[chunk - 10:], POINT_LIGHT)
    assert same_bits(n[chunk - 10:], tail_n) and same_bits(s[chunk - 10:], tail_s)


def test_gpu_more_rows_than_a_chunk(gpu_solver):
    chunk = alhazen._alhazen.CHUNK_ROWS
    points = scattered_points(chunk + 1000, seed=19).astype(np.float32)
    n, s = gpu_solver.solve(points, POINT_LIGHT)
    tail_n, tail_s = gpu_solver.solve(points[chunk - 10:], POINT_LIGHT)
    assert same_bits(n[chunk - 10:], tail_n) and same_bits(s[chunk - 10:], tail_s)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_no_points(cli, tmp_path, solver, backend, dtype):
    empty = np.empty((0, 3), dtype=dtype)
    n, s = solver.solve(empty, POINT_LIGHT)
    assert n.shape == (0, 3) and n.dtype == expected_dtype(backend)
    assert s.shape == (0,) and s.dtype == np.uint8
    n_cli, s_cli = cli_solve(cli, tmp_path, empty, POINT_LIGHT, backend=backend)
    assert same_bits(n, n_cli) and same_bits(s, s_cli)


def rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


def test_solver_reused_100_times_without_growth(solver):
    points = scattered_points(100_000, seed=23).astype(np.float32)
    first = solver.solve(points, POINT_LIGHT)
    for _ in range(10):
        solver.solve(points, POINT_LIGHT)
    before = rss_bytes()
    for _ in range(100):
        n, s = solver.solve(points, POINT_LIGHT)
    growth = rss_bytes() - before
    assert same_bits(n, first[0]) and same_bits(s, first[1])
    # Measured on lavapipe: 0.0 MiB (GPU) and 0.01 MiB (CPU). One call's
    # outputs are 1.3 MB (float32) or 2.5 MB (float64): 100 calls that kept
    # them, or a copy of the input, would grow by 100 MB or more.
    assert growth < 4 * 2**20, f"RSS grew by {growth / 2**20:.1f} MiB over 100 calls"


def test_gil_is_released(cpu_solver):
    """Another Python thread runs while a solve is in progress."""
    # Large enough that the solve lasts well over 0.1 s on two cores.
    points = scattered_points(8_000_000, seed=29)
    ticks: list[float] = []
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=spin)
    t.start()
    time.sleep(0.05)
    start = time.perf_counter()
    cpu_solver.solve(points, POINT_LIGHT)
    end = time.perf_counter()
    stop.set()
    t.join()
    during = [x for x in ticks if start + 0.02 < x < end - 0.02]
    assert end - start > 0.1, "the solve was too short to tell"
    assert len(during) >= 3, f"{len(during)} ticks in a {end - start:.2f} s solve"


def test_solver_properties(gpu_solver, cpu_solver):
    assert isinstance(gpu_solver.adapter, str) and "Vulkan" in gpu_solver.adapter
    assert gpu_solver.backend == "gpu"
    assert cpu_solver.adapter == "cpu" and cpu_solver.backend == "cpu"
    assert "Solver" in repr(gpu_solver)


def test_auto_takes_a_hardware_gpu_and_the_cpu_over_a_software_one(gpu_solver):
    # The adapter's description ends with its device type, e.g. "(Vulkan, Cpu, ...)".
    if ", Cpu" in gpu_solver.adapter:
        with pytest.warns(RuntimeWarning, match="software one"):
            assert alhazen.Solver(backend="auto").backend == "cpu"
    else:
        assert alhazen.Solver(backend="auto").backend == "gpu"
