"""Two receivers, one light, the sphere of centre (10, 0, 0) and radius 2.

    python python/examples/quickstart.py [--backend gpu|cpu|auto]
"""

from __future__ import annotations

import argparse

import numpy as np

import alhazen


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--backend", default="auto", choices=["gpu", "cpu", "auto"])
    backend = parser.parse_args().backend
    centre, radius = np.array([10.0, 0.0, 0.0]), 2.0
    points = np.array([[14.0, 0.0, 4.0], [10.0, 0.0, -6.0]])  # receivers, world coordinates
    normal, status = alhazen.solve(points, (10.0, 0.0, 6.0), sphere=(centre, radius), backend=backend)
    assert status.tolist() == [alhazen.STATUS_LIT, alhazen.STATUS_SHADOWED]
    point = centre + radius * normal[0]  # the reflection point C + R·N
    print(f"status {status.tolist()}; normal {normal[0].round(3).tolist()}; point {point.round(3).tolist()}")


if __name__ == "__main__":
    main()
