"""What a Solver keeps and offers: its device across solves and renders,
the GPU root finders of `alhazen solve --solver`, and arrays read in place."""

from __future__ import annotations

import re

import numpy as np
import pytest

import alhazen
from conftest import cli_solve, run_cli, same_bits, scattered_points
from test_render import SCENE

SPHERE = ((0.5, -1.25, 2.0), 1.75)
LIGHT = (3.0, 1.0, 7.5)


def cli_solve_with(cli, tmp_path, points, solver_name):
    """`alhazen solve --backend gpu --solver NAME` on `points`."""
    src, out = tmp_path / "points.npy", tmp_path / "out.npz"
    np.save(src, points)
    sphere = ",".join(map(repr, map(float, [*SPHERE[0], SPHERE[1]])))
    p = run_cli(cli, "solve", "--light", ",".join(map(repr, LIGHT)), "--sphere", sphere,
                "--points", str(src), "--out", str(out), "--backend", "gpu", "--solver", solver_name)
    assert p.returncode == 0, p.stderr
    with np.load(out) as z:
        return z["normal"], z["status"]


@pytest.mark.parametrize("name", ["robust", "newton-3", "closed-form"])
def test_solver_is_the_clis_solver_bit_for_bit(cli, tmp_path, gpu_solver, name):
    points = scattered_points(3000, seed=13, centre=SPHERE[0], radius=SPHERE[1]).astype(np.float32)
    normal, status = gpu_solver.solve(points, LIGHT, sphere=SPHERE, solver=name)
    n_cli, s_cli = cli_solve_with(cli, tmp_path, points, name)
    assert same_bits(normal, n_cli) and same_bits(status, s_cli)
    assert set(np.unique(status)) == {0, 1, 2}


def test_root_finders_differ(gpu_solver):
    """The keyword reaches the kernel: one Newton step is not the robust
    method's convergence."""
    points = scattered_points(3000, seed=13, centre=SPHERE[0], radius=SPHERE[1]).astype(np.float32)
    robust, s1 = gpu_solver.solve(points, LIGHT, sphere=SPHERE)
    one_step, s2 = gpu_solver.solve(points, LIGHT, sphere=SPHERE, solver="newton-1")
    default, _ = gpu_solver.solve(points, LIGHT, sphere=SPHERE, solver=None)
    assert same_bits(robust, default) and same_bits(s1, s2)
    assert not same_bits(robust, one_step)


@pytest.mark.parametrize("name", ["newton", "newton-17", "Robust", ""])
def test_an_unknown_solver_lists_the_choices(gpu_solver, name):
    with pytest.raises(ValueError, match=re.escape(f"solver: unknown solver '{name}': robust, newton-1")) as e:
        gpu_solver.solve([[2.0, 0.0, 2.0]], (0, 0, 3), solver=name)
    assert "closed-form" in str(e.value)


def test_the_benchmark_variant_is_refused(cpu_solver):
    with pytest.raises(ValueError, match="solver: .*store-only is a benchmark variant"):
        cpu_solver.solve([[2.0, 0.0, 2.0]], (0, 0, 3), solver="store-only")


def test_a_solver_on_the_cpu_backend_is_refused(cpu_solver):
    with pytest.raises(ValueError, match='applies to the GPU kernel; backend="cpu" always runs the f64 reference'):
        cpu_solver.solve([[2.0, 0.0, 2.0]], (0, 0, 3), solver="newton-3")
    with pytest.raises(ValueError, match="applies to the GPU kernel"):
        alhazen.solve([[2.0, 0.0, 2.0]], (0, 0, 3), backend="cpu", solver="robust")


def test_a_solver_on_auto_resolved_to_the_cpu_changes_nothing(gpu_solver, cpu_solver):
    if ", Cpu" not in gpu_solver.adapter:
        pytest.skip("auto takes a hardware GPU here")
    with pytest.warns(RuntimeWarning, match="software one"):
        auto = alhazen.Solver(backend="auto")
    points = scattered_points(500, seed=2)
    normal, status = auto.solve(points, LIGHT, solver="newton-3")
    ref_n, ref_s = cpu_solver.solve(points, LIGHT)
    assert same_bits(normal, ref_n) and same_bits(status, ref_s)


