"""Past one machine: receivers in zarr, solved by dask workers, into zarr.

The receivers are an (n, 3) float32 or float64 array, ``STORE/points.zarr``,
chunked by rows. ``dask.array.map_blocks`` solves each chunk on a worker
with that worker's own ``alhazen.Solver`` (opened once per worker process by
a worker plugin, so the device and its pipelines stay warm from chunk to
chunk), and the normals and statuses are stored into ``STORE/normal.zarr``
and ``STORE/status.zarr`` beside the input (replacing any there). While it
solves, only the task graph passes through the client: the workers read the
points from the store and write the results to it.

The input is never written over. ``--generate N`` first makes N random
receivers in a store that has no ``points.zarr`` yet, written from the
client chunk by chunk (a way to try the example, not to feed a cluster);
without ``--store`` the example does that in a temporary directory, with
N = 4,000,000 unless told otherwise. With ``--store`` and no
``--generate``, it solves the ``points.zarr`` already there, n rows, in its
own chunks.

With ``--check`` (the default) the stored results are compared, bit for bit,
with one ``Solver.solve`` of the whole array in this process.

    python python/examples/dask_solve.py [--store DIR] [--generate N]
        [--chunk 1048576] [--backend gpu|cpu|auto] [--workers 2]
        [--scheduler tcp://HOST:8786] [--no-check]

Without ``--scheduler`` it starts a ``dask.distributed.LocalCluster`` of
``--workers`` processes; with one, it uses that cluster, whose workers must
have alhazen installed and see ``--store`` at the same path (see
docs/dask.md).
"""

from __future__ import annotations

import argparse
import contextlib
import tempfile
import time
from pathlib import Path
from typing import Any, Literal, cast

import dask.array as da
import numpy as np
import numpy.typing as npt
import zarr
from distributed import Client, LocalCluster, WorkerPlugin, get_worker

import alhazen

LIGHT = (3.0, 1.0, 7.5)
SPHERE = ((0.0, 0.0, 0.0), 1.0)
PLUGIN = "alhazen-solver"
Backend = Literal["gpu", "cpu", "auto"]


class SolverPlugin(WorkerPlugin):
    """One ``alhazen.Solver`` per worker, opened when the worker starts."""

    def __init__(self, backend: Backend) -> None:
        self.backend = backend
        self.solver: alhazen.Solver | None = None

    def setup(self, worker: Any) -> None:
        self.solver = alhazen.Solver(backend=self.backend)


def solve_block(block: npt.NDArray[np.float32]) -> npt.NDArray[Any]:
    """The normals of one chunk of rows, with the status as a fourth column
    (0, 1 or 2: exact in any float type), so that one task gives both."""
    plugin = get_worker().plugins[PLUGIN]
    assert isinstance(plugin, SolverPlugin) and plugin.solver is not None
    normal, status = plugin.solver.solve(block, LIGHT, sphere=SPHERE)
    out = np.empty((len(block), 4), dtype=normal.dtype)
    out[:, :3] = normal
    out[:, 3] = status
    return out


