"""python/examples/dask_solve.py: 4M receivers from zarr, solved by two
dask worker processes (each with its own GPU Solver), bit for bit one
Solver.solve; receivers already in the store are solved as they are and
never written over."""

from __future__ import annotations

import importlib.util
import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO

EXAMPLE = REPO / "python/examples/dask_solve.py"


def need_dask():
    missing = [m for m in ("dask", "distributed", "zarr") if importlib.util.find_spec(m) is None]
    if missing:
        pytest.fail(f"the dask example needs {', '.join(missing)}: pip install dask distributed zarr",
                    pytrace=False)


def run(*args):
    return subprocess.run([sys.executable, str(EXAMPLE), *args], capture_output=True, text=True,
                          timeout=300)


def test_dask_on_two_gpu_workers_is_one_solve_bit_for_bit(gpu_solver, tmp_path):
    need_dask()
    p = run("--generate", "4000000", "--workers", "2", "--backend", "gpu", "--store", str(tmp_path))
    assert p.returncode == 0, p.stderr
    assert "4000000 receivers on 2 workers (gpu)" in p.stdout, p.stdout
    assert "bit for bit one Solver.solve: 4000000 receivers" in p.stdout, p.stdout
    assert not p.stderr
    # The example wrote where it was told: the input and both outputs.
    assert sorted(d.name for d in tmp_path.iterdir()) == ["normal.zarr", "points.zarr", "status.zarr"]


def test_dask_solves_the_stored_receivers_and_leaves_them_as_they_are(tmp_path):
    need_dask()
    import zarr

    rng = np.random.default_rng(3)
    mine = rng.uniform(-4.0, 4.0, size=(1000, 3))
    zarr.create_array(store=str(tmp_path / "points.zarr"), shape=mine.shape, chunks=(300, 3),
                      dtype="float64")[:] = mine
    p = run("--workers", "1", "--backend", "cpu", "--store", str(tmp_path))
    assert p.returncode == 0, p.stderr
    # n and the chunks are the store's own.
    assert "1000 receivers on 1 workers (cpu)" in p.stdout, p.stdout
    assert "bit for bit one Solver.solve: 1000 receivers" in p.stdout, p.stdout
    assert zarr.open_array(str(tmp_path / "normal.zarr"), mode="r").chunks == (300, 3)
    refused = run("--generate", "10", "--workers", "1", "--backend", "cpu", "--store", str(tmp_path))
    assert refused.returncode != 0
    assert "points.zarr exists" in refused.stderr, refused.stderr
    kept = np.asarray(zarr.open_array(str(tmp_path / "points.zarr"), mode="r")[:])
    assert kept.dtype == mine.dtype and np.array_equal(kept.view(np.uint64), mine.view(np.uint64))


def test_dask_needs_receivers_in_a_given_store(tmp_path):
    need_dask()
    p = run("--workers", "1", "--backend", "cpu", "--store", str(tmp_path))
    assert p.returncode != 0
    assert "no such array" in p.stderr and "--generate N" in p.stderr, p.stderr
    assert list(tmp_path.iterdir()) == []
