"""alhazen.unwrap and alhazen.ball: bit for bit the CLI's, the merge, and
strict arguments (ValueError naming the value, TypeError for wrong types)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import OpenEXR
import pytest

import alhazen
from conftest import run_cli, same_bits, skip_gpu


def direction_coded(w: int, h: int) -> np.ndarray:
    """RGB = (d + 1) / 2 of each map pixel's direction (the crate's convention)."""
    i, j = np.meshgrid(np.arange(w), np.arange(h))
    phi = 2 * np.pi * (i + 0.5) / w - np.pi
    theta = np.pi / 2 - np.pi * (j + 0.5) / h
    d = np.stack([np.cos(theta) * np.sin(phi), np.sin(theta), -np.cos(theta) * np.cos(phi)], axis=-1)
    return ((d + 1) / 2).astype(np.float32)


def write_exr(path: Path, image: np.ndarray) -> None:
    key = "RGBA" if image.shape[2] == 4 else "RGB"
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {key: np.ascontiguousarray(image)}) as f:
        f.write(str(path))


def read_exr(path: Path) -> np.ndarray:
    with OpenEXR.File(str(path)) as f:
        channels = f.channels()
        return np.ascontiguousarray(channels["RGBA"].pixels)


@pytest.fixture(scope="module")
def env() -> np.ndarray:
    return direction_coded(256, 128)


BALL = (100.0, 100.0, 90.35)
FOCAL = 350.0


def test_ball_and_unwrap_are_the_clis_bit_for_bit(cli: Path, tmp_path: Path, env: np.ndarray) -> None:
    write_exr(tmp_path / "env.exr", env)
    p = run_cli(cli, "ball", str(tmp_path / "env.exr"), "--distance", "4", "--focal", "350",
                "--size", "200x200", "--out", str(tmp_path / "photo.exr"))
    assert p.returncode == 0, p.stderr
    photo = alhazen.ball(env, distance=4, focal=FOCAL, size=(200, 200))
    assert photo.shape == (200, 200, 4) and photo.dtype == np.float32
    assert same_bits(photo, read_exr(tmp_path / "photo.exr"))
    backends = ["cpu"] if skip_gpu() else ["cpu", "auto"]
    for backend in backends:
        out = tmp_path / f"map-{backend}.exr"
        p = run_cli(cli, "unwrap", str(tmp_path / "photo.exr"), "--ball", ",".join(map(repr, BALL)),
                    "--focal", "350", "--backend", backend, "--out", str(out))
        assert p.returncode == 0, p.stderr
        mine = alhazen.unwrap(photo, ball=BALL, focal=FOCAL, backend=backend)
        # The default size: the power of two nearest pi r, 2:1.
        assert mine.shape == (128, 256, 4)
        assert same_bits(mine, read_exr(out)), backend
    # The ball is seen where it should be: A = 0 straight behind it.
    assert mine[64, 128, 3] == 0.0 and mine[64, 0, 3] == 1.0


def test_two_photos_ninety_degrees_apart_see_everything(env: np.ndarray) -> None:
    a = alhazen.ball(env, 4.0, FOCAL, (200, 200))
    b = alhazen.ball(env, 4.0, FOCAL, (200, 200), yaw=90)
    merged = alhazen.unwrap([a, b], ball=[BALL, BALL], focal=FOCAL, size=(128, 64), yaw=[0, 90], backend="cpu")
    assert merged.shape == (64, 128, 4)
    assert np.all(merged[..., 3] == 1.0)
    one = alhazen.unwrap(a, BALL, FOCAL, (128, 64), backend="cpu")
    assert np.any(one[..., 3] == 0.0)
    # A list of one photo takes lists of one silhouette and one rotation.
    listed = alhazen.unwrap([a], ball=[BALL], focal=[FOCAL], size=(128, 64), yaw=[0], backend="cpu")
    assert same_bits(listed, one)
    with pytest.raises(ValueError, match="yaw: 2 values for 1 photos"):
        alhazen.unwrap(a, BALL, FOCAL, (128, 64), yaw=[0, 90], backend="cpu")


def test_fov_is_the_same_camera_as_its_focal_length(env: np.ndarray) -> None:
    fov = float(np.degrees(2 * np.arctan(100 / FOCAL)))
    a = alhazen.ball(env, 4.0, size=(200, 200), fov=fov)
    b = alhazen.ball(env, 4.0, FOCAL, (200, 200))
    assert np.allclose(a, b, atol=1e-5)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"ball": (300.0, 100.0, 50.0)}, "outside the 200 x 200 photo"),
        ({"ball": (100.0, 100.0, 0.0)}, "must be > 0"),
        ({"ball": (100.0, 100.0, 150.0)}, "larger than"),
        ({"ball": (100.0, 100.0)}, "ball"),
        ({"focal": -3.0}, "focal"),
        ({"focal": 0.0}, "focal"),
        ({"size": (0, 10)}, "size"),
        ({"backend": "tpu"}, "tpu"),
        ({"focal": None}, "focal or fov"),
        ({"fov": 60.0}, "focal or fov"),
    ],
)
def test_bad_values_raise_value_error_naming_them(env: np.ndarray, kwargs: dict, message: str) -> None:
    photo = alhazen.ball(env, 4.0, FOCAL, (200, 200))
    args = {"ball": BALL, "focal": FOCAL, "size": (64, 32), "backend": "cpu", **kwargs}
    with pytest.raises(ValueError, match=message):
        alhazen.unwrap(photo, **args)


def test_nan_pixels_are_refused_naming_the_pixel(env: np.ndarray) -> None:
    photo = alhazen.ball(env, 4.0, FOCAL, (200, 200))
    photo[50, 60, 0] = np.nan
    with pytest.raises(ValueError, match=r"pixel \(60, 50\).*NaN"):
        alhazen.unwrap(photo, BALL, FOCAL, (64, 32), backend="cpu")
    with pytest.raises(ValueError, match="env"):
        alhazen.ball(np.full((8, 16, 3), np.nan, np.float32), 4.0, FOCAL, (20, 20))


@pytest.mark.parametrize(
    "kwargs",
    [
        {"focal": True},
        {"focal": "350"},
        {"ball": None},
        {"ball": "100,100,90"},
        {"size": "64x32"},
        {"size": (64.0, 32)},
        {"yaw": None},
        {"yaw": False},
        {"backend": 1},
    ],
)
def test_wrong_types_raise_type_error(env: np.ndarray, kwargs: dict) -> None:
    photo = alhazen.ball(env, 4.0, FOCAL, (200, 200))
    args = {"ball": BALL, "focal": FOCAL, "size": (64, 32), "backend": "cpu", **kwargs}
    with pytest.raises(TypeError):
        alhazen.unwrap(photo, **args)


def test_photos_must_be_float_images() -> None:
    with pytest.raises(TypeError, match="dtype uint8"):
        alhazen.unwrap(np.zeros((20, 20, 3), np.uint8), BALL, FOCAL)
    with pytest.raises(ValueError, match="shape"):
        alhazen.unwrap(np.zeros((20, 20), np.float32), BALL, FOCAL)
    with pytest.raises(TypeError):
        alhazen.unwrap(None, BALL, FOCAL)
    with pytest.raises(TypeError, match="distance"):
        alhazen.ball(np.zeros((8, 16, 3), np.float32), True, FOCAL, (20, 20))
    with pytest.raises(ValueError, match="distance"):
        alhazen.ball(np.zeros((8, 16, 3), np.float32), 0.5, FOCAL, (20, 20))


def test_unaligned_images_are_read_as_their_aligned_copies(env: np.ndarray) -> None:
    def unaligned(image: np.ndarray) -> np.ndarray:
        out = np.frombuffer(b"\0" + image.tobytes(), dtype=image.dtype, offset=1).reshape(image.shape)
        assert not out.flags.aligned and out.flags.c_contiguous
        return out

    photo = alhazen.ball(env, 4.0, FOCAL, (200, 200))
    assert same_bits(alhazen.ball(unaligned(env), 4.0, FOCAL, (200, 200)), photo)
    mine = alhazen.unwrap(photo, BALL, FOCAL, (128, 64), backend="cpu")
    assert same_bits(alhazen.unwrap(unaligned(photo), BALL, FOCAL, (128, 64), backend="cpu"), mine)
