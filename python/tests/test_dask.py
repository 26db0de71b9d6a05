"""python/examples/dask_solve.py: 4M receivers from zarr, solved by two
dask worker processes (each with its own GPU Solver), bit for bit one
Solver.solve."""

from __future__ import annotations

import importlib.util
import subprocess
import sys

import pytest

from conftest import REPO

EXAMPLE = REPO / "python/examples/dask_solve.py"


def test_dask_on_two_gpu_workers_is_one_solve_bit_for_bit(gpu_solver, tmp_path):
    missing = [m for m in ("dask", "distributed", "zarr") if importlib.util.find_spec(m) is None]
    if missing:
        pytest.fail(f"the dask example needs {', '.join(missing)}: pip install dask distributed zarr",
                    pytrace=False)
    p = subprocess.run(
        [sys.executable, str(EXAMPLE), "--n", "4000000", "--workers", "2", "--backend", "gpu",
         "--store", str(tmp_path)],
        capture_output=True, text=True, timeout=300,
    )
    assert p.returncode == 0, p.stderr
    assert "4000000 receivers on 2 workers (gpu)" in p.stdout, p.stdout
    assert "bit for bit one Solver.solve: 4000000 receivers" in p.stdout, p.stdout
    assert not p.stderr
    # The example wrote where it was told: the input and both outputs.
    assert sorted(d.name for d in tmp_path.iterdir()) == ["normal.zarr", "points.zarr", "status.zarr"]
