"""alhazen: the point of reflection on a sphere, numpy arrays in and out.

A point light at L (or a light at infinity) and a sphere (centre C, radius R)
reflect light towards a receiver S. For each receiver, alhazen finds the unit
normal N of the sphere at the point C + R*N where the reflected ray that
reaches S leaves it, or says that S is shadowed or inside the sphere.

* :func:`solve` solves once; :class:`Solver` keeps the GPU device, its
  compiled pipelines and its buffers across calls (use it when you solve
  more than once).
* :func:`render` renders a scene's highlight maps and returns its arrays;
  :meth:`Solver.render` does so on a Solver's device, kept warm.
* :func:`unwrap` turns photos of a mirrored ball into an environment map,
  exactly; :func:`ball` makes a synthetic photo of one.

The results are those of ``alhazen solve`` on the same backend, bit for bit:
the same library does the work. A wrong kind of argument raises
``TypeError``, a bad value ``ValueError`` with the command line's message, no
usable GPU ``RuntimeError`` with the install hint, a failed allocation
``MemoryError``; Ctrl-C stops a solve within one chunk.

On import the package sets the environment variable ``NODEVICE_SELECT=1``
unless it is set, as the ``alhazen`` binary does: Mesa's Vulkan
device-selection layer would otherwise print ``XDG_RUNTIME_DIR is invalid``
lines when there is no Wayland display.
"""

from __future__ import annotations

import os

os.environ.setdefault("NODEVICE_SELECT", "1")

import json  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from . import _alhazen, _checks  # noqa: E402
from ._probe import ball, unwrap  # noqa: E402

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

#: The package's version (that of its native module).
__version__: str = _alhazen.__version__

#: ``status`` code of a receiver that sees the reflected light.
STATUS_LIT = 0
#: ``status`` code of a receiver in the sphere's shadow.
STATUS_SHADOWED = 1
#: ``status`` code of a receiver inside the sphere or on its surface.
STATUS_INSIDE = 2


