"""Shared fixtures: the GPU solver, the CLI binary, and helpers."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import alhazen

REPO = Path(__file__).resolve().parents[2]

INSTALL_HINT = (
    "the GPU tests need a Vulkan adapter: install Mesa's lavapipe "
    "(`apt-get install libvulkan1 mesa-vulkan-drivers`), or set "
    "ALHAZEN_SKIP_GPU_TESTS=1 to skip them"
)


def skip_gpu() -> bool:
    return os.environ.get("ALHAZEN_SKIP_GPU_TESTS") == "1"


@pytest.fixture(scope="session")
def gpu_solver() -> alhazen.Solver:
    """One GPU Solver for the session; fails with the install hint without one."""
    if skip_gpu():
        pytest.skip("ALHAZEN_SKIP_GPU_TESTS=1: skipping a GPU test")
    try:
        solver = alhazen.Solver(backend="gpu")
    except RuntimeError as e:
        pytest.fail(f"{e}\n{INSTALL_HINT}", pytrace=False)
    if "WGPU_BACKEND" not in os.environ and "Vulkan" not in solver.adapter:
        pytest.fail(f"expected a Vulkan adapter, got {solver.adapter}\n{INSTALL_HINT}", pytrace=False)
    return solver


@pytest.fixture(scope="session")
def cpu_solver() -> alhazen.Solver:
    return alhazen.Solver(backend="cpu")


@pytest.fixture(params=["cpu", "gpu"])
def backend(request: pytest.FixtureRequest) -> str:
    """Both backends; the GPU one skips only with ALHAZEN_SKIP_GPU_TESTS=1."""
    if request.param == "gpu":
        request.getfixturevalue("gpu_solver")
    return request.param


@pytest.fixture
def solver(backend: str, request: pytest.FixtureRequest) -> alhazen.Solver:
    return request.getfixturevalue(f"{backend}_solver")


@pytest.fixture(scope="session")
def cli() -> Path:
    """The `alhazen` binary: $ALHAZEN_BIN, else target/release or target/debug."""
    env = os.environ.get("ALHAZEN_BIN")
    candidates = [Path(env)] if env else [REPO / "target/release/alhazen", REPO / "target/debug/alhazen"]
    for c in candidates:
        if c.is_file():
            return c
    pytest.fail(
        f"no alhazen binary at {', '.join(map(str, candidates))}: run `cargo build --release` "
        "at the repository root, or set ALHAZEN_BIN",
        pytrace=False,
    )


def run_cli(cli: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(cli), *args], capture_output=True, text=True, timeout=300)


def cli_solve(cli: Path, tmp: Path, points: np.ndarray, light, *, sphere=None,
              directional=False, backend="gpu", precision="f32") -> tuple[np.ndarray, np.ndarray]:
    """`alhazen solve` on `points` saved as .npy; the .npz read back."""
    src, out = tmp / "points.npy", tmp / "out.npz"
    np.save(src, points)
    args = ["solve", "--light", ",".join(map(repr, map(float, light))), "--points", str(src),
            "--out", str(out), "--backend", backend, "--precision", precision]
    if sphere is not None:
        (c, r) = sphere
        args += ["--sphere", ",".join(map(repr, map(float, [*c, r])))]
    if directional:
        args.append("--directional")
    p = run_cli(cli, *args)
    assert p.returncode == 0, p.stderr
    with np.load(out) as z:
        return z["normal"], z["status"]


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal dtype, shape and every bit (NaN payloads included)."""
    if a.dtype != b.dtype or a.shape != b.shape:
        return False
    view = {4: np.uint32, 8: np.uint64, 1: np.uint8}[a.dtype.itemsize]
    return bool(np.array_equal(np.ascontiguousarray(a).view(view), np.ascontiguousarray(b).view(view)))


def scattered_points(n: int, seed: int = 1, centre=(0.0, 0.0, 0.0), radius: float = 1.0) -> np.ndarray:
    """Receivers around a sphere: lit, shadowed and inside ones, float64."""
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    r = rng.uniform(0.5, 6.0, size=(n, 1))
    return np.asarray(centre) + radius * r * d
