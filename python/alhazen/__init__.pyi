"""Type stubs of alhazen: the point of reflection on a sphere, numpy arrays in and out."""

from os import PathLike
from typing import Any, Literal, Sequence, Union

import numpy as np
import numpy.typing as npt

__all__ = ["Solver", "solve", "render", "unwrap", "ball", "STATUS_LIT", "STATUS_SHADOWED", "STATUS_INSIDE"]

__version__: str

STATUS_LIT: int
STATUS_SHADOWED: int
STATUS_INSIDE: int

_Backend = Literal["gpu", "cpu", "auto"]
_Precision = Literal["f32", "f64"]
#: The GPU root finders of ``alhazen solve --solver`` ("newton-K" for K = 1 to 16).
_RootFinder = str
_Vec3 = Union[Sequence[float], npt.NDArray[np.floating[Any]], npt.NDArray[np.integer[Any]]]
_SphereSpec = tuple[_Vec3, float]
_Points = Union[npt.NDArray[np.float32], npt.NDArray[np.float64], Sequence[Sequence[float]]]
_Normals = Union[npt.NDArray[np.float32], npt.NDArray[np.float64]]
_PathArg = Union[str, PathLike[str]]

class Solver:
    """A solver that keeps the GPU device and its compiled pipelines across calls."""

    def __init__(self, backend: _Backend = "gpu") -> None: ...
    @property
    def adapter(self) -> str:
        """The GPU adapter description, or "cpu"."""
    @property
    def backend(self) -> Literal["gpu", "cpu"]:
        """The backend that runs ("auto" resolved)."""
    def solve(
        self,
        points: _Points,
        light: _Vec3,
        *,
        sphere: _SphereSpec = ((0, 0, 0), 1.0),
        directional: bool = False,
        precision: _Precision = "f32",
        solver: Union[_RootFinder, None] = None,
    ) -> tuple[_Normals, npt.NDArray[np.uint8]]:
        """(normal (n, 3), status (n,) uint8) of each receiver; see help(alhazen.Solver.solve)."""
    def render(
        self,
        scene: Union[_PathArg, None] = None,
        *,
        text: Union[str, None] = None,
        out: Union[_PathArg, None] = None,
        resolution: Union[Sequence[int], npt.NDArray[np.integer[Any]], None] = None,
    ) -> dict[str, Any]:
        """alhazen.render on this Solver's device and backend; see help(alhazen.Solver.render)."""

def solve(
    points: _Points,
    light: _Vec3,
    *,
    sphere: _SphereSpec = ((0, 0, 0), 1.0),
    directional: bool = False,
    backend: _Backend = "gpu",
    precision: _Precision = "f32",
    solver: Union[_RootFinder, None] = None,
) -> tuple[_Normals, npt.NDArray[np.uint8]]:
    """(normal (n, 3), status (n,) uint8) of each receiver; see help(alhazen.solve)."""

def render(
    scene: Union[_PathArg, None] = None,
    *,
    text: Union[str, None] = None,
    out: Union[_PathArg, None] = None,
    resolution: Union[Sequence[int], npt.NDArray[np.integer[Any]], None] = None,
    backend: _Backend = "gpu",
) -> dict[str, Any]:
    """{"summary": dict, NAME[.lightK]: {array name: ndarray}}; see help(alhazen.render)."""
from ._probe import ball as ball, unwrap as unwrap