class Solver:
    """A solver that keeps the GPU device and its compiled pipelines.

    ``Solver(backend="gpu")`` opens the GPU adapter once (wgpu's primary
    backends, Vulkan, Metal or DX12, unless the environment variable
    ``WGPU_BACKEND`` names others);
    every :meth:`solve` and :meth:`render` then reuses the device, the
    pipelines it has compiled and its tile buffers. ``backend="cpu"`` runs the CPU f64 reference on all cores;
    ``backend="auto"`` takes the GPU if an adapter opens, else the CPU with a
    ``RuntimeWarning`` (at the caller's line).

    One Solver may be shared by threads: its attributes always answer, and
    solves on a GPU Solver take turns on the device (a thread waits, with
    the GIL released, while another solves); solves on a CPU Solver run side
    by side.

    Raises
    ------
    RuntimeError
        ``backend="gpu"`` and no GPU adapter opens (the message says how to
        install a Vulkan driver, or to use ``backend="cpu"``).
    ValueError
        An unknown backend, or an unknown name in ``WGPU_BACKEND`` (for
        ``"auto"`` too).
    TypeError
        ``backend`` is not a ``str``.

    >>> solver = alhazen.Solver(backend="cpu")
    >>> normal, status = solver.solve([[2.0, 0.0, 2.0]], (0, 0, 3))
    >>> status.tolist()
    [0]
    """

    def __init__(self, backend: str = "gpu") -> None:
        self._native = _alhazen.Solver(_checks.name(backend, "backend"))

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
        solver: str | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Reflection points of ``points`` on the sphere for one light.

        Parameters
        ----------
        points
            Array-like of shape (n, 3), world coordinates; n = 0 is valid
            (an empty list too). An ndarray must be float32 or float64, in
            any layout (C or Fortran order, strided, broadcast,
            memory-mapped) and either byte order. Other array-likes (lists)
            must hold numbers and are converted to float64.
        light
            The light's position (x, y, z), or with ``directional=True`` the
            direction towards a light at infinity (finite, non-zero).
        sphere
            ``((cx, cy, cz), r)``: centre and radius, r > 0. Default: the
            unit sphere at the origin.
        directional
            ``True``: the light is at infinity in the direction ``light``.
        precision
            ``"f32"`` (default) or ``"f64"``. On the GPU, ``"f32"`` runs the
            f32 kernel and ``"f64"`` the f64 end-to-end kernel (f64
            receivers, light and normals, as ``alhazen solve --precision
            f64``; it needs the adapter's SHADER_F64). The CPU always runs
            the f64 reference, whatever the precision.
        solver
            The GPU kernel's root finder, as ``alhazen solve --solver``
            names it: ``"robust"`` (the default, also for ``None``),
            ``"newton-K"`` (K = 1 to 16 fixed Newton steps),
            ``"closed-form"`` (Eberly's quartic in closed form) or ``"f64"``
            (the robust method in f64 inside an f32 kernel; needs
            SHADER_F64). ``precision="f64"`` runs the f64 end-to-end kernel
            whatever the solver. On a Solver made with ``backend="cpu"`` a
            solver is a ``ValueError`` (the CPU always runs the f64
            reference); with ``backend="auto"`` resolved to the CPU it is
            accepted and changes nothing, as on the command line.

        Returns
        -------
        normal : ndarray, shape (n, 3)
            The unit normal N at the reflection point, in world orientation
            (the point is ``centre + r * N``); NaN where there is no
            reflection. float32 from the GPU with ``precision="f32"``,
            float64 otherwise (the GPU with ``"f64"``, and the CPU).
        status : ndarray of uint8, shape (n,)
            ``STATUS_LIT`` (0), ``STATUS_SHADOWED`` (1) or ``STATUS_INSIDE``
            (2: inside the sphere, or exactly on its surface).

        Raises
        ------
        TypeError
            An argument of the wrong kind: ``None``, strings where numbers
            are needed, a masked array, a ``directional`` that is not a
            ``bool``, a radius that is a ``bool``, a ``sphere`` that is not a
            ``(centre, radius)`` pair; a keyword argument passed by position.
        ValueError
            Bad input, with the message ``alhazen solve`` gives: a shape
            other than (n, 3), an ndarray dtype other than float32/float64,
            a row that is not finite (named), a receiver beyond 1e30 radii
            (the f32 GPU kernel only), a light inside or on the sphere,
            r <= 0, an unknown precision; a light or centre that is not 3
            numbers; an unknown ``solver`` (the message lists the names),
            the benchmark-only ``"store-only"``, or any ``solver`` on a
            ``backend="cpu"`` Solver.
        MemoryError
            The output arrays, or one chunk's working memory, cannot be
            allocated.
        RuntimeError
            A GPU failure, or ``precision="f64"`` on a GPU without
            SHADER_F64 (use ``backend="cpu"`` for the f64 reference).
        KeyboardInterrupt
            Ctrl-C: the solve stops within one chunk, and the Solver stays
            usable.

        Every row is checked before any is solved. The points are then
        solved in chunks of ``alhazen._alhazen.CHUNK_ROWS`` rows, with the
        GIL released: a C-contiguous float32 or float64 array is read where
        it lies (other layouts are copied one chunk at a time, and an
        unaligned array whole, first), and each
        result is written once, straight into the returned arrays.
        """
        points = _checks.points(points)
        light = _checks.vec3(light, "light")
        centre, radius = _checks.sphere(sphere)
        directional = _checks.flag(directional, "directional")
        precision = _checks.name(precision, "precision")
        root = None if solver is None else _checks.name(solver, "solver")
        return self._native.solve(points, light, centre, radius, directional, precision, root)

    def render(
        self,
        scene: Any = None,
        *,
        text: str | None = None,
        out: Any = None,
        resolution: Any = None,
    ) -> dict[str, Any]:
        """Renders a scene on this Solver's device: :func:`render` without
        opening a GPU or compiling pipelines that the Solver has.

        The arguments, the result and the exceptions are those of
        :func:`render`, whose ``backend`` is this Solver's: the backend it
        was made with overrides the scene's (``"auto"`` resolved to the CPU
        renders on the CPU, and the summary's notes say so). Renders and
        solves on one Solver take turns on its device.

        Raises
        ------
        TypeError, ValueError, OSError, RuntimeError, KeyboardInterrupt
            As :func:`render` (a bad scene or argument, an output that
            cannot be written, a GPU failure, Ctrl-C once the render has
            ended); there is no GPU to be missing.
        """
        return _render(scene, text, out, resolution, "auto", self._native)


def solve(
    points: Any,
    light: Any,
    *,
    sphere: Any = ((0, 0, 0), 1.0),
    directional: bool = False,
    backend: str = "gpu",
    precision: str = "f32",
    solver: str | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Reflection points of ``points`` on the sphere for one light, once.

    ``alhazen.solve(points, light, ...)`` is ``Solver(backend).solve(points,
    light, ...)``: it opens the GPU and compiles the pipeline on every call.
    To solve more than once, make a :class:`Solver` and keep it.

    ``points`` is an (n, 3) float32/float64 array-like of world receivers,
    ``light`` the light's position (or, with ``directional=True``, the
    direction towards it), ``sphere`` ``((cx, cy, cz), r)``, ``backend``
    ``"gpu"`` (default), ``"cpu"`` or ``"auto"``, and ``precision``
    ``"f32"`` or ``"f64"``, and ``solver`` the GPU root finder
    (``"robust"``, the default, ``"newton-K"``, ``"closed-form"`` or
    ``"f64"``; see :meth:`Solver.solve`).

    Returns ``(normal, status)``: ``normal`` (n, 3), float32 from the GPU
    with ``precision="f32"`` and float64 otherwise, NaN where there is no
    reflection; ``status`` (n,) uint8: 0 lit, 1 shadowed, 2 inside the sphere
    or on its surface. The same as ``alhazen solve`` gives, bit for bit, on
    the same backend.

    Raises the exceptions of :class:`Solver` and :meth:`Solver.solve`:
    ``TypeError`` for a wrong kind of argument, ``ValueError`` for a bad
    value, ``MemoryError``, ``RuntimeError`` for no usable GPU or a GPU
    failure, ``KeyboardInterrupt`` within one chunk of Ctrl-C.

    >>> normal, status = alhazen.solve([[2.0, 0.0, 2.0]], (0, 0, 3), backend="cpu")
    >>> normal.dtype, status.tolist()
    (dtype('float64'), [0])
    """
    return Solver(backend).solve(
        points, light, sphere=sphere, directional=directional, precision=precision, solver=solver
    )


def render(
    scene: Any = None,
    *,
    text: str | None = None,
    out: Any = None,
    resolution: Any = None,
    backend: str = "gpu",
) -> dict[str, Any]:
    """Renders a scene: ``alhazen render`` from Python, with its arrays.

    Parameters
    ----------
    scene
        The path of a TOML scene file (``str`` or ``os.PathLike``); relative
        paths in it (of ``.npy`` receivers) are resolved from its folder.
        The format is the CLI's; see ``alhazen default-scene``.
    text
        The TOML text of a scene, instead of ``scene``; relative paths in it
        are resolved from the working directory.
    out
        A directory: when given, the PNG maps, the ``.npz`` arrays and
        ``summary.json`` are written there, as ``alhazen render --npz``
        does. Without it no PNG is drawn, the arrays pass through a
        temporary directory that is removed, and the summary has no
        ``out_dir`` and no ``files``.
    resolution
        ``(width, height)``, two positive integers: overrides the resolution
        of every grid (a scene of points only warns that it is ignored).
    backend
        ``"gpu"`` (default), ``"cpu"`` or ``"auto"``; overrides the scene's.
        This opens the GPU for one render: to render (or solve) more than
        once, use :meth:`Solver.render` on a kept :class:`Solver`.

    Returns
    -------
    dict
        ``"summary"``: the summary as a dict (``summary.json``: counts,
        ranges, GPU-vs-CPU errors, times). Then one entry per receiver set
        and light, keyed like the files: ``NAME``, or ``NAME.lightK`` (K
        from 1) with several lights. Each is a dict of numpy arrays of shape
        (height, width[, 3]) for grids or (n[, 3]) for points: ``receiver``,
        ``status`` (uint8, 0 lit, 1 shadowed, 2 inside or on the surface;
        also under ``mask``, the map that shows it), and each kernel output
        the scene asks for (``normal``, ``point``, ``path_length``,
        ``incidence`` (cos θ), ``irradiance``; float32 from the GPU in f32,
        float64 otherwise), with ``reference_normal``, ``reference_status``
        and ``error`` when the error map is wanted.

    Raises
    ------
    TypeError
        Both or neither of ``scene`` and ``text``, or an argument of the
        wrong kind (``None`` or a float in ``resolution``, a ``scene`` that
        is not a path).
    FileNotFoundError, IsADirectoryError, PermissionError
        ``scene`` does not open as a file.
    ValueError
        A bad scene (naming the file and the field, e.g. a receiver set
        named ``summary``, whose key would be the summary's), a
        ``resolution`` that is not two positive integers or beyond the grid
        limits, an unknown backend. Every check is made before any work.
    OSError
        An output cannot be written to ``out``.
    RuntimeError
        No usable GPU for ``backend="gpu"``, or a GPU failure.
    KeyboardInterrupt
        Ctrl-C, raised once the render has ended: a render, unlike a
        solve, is not stopped part-way, and with ``out`` its files are
        written.
    """
    return _render(scene, text, out, resolution, backend, None)


def _render(
    scene: Any,
    text: str | None,
    out: Any,
    resolution: Any,
    backend: Any,
    solver: Any,
) -> dict[str, Any]:
    """:func:`render` on ``solver`` (a native Solver) or, without one, on
    ``backend``."""
    if (scene is None) == (text is None):
        raise TypeError(
            "render: give the scene as scene= (a TOML file's path) or as text= (TOML text)"
            + ("" if scene is None else ", not both")
        )
    path = _checks.scene_path(scene) if scene is not None else None
    text = _checks.toml_text(text) if text is not None else None
    res = _checks.resolution(resolution)
    backend = _checks.name(backend, "backend")
    if out is not None:
        if not isinstance(out, (str, os.PathLike)):
            raise TypeError(f"out: expected a directory path, got {type(out).__name__} {_checks.show(out)}")
        return _render_into(path, text, Path(out), True, res, backend, solver)
    with tempfile.TemporaryDirectory(prefix="alhazen-render-") as tmp:
        result = _render_into(path, text, Path(tmp), False, res, backend, solver)
    # Nothing was kept: say nothing of where the files went.
    summary = result["summary"]
    summary.pop("out_dir", None)
    for receiver in summary.get("receivers", []):
        receiver.pop("files", None)
    return result


def _render_into(
    path: str | None,
    text: str | None,
    out: Path,
    maps: bool,
    resolution: list[int] | None,
    backend: str,
    solver: Any,
) -> dict[str, Any]:
    summary, files = _alhazen.render(path, text, os.fspath(out), maps, resolution, backend, solver)
    result: dict[str, Any] = {"summary": json.loads(summary)}
    for file in map(Path, files):
        if file.suffix != ".npz":
            continue
        with np.load(file) as npz:
            arrays = {name: npz[name] for name in npz.files}
        if "status" in arrays:
            arrays["mask"] = arrays["status"]
        result[file.stem] = arrays
    return result
