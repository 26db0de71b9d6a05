"""The native module of alhazen (use the package's API instead)."""

from typing import Any, final

import numpy as np
import numpy.typing as npt
from pathlib import Path

__all__ = ["__version__", "CHUNK_ROWS", "Solver", "render", "probe_unwrap", "probe_ball"]

__version__: str
CHUNK_ROWS: int

@final
class Solver:
    def __new__(cls, backend: str = "gpu") -> Solver: ...
    @property
    def adapter(self) -> str: ...
    @property
    def backend(self) -> str: ...
    def solve(
        self,
        points: npt.NDArray[Any],
        light: list[float],
        centre: list[float],
        radius: float,
        directional: bool,
        precision: str,
        solver: str | None,
    ) -> tuple[npt.NDArray[np.floating[Any]], npt.NDArray[np.uint8]]: ...

def render(
    path: str | None,
    text: str | None,
    out_dir: str,
    maps: bool,
    resolution: list[int] | None,
    backend: str,
    solver: Solver | None = None,
) -> tuple[str, list[Path]]: ...

def probe_unwrap(
    photos: list[npt.NDArray[np.float32]],
    balls: list[list[float]],
    focals: list[float | None],
    fovs: list[float | None],
    angles: list[tuple[float, float, float]],
    size: tuple[int, int] | None,
    backend: str,
) -> npt.NDArray[np.float32]: ...
def probe_ball(
    env: npt.NDArray[np.float32],
    distance: float,
    focal: float | None,
    fov: float | None,
    angles: tuple[float, float, float],
    size: tuple[int, int],
) -> npt.NDArray[np.float32]: ...
