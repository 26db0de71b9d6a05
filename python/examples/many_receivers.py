"""Many receivers on one warm Solver, from several threads; the sun as a
light at infinity and the angle of incidence from the normals.

    python python/examples/many_receivers.py [--backend gpu|cpu|auto] [--n 1000000]
"""

from __future__ import annotations

import argparse
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import numpy.typing as npt

import alhazen


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--backend", default="auto", choices=["gpu", "cpu", "auto"])
    parser.add_argument("--n", type=int, default=1_000_000)
    args = parser.parse_args()
    solver = alhazen.Solver(backend=args.backend)
    rng = np.random.default_rng(0)
    points = rng.uniform(-10.0, 10.0, (args.n, 3)).astype(np.float32)
    points = points[np.linalg.norm(points, axis=1) > 1.0]  # outside the unit sphere
    normal, status = solver.solve(points, (3.0, 4.0, 5.0))
    print(solver, np.bincount(status, minlength=3))  # lit, shadowed, inside

    # Four lights at once: a GPU Solver takes them in turn, a CPU one side by side.
    lights = [(3.0, 4.0, 5.0), (-3.0, 4.0, 5.0), (0.0, -6.0, 2.0), (0.0, 0.0, 9.0)]
    with ThreadPoolExecutor(4) as pool:
        solved = list(pool.map(lambda light: solver.solve(points, light), lights))
    assert np.array_equal(solved[0][1], status)

    sun = np.array([-0.5417, -0.5417, 0.6428])  # towards the sun
    ball = ((0.0, 0.0, 1.0), 0.15)
    axis = np.linspace(-3.0, 3.0, 256)
    lawn: npt.NDArray[np.float64] = np.stack(np.meshgrid(axis, axis, [0.0]), -1).reshape(-1, 3)
    normal, status = solver.solve(lawn, sun, sphere=ball, directional=True)
    lit = status == alhazen.STATUS_LIT
    cos_incidence = normal[lit] @ (sun / np.linalg.norm(sun))
    print(f"{lit.sum()} lit receivers on the lawn; cos θ from {cos_incidence.min():.3f} to {cos_incidence.max():.3f}")


if __name__ == "__main__":
    main()
