from typing import Sequence

import numpy as np
import numpy.typing as npt

__all__ = ["unwrap", "ball"]

def unwrap(
    photo: npt.ArrayLike | Sequence[npt.ArrayLike],
    ball: Sequence[float] | Sequence[Sequence[float]],
    focal: float | Sequence[float] | None = None,
    size: tuple[int, int] | None = None,
    *,
    fov: float | Sequence[float] | None = None,
    yaw: float | Sequence[float] = 0.0,
    pitch: float | Sequence[float] = 0.0,
    roll: float | Sequence[float] = 0.0,
    backend: str = "auto",
) -> npt.NDArray[np.float32]: ...
def ball(
    env: npt.ArrayLike,
    distance: float,
    focal: float | None = None,
    size: tuple[int, int] | None = None,
    *,
    fov: float | None = None,
    yaw: float = 0.0,
    pitch: float = 0.0,
    roll: float = 0.0,
) -> npt.NDArray[np.float32]: ...
