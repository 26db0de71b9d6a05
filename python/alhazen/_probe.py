"""Mirror-ball light probes: :func:`unwrap` and :func:`ball`.

A photo of a chrome ball taken from a finite distance becomes an
equirectangular environment map, exactly: for every direction of the map
the crate's kernel solves the point of the ball that reflects it into the
camera. The conventions (camera, ball silhouette, map) are those of
``alhazen unwrap`` and ``docs/unwrap.md``; the results are the CLI's, bit
for bit.
"""

from __future__ import annotations

import numbers
from typing import Any, Sequence

import numpy as np

from . import _alhazen

__all__ = ["unwrap", "ball"]


def _number(value: Any, name: str) -> float:
    """A real number; bools and None are refused (TypeError)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name}: expected a number, got {type(value).__name__}")
    return float(value)


def _optional_number(value: Any, name: str) -> float | None:
    return None if value is None else _number(value, name)


def _image(value: Any, name: str) -> np.ndarray:
    """A (height, width, 3 or 4) float array as C-contiguous, aligned
    float32 (the native side reads its pixels where they lie)."""
    if value is None or isinstance(value, (bool, str, bytes)):
        raise TypeError(f"{name}: expected a float array of shape (height, width, 3 or 4), got {type(value).__name__}")
    array = np.asarray(value)
    if array.dtype.kind != "f":
        raise TypeError(
            f"{name}: expected linear float values (float32 or float64), got dtype {array.dtype}"
        )
    if array.ndim != 3 or array.shape[2] not in (3, 4):
        raise ValueError(f"{name}: expected shape (height, width, 3 or 4), got {array.shape}")
    array = np.ascontiguousarray(array, dtype=np.float32)
    # np.ascontiguousarray keeps a contiguous array unaligned.
    return array if array.flags.aligned else array.copy()


def _size(value: Any, name: str) -> tuple[int, int]:
    if value is None or isinstance(value, (str, bytes)):
        raise TypeError(f"{name}: expected (width, height), got {type(value).__name__}")
    try:
        w, h = value
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected (width, height), got {value!r}") from None
    out = []
    for v in (w, h):
        if isinstance(v, bool) or not isinstance(v, numbers.Integral):
            raise TypeError(f"{name}: expected integer sides, got {v!r}")
        if not 1 <= int(v) <= 2**31:
            raise ValueError(f"{name}: sides must be at least 1, got {value!r}")
        out.append(int(v))
    return out[0], out[1]


def _per_photo(value: Any, n: int, name: str) -> list[Any]:
    """`value` for each of `n` photos: one value for all, or a list of n."""
    if isinstance(value, (list, tuple)):
        if len(value) != n:
            raise ValueError(f"{name}: {len(value)} values for {n} photos: give one, or one per photo")
        return list(value)
    return [value] * n


def _silhouette(value: Any, name: str) -> list[float]:
    if value is None or isinstance(value, (str, bytes)):
        raise TypeError(f"{name}: expected (cx, cy, r) or (cx, cy, a, b, angle_deg), got {type(value).__name__}")
    try:
        items = list(value)
    except TypeError:
        raise TypeError(f"{name}: expected (cx, cy, r) or (cx, cy, a, b, angle_deg), got {value!r}") from None
    if len(items) not in (3, 5):
        raise ValueError(f"{name}: expected (cx, cy, r) or (cx, cy, a, b, angle_deg), got {len(items)} numbers")
    return [_number(v, name) for v in items]


def _camera(focal: Any, fov: Any, n: int) -> tuple[list[float | None], list[float | None]]:
    if (focal is None) == (fov is None):
        raise ValueError("focal or fov: give exactly one of them")
    focals = [_optional_number(f, "focal") for f in _per_photo(focal, n, "focal")]
    fovs = [_optional_number(f, "fov") for f in _per_photo(fov, n, "fov")]
    return focals, fovs


def unwrap(
    photo: Any,
    ball: Any,
    focal: Any = None,
    size: Any = None,
    *,
    fov: Any = None,
    yaw: Any = 0.0,
    pitch: Any = 0.0,
    roll: Any = 0.0,
    backend: str = "auto",
) -> np.ndarray:
    """Unwraps photos of a mirrored ball into an equirectangular map.

    Parameters
    ----------
    photo
        A linear float photo of shape (height, width, 3 or 4), or a list of
        photos of one ball (each with its own ``ball`` and rotation),
        which are merged, each weighted by how finely it samples each
        direction.
    ball
        The ball's silhouette in pixels: a circle ``(cx, cy, r)`` or an
        ellipse ``(cx, cy, a, b, angle_deg)``; a list of them for a list of
        photos.
    focal, fov
        The focal length in pixels, or the horizontal field of view in
        degrees (exactly one): a number, or one per photo.
    size
        ``(width, height)`` of the map; by default 2:1, the width the power
        of two nearest pi times the ball's radius.
    yaw, pitch, roll
        The camera's orientation in the map's frame, degrees: numbers, or
        one per photo.
    backend
        ``"auto"`` (default: the GPU if one opens, else the CPU with a
        warning), ``"gpu"`` or ``"cpu"``.

    Returns
    -------
    numpy.ndarray
        float32 of shape (height, width, 4): linear RGB, and A = 1 where
        the ball shows the direction inside a photo, 0 in the blind cone
        behind the ball and outside the photos (RGB 0 there).

    Bad values raise ``ValueError`` naming the argument (a ball outside the
    photo, r <= 0, a focal length <= 0, a NaN pixel, ...); wrong types
    ``TypeError``.
    """
    several = isinstance(photo, (list, tuple))
    photos = photo if several else [photo]
    n = len(photos)
    if n == 0:
        raise ValueError("photo: no photos given")
    names = [f"photo[{k}]" for k in range(n)] if several else ["photo"]
    images = [_image(p, name) for p, name in zip(photos, names)]
    if not several:
        balls = [_silhouette(ball, "ball")]
    else:
        if not isinstance(ball, (list, tuple)) or len(ball) != n:
            raise ValueError(f"ball: expected one silhouette per photo ({n})")
        balls = [_silhouette(b, f"ball[{k}]") for k, b in enumerate(ball)]
    focals, fovs = _camera(focal, fov, n)
    angles = list(
        zip(
            [_number(v, "yaw") for v in _per_photo(yaw, n, "yaw")],
            [_number(v, "pitch") for v in _per_photo(pitch, n, "pitch")],
            [_number(v, "roll") for v in _per_photo(roll, n, "roll")],
        )
    )
    if not isinstance(backend, str):
        raise TypeError(f"backend: expected a str, got {type(backend).__name__}")
    map_size = None if size is None else _size(size, "size")
    return _alhazen.probe_unwrap(images, balls, focals, fovs, angles, map_size, backend)


def ball(
    env: Any,
    distance: Any,
    focal: Any = None,
    size: Any = None,
    *,
    fov: Any = None,
    yaw: Any = 0.0,
    pitch: Any = 0.0,
    roll: Any = 0.0,
) -> np.ndarray:
    """A synthetic photo of a perfect chrome ball in an environment map.

    Parameters
    ----------
    env
        A linear float equirectangular map of shape (height, width, 3 or 4).
    distance
        The distance of the ball's centre from the camera in radii (> 1), on
        the optical axis.
    focal, fov
        The focal length in pixels, or the horizontal field of view in
        degrees (exactly one).
    size
        ``(width, height)`` of the photo (required).
    yaw, pitch, roll
        The camera's orientation in the map's frame, degrees.

    Returns
    -------
    numpy.ndarray
        float32 of shape (height, width, 4): the ball, A = 1 on it, and 0
        (A = 0 too) off it.
    """
    image = _image(env, "env")
    d = _number(distance, "distance")
    if size is None:
        raise TypeError("size: expected (width, height), got None")
    w, h = _size(size, "size")
    focals, fovs = _camera(focal, fov, 1)
    angles = (_number(yaw, "yaw"), _number(pitch, "pitch"), _number(roll, "roll"))
    return _alhazen.probe_ball(image, d, focals[0], fovs[0], angles, (w, h))
