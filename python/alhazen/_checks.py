"""The argument checks of the package's functions, and its warnings.

Every public function turns its arguments into what the native module takes
through these checks, so that one kind of mistake gets one exception and one
message, naming the argument:

* ``TypeError``: ``None`` where a value is needed, a ``str`` (or a list of
  them) where numbers are, a flag that is not a ``bool``, a masked array,
  something that is not a pair where a pair is needed;
* ``ValueError``: the right kind of value in the wrong form or range: a
  wrong length or shape, a number that is not a positive integer.

The checks of values against the problem (a radius > 0, finite points, a
light outside the sphere, a dtype, grid limits) are the library's, made on
the native side with the command line's messages. Numbers in messages are
printed by ``repr``, in Python's short form.
"""

from __future__ import annotations

import os
import reprlib
import sys
import warnings
from collections.abc import Sequence
from types import FrameType
from typing import Any

import numpy as np
import numpy.typing as npt

_PACKAGE_DIR = os.path.dirname(os.path.realpath(__file__))

_short = reprlib.Repr()
_short.maxlist = _short.maxtuple = 4
_short.maxstring = _short.maxother = 40


def show(value: Any) -> str:
    """A value for a message: its ``repr``, shortened."""
    return _short.repr(value)


def _caller_stacklevel() -> int:
    """The ``stacklevel`` of the first frame outside the package, as
    ``warnings.warn`` counts from its caller's caller."""
    frame: FrameType | None = sys._getframe(2)
    level = 2
    while frame is not None and os.path.dirname(os.path.realpath(frame.f_code.co_filename)) == _PACKAGE_DIR:
        frame = frame.f_back
        level += 1
    return level


def warn(message: str, category: type[Warning] = RuntimeWarning) -> None:
    """Issues ``message`` at the line of the caller of the package's public
    function (the native module calls this too)."""
    warnings.warn(message, category, stacklevel=_caller_stacklevel())


def _refuse_masked(value: Any, name: str) -> None:
    if isinstance(value, np.ma.MaskedArray):
        raise TypeError(
            f"{name}: masked arrays are not supported (the mask would be ignored); pass the rows "
            f"to solve, e.g. np.ma.compress_rows({name}), or {name}.filled(...)"
        )


def flag(value: Any, name: str) -> bool:
    """A ``bool`` (or ``numpy.bool_``); anything else is a ``TypeError``."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise TypeError(f"{name}: expected True or False, got {type(value).__name__} {show(value)}")


def name(value: Any, what: str) -> str:
    """A ``str`` argument such as ``backend``; its value is checked natively."""
    if isinstance(value, str):
        return value
    raise TypeError(f"{what}: expected a str, got {type(value).__name__} {show(value)}")


def number(value: Any, what: str) -> float:
    """A real number: not a ``bool``, ``str`` or ``None``."""
    is_array = isinstance(value, np.ndarray)
    if (
        value is None
        or isinstance(value, (bool, np.bool_, str, bytes))
        or (is_array and (value.ndim != 0 or value.dtype.kind not in "iuf"))
    ):
        raise TypeError(f"{what}: expected a number, got {type(value).__name__} {show(value)}")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{what}: expected a number, got {type(value).__name__} {show(value)}") from None


def _numbers(value: Any, what: str, expected: str) -> npt.NDArray[Any]:
    """An array-like of numbers as an ndarray, as numpy reads it."""
    if value is None or isinstance(value, (str, bytes)):
        raise TypeError(f"{what}: expected {expected}, got {type(value).__name__} {show(value)}")
    _refuse_masked(value, what)
    try:
        array = np.asarray(value)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{what}: expected {expected}: {e}") from None
    if array.dtype.kind not in "iuf":
        raise TypeError(
            f"{what}: expected {expected}, got an array of {array.dtype} from {show(value)}"
        )
    return array


def vec3(value: Any, what: str) -> list[float]:
    """Three numbers, e.g. a light's position."""
    array = _numbers(value, what, "3 numbers").reshape(-1)
    if array.size != 3:
        raise ValueError(f"{what}: expected 3 numbers, got {array.size}")
    return [float(x) for x in array]


def sphere(value: Any) -> tuple[list[float], float]:
    """``(centre, radius)``: three numbers and a number."""
    if value is None or isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise TypeError(
            f"sphere: expected (centre, radius), e.g. ((0, 0, 0), 1.0), got "
            f"{type(value).__name__} {show(value)}"
        )
    if len(value) != 2:
        raise ValueError(
            f"sphere: expected (centre, radius), e.g. ((0, 0, 0), 1.0), got {len(value)} items"
        )
    centre, radius = value
    return vec3(centre, "sphere centre"), number(radius, "sphere radius")


def points(value: Any) -> npt.NDArray[Any]:
    """Receivers as an ndarray that the native side reads.

    An ndarray of float32 or float64 is passed on in native byte order and
    aligned (an unaligned one, e.g. from ``np.frombuffer`` at an odd offset,
    is copied: the native side reads an array's rows where they lie, which
    needs its elements aligned); one of another dtype or shape is passed on
    unchanged, for the native side to refuse with the command line's
    message. Other array-likes (lists) must hold numbers and are converted
    to float64; an empty one is n = 0.
    """
    _refuse_masked(value, "points")
    if isinstance(value, np.ndarray):
        array = value
        if array.dtype.kind == "f" and not array.dtype.isnative:
            # The CLI reads big- and little-endian files alike.
            array = array.astype(array.dtype.newbyteorder("="))
    else:
        array = _numbers(value, "points", "an array of shape (n, 3)")
        if array.shape == (0,):
            return np.empty((0, 3))
        array = array.astype(np.float64, copy=False)
    if array.dtype.kind == "f" and not array.flags.aligned:
        # (np.ascontiguousarray keeps a contiguous array unaligned.)
        array = array.copy()
    return array


def resolution(value: Any) -> list[int] | None:
    """``(width, height)``, two positive integers, or ``None``."""
    if value is None:
        return None
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        raise TypeError(
            f"resolution: expected (width, height), got {type(value).__name__} {show(value)}"
        )
    sides = list(value)
    if len(sides) != 2:
        raise ValueError(f"resolution: expected (width, height), got {len(sides)} items")
    for side in sides:
        if isinstance(side, (bool, np.bool_)) or not isinstance(side, (int, np.integer, float, np.floating)):
            raise TypeError(
                f"resolution: expected (width, height), two positive integers, got "
                f"{type(side).__name__} {show(side)} in {show(value)}"
            )
        if not isinstance(side, (int, np.integer)) or not 0 < side < 2**32:
            raise ValueError(
                f"resolution: expected (width, height), two positive integers, got {show(value)}"
            )
    return [int(side) for side in sides]


def scene_path(value: Any) -> str:
    """A scene file's path (``str`` or ``os.PathLike``), which must open:
    ``FileNotFoundError``, ``IsADirectoryError`` or ``PermissionError``
    otherwise, as ``open`` raises them."""
    if not isinstance(value, (str, os.PathLike)):
        raise TypeError(
            f"scene: expected the path of a TOML file (str or os.PathLike), got "
            f"{type(value).__name__} {show(value)}; pass TOML text as text="
        )
    path = os.fsdecode(os.fspath(value))
    try:
        with open(path, "rb"):
            pass
    except OSError as e:
        if "\n" in path or "=" in path:
            e.add_note("scene= is a file path; pass TOML text as text=")
        raise
    return path


def toml_text(value: Any) -> str:
    """TOML text: a ``str``."""
    if not isinstance(value, str):
        raise TypeError(f"text: expected TOML text (a str), got {type(value).__name__} {show(value)}")
    return value
