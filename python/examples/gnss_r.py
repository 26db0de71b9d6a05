"""f64 end to end: the specular point of a satellite's signal on a
spherical Earth, seen by a receiver 10 m above the ground.

    python python/examples/gnss_r.py [--backend cpu|gpu]
"""

from __future__ import annotations

import argparse

import numpy as np

import alhazen

EARTH_RADIUS = 6.371e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--backend", default="cpu", choices=["gpu", "cpu"])
    backend = parser.parse_args().backend
    earth = ((0.0, 0.0, 0.0), EARTH_RADIUS)
    receiver = np.array([[0.0, 0.0, EARTH_RADIUS + 10.0]])
    satellite = 2.66e7 * np.array([0.0, np.sin(np.radians(40)), np.cos(np.radians(40))])
    normal, status = alhazen.solve(receiver, satellite, sphere=earth, backend=backend, precision="f64")
    assert normal.dtype == np.float64 and status[0] == alhazen.STATUS_LIT
    specular = EARTH_RADIUS * normal[0]
    print(f"specular point {specular.round(3).tolist()} m, {np.linalg.norm(specular - receiver[0]):.3f} m away")


if __name__ == "__main__":
    main()
