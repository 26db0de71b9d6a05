"""Type stubs of alhazen: the point of reflection on a sphere, numpy arrays in and out."""

from os import PathLike
from typing import Any, Literal, Sequence, Union

import numpy as np
import numpy.typing as npt

__all__ = ["Solver", "solve", "render", "STATUS_LIT", "STATUS_SHADOWED", "STATUS_INSIDE"]

STATUS_LIT: int
STATUS_SHADOWED: int
STATUS_INSIDE: int

Backend = Literal["gpu", "cpu", "auto"]
Precision = Literal["f32", "f64"]
Vec3 = Union[Sequence[float], npt.NDArray[np.floating[Any]]]
SphereSpec = tuple[Vec3, float]
Points = Union[npt.NDArray[np.float32], npt.NDArray[np.float64], Sequence[Sequence[float]]]
Normals = Union[npt.NDArray[np.float32], npt.NDArray[np.float64]]

class Solver:
    """A solver that keeps the GPU device and its compiled pipelines across calls."""

    def __init__(self, backend: Backend = "gpu") -> None: ...
    @property
    def adapter(self) -> str:
        """The GPU adapter description, or "cpu"."""
    @property
    def backend(self) -> Literal["gpu", "cpu"]:
        """The backend that runs ("auto" resolved)."""
    def solve(
        self,
        points: Points,
        light: Vec3,
        *,
        sphere: SphereSpec = ((0, 0, 0), 1.0),
        directional: bool = False,
        precision: Precision = "f32",
    ) -> tuple[Normals, npt.NDArray[np.uint8]]:
        """(normal (n, 3), status (n,) uint8) of each receiver; see help(alhazen.Solver.solve)."""

def solve(
    points: Points,
    light: Vec3,
    *,
    sphere: SphereSpec = ((0, 0, 0), 1.0),
    directional: bool = False,
    backend: Backend = "gpu",
    precision: Precision = "f32",
) -> tuple[Normals, npt.NDArray[np.uint8]]:
    """(normal (n, 3), status (n,) uint8) of each receiver; see help(alhazen.solve)."""

def render(
    scene: Union[str, PathLike[str]],
    out: Union[str, PathLike[str], None] = None,
    resolution: Union[tuple[int, int], None] = None,
    backend: Backend = "gpu",
) -> dict[str, Any]:
    """{"summary": dict, NAME[.lightK]: {array name: ndarray}}; see help(alhazen.render)."""
from ._probe import ball as ball, unwrap as unwrap