def make_points(store: Path, n: int, chunk: int) -> None:
    """(n, 3) float32 receivers 0.5 to 6 radii from the unit sphere's
    centre, written chunk by chunk into a new zarr array (zarr refuses to
    replace one that exists)."""
    points = zarr.create_array(store=str(store / "points.zarr"), shape=(n, 3), chunks=(chunk, 3),
                               dtype="float32", overwrite=False)
    rng = np.random.default_rng(1)
    for a in range(0, n, chunk):
        b = min(n, a + chunk)
        d = rng.normal(size=(b - a, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        points[a:b] = (d * rng.uniform(0.5, 6.0, size=(b - a, 1))).astype(np.float32)


def open_points(store: Path, generate: int | None, chunk: int | None) -> int:
    """The number of receivers in ``store/points.zarr``, made first with
    ``generate`` rows in chunks of ``chunk`` (default 2**20) when that is
    given; the input is never written over."""
    path = store / "points.zarr"
    if generate is None and chunk is not None:
        raise SystemExit("--chunk: applies to --generate; a stored array is solved in its own chunks")
    if generate is not None:
        chunk = 1 << 20 if chunk is None else chunk
        if generate < 1 or chunk < 1:
            raise SystemExit("--generate and --chunk: expected positive numbers of rows")
        if path.exists():
            raise SystemExit(f"{path} exists: --generate writes only where there are no receivers yet "
                             "(leave --generate out to solve that array)")
        make_points(store, generate, chunk)
    elif not path.exists():
        raise SystemExit(f"{path}: no such array; write the receivers there (an (n, 3) float32 or "
                         "float64 zarr array chunked by rows), or pass --generate N for N random ones")
    points = zarr.open_array(str(path), mode="r")
    shape = tuple(points.shape)
    if len(shape) != 2 or shape[1] != 3 or shape[0] == 0 or points.dtype not in (np.float32, np.float64):
        raise SystemExit(f"{path}: expected an (n, 3) float32 or float64 array with n > 0, "
                         f"got shape {shape} of {points.dtype}")
    return int(shape[0])


def solve_zarr(store: Path, backend: str) -> float:
    """Solves ``store/points.zarr`` into ``normal.zarr`` and ``status.zarr``
    on the current client's workers; returns the wall time."""
    # (dask.array and distributed leave these functions unannotated.)
    points = da.from_zarr(str(store / "points.zarr"))  # type: ignore[no-untyped-call]
    # One task per chunk of whole rows, as the store chunks its rows.
    points = points.rechunk({1: -1})
    # The normals' dtype is the one Solver.solve gives on that backend.
    dtype = np.float32 if backend == "gpu" else np.float64
    t = time.perf_counter()
    solved = points.map_blocks(solve_block, dtype=dtype, chunks=(points.chunks[0], (4,)))
    normal = solved[:, :3]
    status = solved[:, 3].astype(np.uint8)
    n = points.shape[0]
    rows = points.chunks[0][0]
    out_n = zarr.create_array(store=str(store / "normal.zarr"), shape=(n, 3), chunks=(rows, 3),
                              dtype=dtype, overwrite=True)
    out_s = zarr.create_array(store=str(store / "status.zarr"), shape=(n,), chunks=(rows,),
                              dtype="uint8", overwrite=True)
    # One graph for both outputs: each chunk is solved once.
    da.store(cast(Any, [normal, status]), cast(Any, [out_n, out_s]), lock=False)
    return time.perf_counter() - t


def check(store: Path, solver: alhazen.Solver) -> None:
    """The stored results against one Solver.solve of all the points, bit
    for bit (NaN payloads included)."""
    def read(name: str) -> npt.NDArray[Any]:
        return np.asarray(zarr.open_array(str(store / name), mode="r")[:])

    points = read("points.zarr")
    normal, status = solver.solve(points, LIGHT, sphere=SPHERE)
    got_n, got_s = read("normal.zarr"), read("status.zarr")
    bits = np.uint32 if normal.dtype == np.float32 else np.uint64
    same = (got_n.dtype == normal.dtype and got_s.dtype == status.dtype
            and np.array_equal(got_n.view(bits), normal.view(bits)) and np.array_equal(got_s, status))
    if not same:
        raise SystemExit("dask result differs from one Solver.solve")
    counts = np.bincount(status, minlength=3)
    print(f"bit for bit one Solver.solve: {len(points)} receivers, "
          f"{counts[0]} lit, {counts[1]} shadowed, {counts[2]} inside")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--store", type=Path,
                    help="directory of the zarr arrays, whose points.zarr is solved as it is "
                         "(default: a temporary one, with --generate receivers made in it)")
    ap.add_argument("--generate", type=int, metavar="N",
                    help="first make N random receivers in STORE/points.zarr, which must not exist "
                         "(default without --store: 4000000)")
    ap.add_argument("--chunk", type=int,
                    help="rows per zarr chunk (and per task) of the receivers --generate makes "
                         "(default 1048576); a stored array is solved in its own chunks")
    ap.add_argument("--backend", default="auto", choices=["gpu", "cpu", "auto"])
    ap.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes")
    ap.add_argument("--scheduler", help="address of a running dask scheduler, instead of a LocalCluster")
    ap.add_argument("--no-check", dest="check", action="store_false",
                    help="skip the comparison with one Solver.solve in this process")
    args = ap.parse_args()

    # Resolved here once (auto warns here, once), so that every worker runs
    # the same backend as the check.
    local = alhazen.Solver(backend=cast(Backend, args.backend))
    with tempfile.TemporaryDirectory(prefix="alhazen-dask-") as tmp:
        store = args.store or Path(tmp)
        generate = 4_000_000 if args.store is None and args.generate is None else args.generate
        n = open_points(store, generate, args.chunk)
        with contextlib.ExitStack() as stack:
            if args.scheduler:
                address = args.scheduler
            else:
                cluster = LocalCluster(  # type: ignore[no-untyped-call]
                    n_workers=args.workers, threads_per_worker=1, processes=True, dashboard_address=None)
                address = stack.enter_context(cluster)
            client = stack.enter_context(Client(address))  # type: ignore[no-untyped-call]
            client.register_plugin(SolverPlugin(local.backend), name=PLUGIN)
            wall = solve_zarr(store, local.backend)
            workers = len(client.scheduler_info()["workers"])
            print(f"{n} receivers on {workers} workers ({local.backend}): {wall:.2f} s")
        if args.check:
            check(store, local)


if __name__ == "__main__":
    main()
