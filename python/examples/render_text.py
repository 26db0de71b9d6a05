"""A highlight map from TOML text: arrays only, or with the PNG maps.

    python python/examples/render_text.py [--backend gpu|cpu|auto] [--out DIR]
"""

from __future__ import annotations

import argparse

import alhazen

SCENE = """
outputs = ["normal", "mask", "irradiance"]

[sphere]
centre = [0.0, 0.0, 0.5]
radius = 0.5

[[lights]]
position = [1.5, 0.8, 2.0]
intensity = 5.0

[[receivers]]
kind = "plane"
name = "wall"
corner = [-1.2, -2.0, 0.0]
edge_u = [0.0, 4.0, 0.0]
edge_v = [0.0, 0.0, 2.5]
resolution = [256, 160]
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--backend", default="auto", choices=["gpu", "cpu", "auto"])
    parser.add_argument("--out", help="also write the PNG maps, the .npz arrays and summary.json here")
    args = parser.parse_args()
    maps = alhazen.render(text=SCENE, out=args.out, backend=args.backend)
    wall = maps["wall"]
    counts = maps["summary"]["receivers"][0]["lights"][0]["counts"]
    print(f"irradiance {wall['irradiance'].shape}, max {wall['irradiance'].max():.3g}; {counts}")


if __name__ == "__main__":
    main()
