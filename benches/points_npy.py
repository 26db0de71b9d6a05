#!/usr/bin/env python3
"""Writes an (n, 3) float32 .npy of random world points in the cube
[-10, 10]^3, without numpy: benches/job.sh's and benches/device.sh's input.

    python3 benches/points_npy.py N OUT.npy [SEED]
"""
import array
import random
import sys


def write_points(path, n, seed=1):
    rng = random.Random(seed)
    header = "{'descr': '<f4', 'fortran_order': False, 'shape': (%d, 3), }" % n
    # Magic, version 1.0, header padded with spaces to a multiple of 64 bytes.
    pad = 64 - (10 + len(header) + 1) % 64
    header = header + " " * pad + "\n"
    block = 1 << 16
    with open(path, "wb") as f:
        f.write(b"\x93NUMPY\x01\x00" + len(header).to_bytes(2, "little") + header.encode())
        done = 0
        while done < n:
            rows = min(block, n - done)
            values = array.array("f", (rng.random() * 20.0 - 10.0 for _ in range(3 * rows)))
            if sys.byteorder != "little":
                values.byteswap()
            values.tofile(f)
            done += rows


if __name__ == "__main__":
    if len(sys.argv) not in (3, 4):
        sys.exit(__doc__)
    write_points(sys.argv[2], int(sys.argv[1]), int(sys.argv[3]) if len(sys.argv) == 4 else 1)
