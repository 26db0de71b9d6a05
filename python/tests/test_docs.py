"""What the documentation says is what the package does: the version, the
docstrings' dtypes and statuses, the examples."""

from __future__ import annotations

import importlib.metadata
import pydoc
import re
import subprocess
import sys
import tomllib

import numpy as np
import pytest

import alhazen
from conftest import REPO

DOCUMENTED = (alhazen.solve, alhazen.Solver, alhazen.Solver.solve, alhazen.Solver.render, alhazen.render)


def test_version_is_the_package_metadata_and_the_crate():
    assert alhazen.__version__ == importlib.metadata.version("alhazen-reflection")
    assert alhazen.__version__ == alhazen._alhazen.__version__
    with open(REPO / "Cargo.toml", "rb") as f:
        assert alhazen.__version__ == tomllib.load(f)["package"]["version"]


def test_help_has_raises_sections_and_the_surface():
    for f in DOCUMENTED:
        assert f.__doc__ and "Raises" in f.__doc__, f
        assert "--backend" not in f.__doc__, f
        pydoc.render_doc(f)
    for f in (alhazen.solve, alhazen.Solver.solve, alhazen.render):
        assert "surface" in f.__doc__, f
    solve_doc = alhazen.Solver.solve.__doc__
    assert 'float32 from the GPU with ``precision="f32"``' in solve_doc
    assert "float64 otherwise" in solve_doc
    assert "from the GPU in f32" in alhazen.render.__doc__


@pytest.mark.parametrize("precision", ["f32", "f64"])
def test_the_documented_dtypes(solver, backend, precision):
    normal, status = solver.solve([[2.0, 0.0, 2.0]], (0, 0, 3), precision=precision)
    documented = np.float32 if backend == "gpu" and precision == "f32" else np.float64
    assert normal.dtype == documented and status.dtype == np.uint8


@pytest.mark.parametrize("precision", ["f32", "f64"])
def test_a_receiver_on_the_surface_is_inside(solver, precision):
    """Status 2 on the surface, as the docstrings say: points that are
    exactly on the sphere in binary."""
    unit = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
    _, status = solver.solve(unit, (0, 0, 3), precision=precision)
    assert status.tolist() == [alhazen.STATUS_INSIDE] * 4
    world = np.array([[12.0, 0.0, 0.0], [10.0, 0.0, 2.0], [10.0, -2.0, 0.0]])
    _, status = solver.solve(world, (10, 0, 6), sphere=((10, 0, 0), 2.0), precision=precision)
    assert status.tolist() == [alhazen.STATUS_INSIDE] * 3
    # Just outside is not inside.
    _, status = solver.solve([[1.0 + 2**-20, 0.0, 0.0]], (0, 0, 3), precision=precision)
    assert status.tolist() != [alhazen.STATUS_INSIDE]


EXAMPLES = sorted((REPO / "python/examples").glob("*.py"))


@pytest.mark.parametrize("example", EXAMPLES, ids=[e.stem for e in EXAMPLES])
def test_examples_run(example, gpu_solver):
    args = ["--n", "100000"] if example.stem == "many_receivers" else []
    p = subprocess.run([sys.executable, str(example), *args], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert p.stdout
    stderr = p.stderr
    if ", Cpu" in gpu_solver.adapter:
        # On a software adapter, backend auto (the examples' default) takes
        # the CPU and warns once, at the example's own line: that warning
        # and the source line Python prints under it are expected.
        stderr = re.sub(
            rf"^{re.escape(str(example))}:\d+: RuntimeWarning: the only GPU adapter, .*is a software one.*\n  .*\n",
            "",
            stderr,
            flags=re.M,
        )
    assert not stderr
