"""Every bad input raises ValueError with the message `alhazen solve` gives
(the CLI names the file where Python names the argument `points`)."""

from __future__ import annotations

import numpy as np
import pytest

import alhazen
from conftest import cli_solve, run_cli, same_bits

GOOD = np.array([[2.0, 0.0, 2.0], [0.0, 0.0, -3.0]])


def nan_at(row: int, col: int, value: float, n: int = 5) -> np.ndarray:
    p = np.tile([2.0, 0.0, 2.0], (n, 1))
    p[row, col] = value
    return p


# (id, points, light, sphere, directional)
BAD_POINTS = [
    ("shape (4, 2)", np.zeros((4, 2)), (0, 0, 3), None, False),
    ("shape (3,)", np.zeros(3), (0, 0, 3), None, False),
    ("shape (2, 3, 1)", np.zeros((2, 3, 1)), (0, 0, 3), None, False),
    ("shape (0,)", np.zeros(0), (0, 0, 3), None, False),
    ("NaN row 3", nan_at(3, 0, np.nan), (0, 0, 3), None, False),
    ("inf row 0", nan_at(0, 2, np.inf), (0, 0, 3), None, False),
    ("-inf row 4 float32", nan_at(4, 1, -np.inf).astype(np.float32), (0, 0, 3), None, False),
    ("NaN in a late row of a long input", nan_at(1_100_000, 1, np.nan, n=1_200_000), (0, 0, 3), None, False),
    ("int64 dtype", np.zeros((4, 3), dtype=np.int64), (0, 0, 3), None, False),
    ("float16 dtype", np.zeros((4, 3), dtype=np.float16), (0, 0, 3), None, False),
    ("light inside the sphere", GOOD, (0.5, 0, 0), None, False),
    ("light on the sphere", GOOD, (0, 1, 0), None, False),
    ("light inside a world sphere", GOOD, (10, 0, 1), ((10, 0, 0), 2.0), False),
    ("light too far for f32", GOOD, (1e300, 0, 0), None, False),
    ("zero direction", GOOD, (0, 0, 0), None, True),
]


@pytest.mark.parametrize("points,light,sphere,directional",
                         [pytest.param(*c[1:], id=c[0]) for c in BAD_POINTS])
def test_bad_input_message_is_the_cli_message(cli, tmp_path, points, light, sphere, directional):
    kw = {"directional": directional, "backend": "cpu"}
    if sphere is not None:
        kw["sphere"] = sphere
    with pytest.raises(ValueError) as e:
        alhazen.solve(points, light, **kw)
    src = tmp_path / "in.npy"
    np.save(src, points)
    args = ["solve", "--light", ",".join(map(repr, map(float, light))), "--points", str(src),
            "--out", str(tmp_path / "out.npz"), "--backend", "cpu"]
    if sphere is not None:
        args += ["--sphere", ",".join(map(repr, map(float, [*sphere[0], sphere[1]])))]
    if directional:
        args.append("--directional")
    p = run_cli(cli, *args)
    assert p.returncode == 2, p.stderr
    expected = p.stderr.strip().removeprefix("error: ").replace(str(src), "points")
    assert str(e.value) == expected


def test_beyond_1e30_radii_the_cpu_solves_and_the_f32_gpu_refuses_as_the_cli(cli, tmp_path, gpu_solver):
    """The f64 backends take receivers at any finite distance; the f32 kernel's
    range (1e30 radii) is its own, with the CLI's message."""
    points = np.array([[2.0, 0, 2], [0, 0, 5], [1e31, 0, 0]])
    normal, status = alhazen.solve(points, (0, 0, 3), backend="cpu")
    expected_normal, expected_status = cli_solve(cli, tmp_path, points, (0, 0, 3), backend="cpu")
    assert np.array_equal(status, expected_status)
    assert same_bits(normal, expected_normal)
    with pytest.raises(ValueError) as e:
        gpu_solver.solve(points, (0, 0, 3))
    src = tmp_path / "far.npy"
    np.save(src, points)
    p = run_cli(cli, "solve", "--light", "0,0,3", "--points", str(src), "--out", str(tmp_path / "o.npz"))
    assert p.returncode == 2, p.stderr
    assert str(e.value) == p.stderr.strip().removeprefix("error: ").replace(str(src), "points")


@pytest.mark.parametrize("radius", [0.0, -1.0])
def test_bad_radius(cli, tmp_path, radius):
    """R <= 0: the CLI rejects it while parsing --sphere, with the library's
    message inside clap's."""
    with pytest.raises(ValueError) as e:
        alhazen.solve(GOOD, (0, 0, 3), sphere=((0, 0, 0), radius), backend="cpu")
    np.save(tmp_path / "in.npy", GOOD)
    p = run_cli(cli, "solve", "--light", "0,0,3", "--sphere", f"0,0,0,{radius}",
                "--points", str(tmp_path / "in.npy"), "--out", str(tmp_path / "o.npz"))
    assert p.returncode == 2
    assert str(e.value) == f"invalid input: sphere radius {radius:g} must be finite and > 0"
    assert str(e.value) in p.stderr


def test_non_finite_light_and_sphere():
    for kw, message in [
        ({"sphere": ((0, np.nan, 0), 1.0)}, "invalid input: sphere centre (0, NaN, 0) is not finite"),
        ({"sphere": ((0, 0, 0), np.inf)}, "invalid input: sphere radius inf must be finite and > 0"),
    ]:
        with pytest.raises(ValueError, match=None) as e:
            alhazen.solve(GOOD, (0, 0, 3), backend="cpu", **kw)
        assert str(e.value) == message
    with pytest.raises(ValueError, match="light position .* is not finite"):
        alhazen.solve(GOOD, (np.nan, 0, 3), backend="cpu")
    with pytest.raises(ValueError, match="light direction .* is not finite"):
        alhazen.solve(GOOD, (np.inf, 0, 3), directional=True, backend="cpu")


def test_malformed_arguments():
    with pytest.raises(ValueError, match="light: expected 3 numbers, got 2"):
        alhazen.solve(GOOD, (0, 3), backend="cpu")
    with pytest.raises(ValueError, match="sphere centre: expected 3 numbers"):
        alhazen.solve(GOOD, (0, 0, 3), sphere=((0, 0), 1.0), backend="cpu")
    with pytest.raises(ValueError, match="points: expected an array of shape"):
        alhazen.solve([[1, 2, 3], [1, 2]], (0, 0, 3), backend="cpu")
    with pytest.raises(ValueError, match="unknown backend 'tpu': gpu, cpu or auto"):
        alhazen.solve(GOOD, (0, 0, 3), backend="tpu")
    with pytest.raises(ValueError, match='precision must be "f32" or "f64"'):
        alhazen.solve(GOOD, (0, 0, 3), backend="cpu", precision="f16")
    with pytest.raises(TypeError):
        alhazen.solve(GOOD, (0, 0, 3), ((0, 0, 0), 1.0))  # sphere is keyword-only




def test_no_gpu_raises_runtime_error_with_the_hint(monkeypatch):
    """An adapter of a backend that is not there: RuntimeError with the hint."""
    monkeypatch.setenv("WGPU_BACKEND", "dx12")
    with pytest.raises(RuntimeError, match="apt-get install libvulkan1 mesa-vulkan-drivers"):
        alhazen.Solver(backend="gpu")
    with pytest.warns(RuntimeWarning, match="falling back to the CPU reference"):
        assert alhazen.Solver(backend="auto").backend == "cpu"