def test_a_solver_that_is_not_a_str_is_a_type_error(cpu_solver):
    with pytest.raises(TypeError, match="solver: expected a str, got int 3"):
        cpu_solver.solve([[2.0, 0.0, 2.0]], (0, 0, 3), solver=3)


def test_layouts_and_dtypes_give_the_same_bits(solver):
    """A C-contiguous array is read in place, others through a chunk copy:
    the same receivers give the same bits either way."""
    base = scattered_points(5000, seed=4)
    for dtype in (np.float32, np.float64):
        c = np.ascontiguousarray(base.astype(dtype))
        ref_n, ref_s = solver.solve(c, LIGHT)
        for other in (np.asfortranarray(c), np.repeat(c, 2, axis=0)[::2], c[::-1][::-1].copy(order="F")):
            assert not other.flags.c_contiguous or other is c
            n, s = solver.solve(other, LIGHT)
            assert same_bits(n, ref_n) and same_bits(s, ref_s)
        # The input is only read.
        assert same_bits(c, np.ascontiguousarray(base.astype(dtype)))


def test_render_on_a_solver_keeps_its_device(gpu_solver, cli, tmp_path):
    """Solver.render runs on the Solver's GPU: the kernels it compiles stay
    in that device's cache, and a second render compiles nothing."""
    before = gpu_solver._native._compiled_kernels
    first = gpu_solver.render(text=SCENE)
    compiled = gpu_solver._native._compiled_kernels
    # This test alone renders on the session's Solver: the grid kernels are new.
    assert compiled > before
    second = gpu_solver.render(text=SCENE)
    assert gpu_solver._native._compiled_kernels == compiled
    fresh = alhazen.render(text=SCENE, backend="gpu")
    for key in ("wall", "env"):
        for name, array in fresh[key].items():
            assert same_bits(first[key][name], array), (key, name)
            assert same_bits(second[key][name], array), (key, name)
    # Solves share the device too.
    gpu_solver.solve([[2.0, 0.0, 2.0]], (0, 0, 3))
    assert gpu_solver._native._compiled_kernels >= compiled


def test_render_on_a_cpu_solver_is_the_cpu_render(cpu_solver):
    ours = cpu_solver.render(text=SCENE)
    theirs = alhazen.render(text=SCENE, backend="cpu")
    assert ours["summary"]["backend"] == theirs["summary"]["backend"]
    for key in ("wall", "env"):
        for name, array in theirs[key].items():
            assert same_bits(ours[key][name], array), (key, name)


def test_the_last_solves_kernel_time(gpu_solver, cpu_solver):
    """What python/bench.py divides a solve's wall time by: the GPU
    kernel's own time in the last solve; none on the CPU."""
    points = scattered_points(200_000, seed=6).astype(np.float32)
    gpu_solver.solve(points, LIGHT)
    kernel = gpu_solver._native._last_kernel_s
    if kernel is not None:  # None without timestamp queries
        assert 0 < kernel < 60
    cpu_solver.solve(points, LIGHT)
    assert cpu_solver._native._last_kernel_s is None


def test_a_failed_solve_leaves_no_kernel_time(gpu_solver):
    """A solve that fails does not leave the kernel time of the one before
    it for python/bench.py to divide by."""
    points = scattered_points(200_000, seed=7).astype(np.float32)
    gpu_solver.solve(points, LIGHT)
    before = gpu_solver._native._last_kernel_s
    if before is None:
        pytest.skip("the adapter has no timestamp queries: no kernel time to leave behind")
    points[123] = np.nan
    with pytest.raises(ValueError, match="points"):
        gpu_solver.solve(points, LIGHT)
    assert gpu_solver._native._last_kernel_s is None, before


def test_render_on_a_solver_writes_into_out(cpu_solver, tmp_path):
    result = cpu_solver.render(text=SCENE, out=tmp_path / "maps")
    written = sorted(p.name for p in (tmp_path / "maps").iterdir())
    assert "summary.json" in written and "wall.npz" in written
    assert any(name.endswith(".png") for name in written)
    assert result["summary"]["out_dir"]
