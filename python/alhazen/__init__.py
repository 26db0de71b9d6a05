"""alhazen: the point of reflection on a sphere, numpy arrays in and out.

A point light at L (or a light at infinity) and a sphere (centre C, radius R)
reflect light towards a receiver S. For each receiver, alhazen finds the unit
normal N of the sphere at the point C + R*N where the reflected ray that
reaches S leaves it, or says that S is shadowed or inside the sphere.

* :func:`solve` solves once; :class:`Solver` keeps the GPU device and its
  compiled pipelines across calls (use it when you solve more than once).
* :func:`render` renders a scene file's highlight maps and returns its arrays.
* :func:`unwrap` turns photos of a mirrored ball into an environment map,
  exactly; :func:`ball` makes a synthetic photo of one.

The results are those of ``alhazen solve`` on the same backend, bit for bit:
the same library does the work. Bad input raises ``ValueError`` with the
CLI's message; no usable GPU raises ``RuntimeError`` with the install hint.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from . import _alhazen
from ._probe import ball, unwrap

__all__ = [
    "Solver",
    "solve",
    "render",
    "unwrap",
    "ball",
    "STATUS_LIT",
    "STATUS_SHADOWED",
    "STATUS_INSIDE",
]

#: ``status`` code of a receiver that sees the reflected light.
STATUS_LIT = 0
#: ``status`` code of a receiver in the sphere's shadow.
STATUS_SHADOWED = 1
#: ``status`` code of a receiver inside the sphere.
STATUS_INSIDE = 2

def _vec3(value: Any, name: str) -> list[float]:
    try:
        v = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name}: expected 3 numbers: {e}") from None
    if v.shape != (3,):
        raise ValueError(f"{name}: expected 3 numbers, got {v.size}")
    return [float(x) for x in v]


def _sphere(sphere: Any) -> tuple[list[float], float]:
    try:
        centre, radius = sphere
    except (TypeError, ValueError):
        raise ValueError("sphere: expected (centre, radius), e.g. ((0, 0, 0), 1.0)") from None
    try:
        radius = float(radius)
    except (TypeError, ValueError):
        raise ValueError(f"sphere: the radius {radius!r} is not a number") from None
    return _vec3(centre, "sphere centre"), radius


def _points(points: Any) -> np.ndarray:
    """An ndarray the native side reads: float32/float64 in native byte order.

    Other ndarrays are passed on unchanged, for the native side to reject
    with the CLI's message; array-likes that are not ndarrays are converted
    to float64.
    """
    if not isinstance(points, np.ndarray):
        try:
            return np.asarray(points, dtype=np.float64)
        except (TypeError, ValueError) as e:
            raise ValueError(f"points: expected an array of shape (n, 3): {e}") from None
    if points.dtype.kind == "f" and not points.dtype.isnative:
        # The CLI reads big- and little-endian files alike.
        return points.astype(points.dtype.newbyteorder("="))
    return points


class Solver:
    """A solver that keeps the GPU device and its compiled pipelines.

    ``Solver(backend="gpu")`` opens the GPU adapter once (Vulkan unless the
    environment variable ``ALHAZEN_BACKEND`` names other wgpu backends);
    every :meth:`solve` then reuses the device and the pipelines it has
    compiled. ``backend="cpu"`` runs the CPU f64 reference on all cores;
    ``backend="auto"`` takes the GPU if an adapter opens, else the CPU with a
    ``RuntimeWarning``.

    Raises ``RuntimeError`` (with the install hint) when ``backend="gpu"``
    and no adapter opens, ``ValueError`` for an unknown backend.

    A Solver is used by one thread at a time (a second thread calling
    :meth:`solve` while one runs gets ``RuntimeError: Already borrowed``).

    >>> solver = alhazen.Solver(backend="cpu")
    >>> normal, status = solver.solve([[2.0, 0.0, 2.0]], (0, 0, 3))
    >>> status.tolist()
    [0]
    """

    def __init__(self, backend: str = "gpu") -> None:
        self._native = _alhazen.Solver(backend)

    @property
    def adapter(self) -> str:
        """The GPU adapter, e.g. ``"llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan, Cpu, ...)"``;
        ``"cpu"`` for the CPU backend."""
        return self._native.adapter

    @property
    def backend(self) -> str:
        """The backend that runs: ``"gpu"`` or ``"cpu"`` (``"auto"`` resolved)."""
        return self._native.backend

    def __repr__(self) -> str:
        return f"alhazen.Solver(backend={self.backend!r}, adapter={self.adapter!r})"

    def solve(
        self,
        points: Any,
        light: Any,
        *,
        sphere: Any = ((0, 0, 0), 1.0),
        directional: bool = False,
        precision: str = "f32",
    ) -> tuple[np.ndarray, np.ndarray]:
        """Reflection points of ``points`` on the sphere for one light.

        Parameters
        ----------
        points
            Array-like of shape (n, 3), float32 or float64, C or Fortran
            order (any strides), world coordinates; n = 0 is valid. Other
            array-likes (lists) are converted to float64; an ndarray of
            another dtype is refused.
        light
            The light's position (x, y, z), or with ``directional=True`` the
            direction towards a light at infinity.
        sphere
            ``((cx, cy, cz), r)``: centre and radius, r > 0. Default: the
            unit sphere at the origin.
        directional
            The light is at infinity in the direction ``light``.
        precision
            ``"f32"`` (default) or ``"f64"``. On the GPU, ``"f32"`` runs the
            f32 kernel (normals float32) and ``"f64"`` the f64 end-to-end
            kernel (f64 receivers, light and normals, as ``alhazen solve
            --precision f64``; it needs the adapter's SHADER_F64). The CPU
            always runs the f64 reference, whatever the precision, and
            returns float64 normals.

        Returns
        -------
        normal : ndarray, shape (n, 3)
            The unit normal N at the reflection point, in world orientation
            (the point is ``centre + r * N``); NaN where there is no
            reflection. float32 from the GPU in f32, float64 otherwise.
        status : ndarray of uint8, shape (n,)
            0 lit, 1 shadowed, 2 inside the sphere.

        Raises
        ------
        ValueError
            Bad input, with the message ``alhazen solve`` gives: a shape
            other than (n, 3), a dtype other than float32/float64, a row
            that is not finite (named), a receiver beyond 1e30 radii, a
            light inside the sphere, r <= 0, an unknown precision.
        RuntimeError
            A GPU failure, or ``precision="f64"`` on a GPU without SHADER_F64.

        The GIL is released while the GPU or the CPU works. The points are
        converted and solved in chunks of ``alhazen._alhazen.CHUNK_ROWS``
        rows, each written straight into the outputs.
        """
        centre, radius = _sphere(sphere)
        return self._native.solve(
            _points(points),
            _vec3(light, "light"),
            centre,
            radius,
            bool(directional),
            precision,
        )


def solve(
    points: Any,
    light: Any,
    *,
    sphere: Any = ((0, 0, 0), 1.0),
    directional: bool = False,
    backend: str = "gpu",
    precision: str = "f32",
) -> tuple[np.ndarray, np.ndarray]:
    """Reflection points of ``points`` on the sphere for one light, once.

    ``alhazen.solve(points, light, ...)`` is ``Solver(backend).solve(points,
    light, ...)``: it opens the GPU and compiles the pipeline on every call.
    To solve more than once, make a :class:`Solver` and keep it.

    ``points`` is an (n, 3) float32/float64 array-like of world receivers,
    ``light`` the light's position (or, with ``directional=True``, the
    direction towards it), ``sphere`` ``((cx, cy, cz), r)``, ``backend``
    ``"gpu"`` (default), ``"cpu"`` or ``"auto"``, and ``precision``
    ``"f32"`` or ``"f64"`` (see :meth:`Solver.solve`).

    Returns ``(normal, status)``: ``normal`` (n, 3), float32 from the GPU and
    float64 from the CPU, NaN where there is no reflection; ``status`` (n,)
    uint8, 0 lit, 1 shadowed, 2 inside. The same as ``alhazen solve`` gives,
    bit for bit, on the same backend.

    >>> normal, status = alhazen.solve([[2.0, 0.0, 2.0]], (0, 0, 3), backend="cpu")
    >>> normal.dtype, status.tolist()
    (dtype('float64'), [0])
    """
    return Solver(backend).solve(
        points, light, sphere=sphere, directional=directional, precision=precision
    )


def _is_scene_path(scene: Any) -> bool:
    if isinstance(scene, os.PathLike):
        return True
    if not isinstance(scene, str):
        raise ValueError("scene: expected a TOML file path or TOML text")
    return "\n" not in scene and (scene.endswith(".toml") or os.path.isfile(scene))


def render(
    scene: Any,
    out: Any = None,
    resolution: Any = None,
    backend: str = "gpu",
) -> dict[str, Any]:
    """Renders a scene: ``alhazen render`` from Python, with its arrays.

    Parameters
    ----------
    scene
        A TOML scene file (``str`` ending in ``.toml``, an existing file, or
        a ``pathlib.Path``), or the TOML text itself (relative paths in it,
        e.g. of ``.npy`` receivers, are then resolved from the working
        directory). The format is the CLI's; see ``alhazen default-scene``.
    out
        A directory: when given, the PNG maps, the ``.npz`` arrays and
        ``summary.json`` are written there, as ``alhazen render --npz``
        does. Without it no PNG is drawn; the arrays pass through a
        temporary directory that is removed.
    resolution
        ``(width, height)``: overrides the resolution of every grid.
    backend
        ``"gpu"`` (default), ``"cpu"`` or ``"auto"``; overrides the scene's.

    Returns
    -------
    dict
        ``"summary"``: the summary as a dict (``summary.json``: counts,
        ranges, GPU-vs-CPU errors, times). Then one entry per receiver set
        and light, keyed like the files: ``NAME``, or ``NAME.lightK`` (K
        from 1) with several lights. Each is a dict of numpy arrays of shape
        (height, width[, 3]) for grids or (n[, 3]) for points: ``receiver``,
        ``status`` (uint8, 0 lit, 1 shadowed, 2 inside; also under ``mask``,
        the map that shows it), and each kernel output the scene asks for
        (``normal``, ``point``, ``path_length``, ``incidence`` (cos θ),
        ``irradiance``; float32 from the GPU, float64 from the CPU), with
        ``reference_normal``, ``reference_status`` and ``error`` when the
        error map is wanted.

    Bad scenes raise ``ValueError`` naming the file and field.
    """
    path = text = None
    if _is_scene_path(scene):
        path = os.fspath(scene)
    else:
        text = scene
    res = None
    if resolution is not None:
        try:
            w, h = resolution
            res = [int(w), int(h)]
        except (TypeError, ValueError):
            raise ValueError(f"resolution: expected (width, height), got {resolution!r}") from None
    if out is not None:
        return _render_into(path, text, Path(out), True, res, backend)
    with tempfile.TemporaryDirectory(prefix="alhazen-render-") as tmp:
        return _render_into(path, text, Path(tmp), False, res, backend)


def _render_into(
    path: str | None,
    text: str | None,
    out: Path,
    maps: bool,
    resolution: list[int] | None,
    backend: str,
) -> dict[str, Any]:
    summary, files = _alhazen.render(path, text, os.fspath(out), maps, resolution, backend)
    result: dict[str, Any] = {"summary": json.loads(summary)}
    for file in files:
        file = Path(file)
        if file.suffix != ".npz":
            continue
        if file.stem in result:
            raise ValueError(f"receiver set {file.stem!r}: the name is also a key of the result")
        with np.load(file) as npz:
            arrays = {name: npz[name] for name in npz.files}
        if "status" in arrays:
            arrays["mask"] = arrays["status"]
        result[file.stem] = arrays
    return result
