"""Strict arguments: the wrong kind of value is a TypeError, a bad value a
ValueError naming the argument; nothing is guessed, nothing is ignored
without a word, and every check is made before any work."""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np
import pytest

import alhazen
from alhazen import _checks
from conftest import run_cli, same_bits, scattered_points

GOOD = np.array([[2.0, 0.0, 2.0], [0.0, 0.0, -3.0]])
LIGHT = (0.0, 0.0, 3.0)

SCENE = """
name = "args"
outputs = ["normal", "mask"]

[sphere]
centre = [0.0, 0.0, 0.5]
radius = 0.5

[[lights]]
position = [1.5, 0.8, 2.0]

[[receivers]]
kind = "plane"
name = "wall"
corner = [-1.2, -2.0, 0.0]
edge_u = [0.0, 4.0, 0.0]
edge_v = [0.0, 0.0, 2.5]
resolution = [16, 8]
"""


def solve_cpu(points=GOOD, light=LIGHT, **kw):
    return alhazen.solve(points, light, backend="cpu", **kw)


# --- flags are bools --------------------------------------------------------

@pytest.mark.parametrize("value", ["False", "True", 0, 1, None, 1.0, [True]])
def test_directional_must_be_a_bool(value):
    with pytest.raises(TypeError, match="directional: expected True or False"):
        solve_cpu(directional=value)


def test_numpy_bools_are_bools():
    a = solve_cpu(directional=np.bool_(True))
    b = solve_cpu(directional=True)
    assert same_bits(a[0], b[0]) and same_bits(a[1], b[1])
    c = solve_cpu(directional=np.False_)
    d = solve_cpu(directional=False)
    assert same_bits(c[0], d[0])


# --- None, strings and masks are refused --------------------------------------

@pytest.mark.parametrize("kw,match", [
    ({"points": None}, "points: expected an array of shape"),
    ({"light": None}, "light: expected 3 numbers, got NoneType"),
    ({"sphere": None}, r"sphere: expected \(centre, radius\)"),
    ({"sphere": (None, 1.0)}, "sphere centre: expected 3 numbers"),
    ({"sphere": ((0, 0, 0), None)}, "sphere radius: expected a number"),
    ({"precision": None}, "precision: expected a str"),
    ({"backend": None}, "backend: expected a str"),
    ({"points": [[1.0, None, 2.0]]}, "points: expected an array"),
])
def test_none_is_a_type_error(kw, match):
    args = {"points": GOOD, "light": LIGHT, "backend": "cpu", **kw}
    with pytest.raises(TypeError, match=match):
        alhazen.solve(args.pop("points"), args.pop("light"), **args)


@pytest.mark.parametrize("kw,match", [
    ({"points": [["1", "2", "3"]]}, "points: expected an array of shape .n, 3., got an array of <U1"),
    ({"points": "1,2,3"}, "points: expected an array of shape .n, 3., got str"),
    ({"points": [[b"1", b"2", b"3"]]}, "points: expected an array"),
    ({"points": [[True, False, True]]}, "points: expected an array of shape .n, 3., got an array of bool"),
    ({"points": [[1 + 2j, 0, 0]]}, "points: expected an array of shape .n, 3., got an array of complex"),
    ({"light": ("0", "0", "3")}, "light: expected 3 numbers"),
    ({"light": "up"}, "light: expected 3 numbers, got str"),
    ({"sphere": "ab"}, r"sphere: expected \(centre, radius\), e.g. \(\(0, 0, 0\), 1.0\), got str 'ab'"),
    ({"sphere": ("abc", 1.0)}, "sphere centre: expected 3 numbers, got str"),
    ({"sphere": ((0, 0, 0), "1")}, "sphere radius: expected a number, got str"),
    ({"sphere": 1.0}, r"sphere: expected \(centre, radius\)"),
])
def test_strings_and_other_kinds_are_type_errors(kw, match):
    args = {"points": GOOD, "light": LIGHT, **kw}
    with pytest.raises(TypeError, match=match):
        solve_cpu(args.pop("points"), args.pop("light"), **args)


@pytest.mark.parametrize("radius", [True, False, np.True_])
def test_a_bool_radius_is_refused(radius):
    with pytest.raises(TypeError, match="sphere radius: expected a number, got bool"):
        solve_cpu(sphere=((0, 0, 0), radius))


def test_numbers_of_every_numpy_kind_are_numbers():
    base = solve_cpu(sphere=((0.0, 0.0, 0.0), 1.0))
    for sphere in [((0, 0, 0), 1), (np.zeros(3, dtype=np.int32), np.float32(1.0)),
                   ([np.float64(0)] * 3, np.array(1.0)), (np.zeros((1, 3)), np.int64(1))]:
        n, s = solve_cpu(sphere=sphere)
        assert same_bits(n, base[0]) and same_bits(s, base[1]), sphere


def test_masked_arrays_are_refused():
    masked = np.ma.masked_array(np.tile([2.0, 0.0, 2.0], (4, 1)), mask=False)
    masked[1, 0] = np.ma.masked
    with pytest.raises(TypeError, match=r"points: masked arrays are not supported .*np.ma.compress_rows"):
        solve_cpu(masked)
    with pytest.raises(TypeError, match="light: masked arrays"):
        solve_cpu(light=np.ma.masked_array([0.0, 0.0, 3.0]))
    # The way out that the message gives works.
    n, s = solve_cpu(np.ma.compress_rows(masked))
    assert s.shape == (3,)


def test_wrong_lengths_are_value_errors():
    with pytest.raises(ValueError, match="light: expected 3 numbers, got 2"):
        solve_cpu(light=(0, 3))
    with pytest.raises(ValueError, match="sphere centre: expected 3 numbers, got 2"):
        solve_cpu(sphere=((0, 0), 1.0))
    with pytest.raises(ValueError, match=r"sphere: expected \(centre, radius\), .*got 4 items"):
        solve_cpu(sphere=(0, 0, 0, 1.0))
    with pytest.raises(ValueError, match="points: expected an array of shape"):
        solve_cpu([[1, 2, 3], [1, 2]])


def test_a_bad_dtype_is_refused_before_the_outputs_are_made():
    """10¹⁰ broadcast rows of int64: the outputs would be 240 GB."""
    huge = np.broadcast_to(np.zeros(3, dtype=np.int64), (10**10, 3))
    with pytest.raises(ValueError, match="^points: expected float32 or float64, found dtype '<i8'$"):
        solve_cpu(huge)


# --- unaligned arrays are read as their aligned copies ---------------------------

def unaligned(array: np.ndarray) -> np.ndarray:
    """``array``'s values in a read-only array whose elements are not
    aligned, as ``np.frombuffer`` gives from a buffer at an odd offset."""
    raw = b"\0" + array.tobytes()
    out = np.frombuffer(raw, dtype=array.dtype, offset=1).reshape(array.shape)
    assert not out.flags.aligned and out.flags.c_contiguous
    return out


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_an_unaligned_array_is_solved_as_its_aligned_copy(solver, dtype):
    points = scattered_points(3000, seed=9).astype(dtype)
    odd = unaligned(points)
    # What reaches the native side is aligned (reading an unaligned one
    # there would be undefined behaviour, however its results came out).
    assert _checks.points(odd).flags.aligned and _checks.points(odd[::2]).flags.aligned
    n, s = solver.solve(odd, LIGHT)
    n0, s0 = solver.solve(points, LIGHT)
    assert same_bits(n, n0) and same_bits(s, s0)
    assert np.bincount(s0, minlength=3).min() > 0  # lit, shadowed and inside rows
    # Strided and big-endian unaligned arrays too.
    assert same_bits(solver.solve(odd[::2], LIGHT)[0], n0[::2])
    swapped = unaligned(points.astype(points.dtype.newbyteorder(">")))
    assert same_bits(solver.solve(swapped, LIGHT)[0], n0)


# --- an empty list is n = 0 ---------------------------------------------------

@pytest.mark.parametrize("empty", [[], (), np.array([]).tolist()])
def test_an_empty_list_is_no_points(solver, backend, empty):
    n, s = solver.solve(empty, LIGHT)
    assert n.shape == (0, 3) and s.shape == (0,) and s.dtype == np.uint8
    assert n.dtype == (np.float32 if backend == "gpu" else np.float64)


def test_an_empty_ndarray_of_another_shape_is_refused_as_the_cli_does():
    with pytest.raises(ValueError, match=r"points: expected an array of shape \(n, 3\), found \[0\]"):
        solve_cpu(np.zeros(0))
    with pytest.raises(ValueError, match=r"found \[1, 0\]"):
        solve_cpu([[]])


# --- messages print numbers in short form --------------------------------------

def test_a_huge_radius_is_reported_in_short_form(cli, tmp_path):
    with pytest.raises(ValueError) as e:
        solve_cpu(sphere=((0, 0, 0), 1e300))
    message = str(e.value)
    assert message == (
        "the light is inside or on the sphere "
        "(distance from the centre 2.9999999999999996e-300 radii, must be > 1)"
    )
    np.save(tmp_path / "in.npy", GOOD)
    p = run_cli(cli, "solve", "--light", "0,0,3", "--sphere", "0,0,0,1e300", "--points",
                str(tmp_path / "in.npy"), "--out", str(tmp_path / "out.npz"), "--backend", "cpu")
    assert p.returncode == 2 and p.stderr.strip() == f"error: {message}"


def test_messages_show_long_arguments_shortly():
    with pytest.raises(TypeError) as e:
        solve_cpu(sphere="x" * 10_000)
    assert len(str(e.value)) < 200


# --- render: scene= is a file, text= is TOML ----------------------------------

def test_render_reads_a_file_or_text(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(SCENE)
    a = alhazen.render(path, backend="cpu")
    b = alhazen.render(str(path), backend="cpu")
    c = alhazen.render(text=SCENE, backend="cpu")
    d = alhazen.render(scene=tmp_path / "s.toml", backend="cpu")
    for r in (b, c, d):
        assert same_bits(a["wall"]["normal"], r["wall"]["normal"])


def test_render_a_missing_file_or_a_directory(tmp_path):
    missing = tmp_path / "x" / "nope.scene"
    with pytest.raises(FileNotFoundError) as e:
        alhazen.render(str(missing), backend="cpu")
    assert e.value.filename == str(missing)
    with pytest.raises(IsADirectoryError) as e:
        alhazen.render(tmp_path, backend="cpu")
    assert e.value.filename == str(tmp_path)
    # TOML text where the path goes: the error says where text goes.
    for text in (SCENE, 'name = "x"'):
        with pytest.raises(OSError) as e:
            alhazen.render(text, backend="cpu")
        assert e.value.__notes__ == ["scene= is a file path; pass TOML text as text="]


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads every file")
def test_render_an_unreadable_file(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(SCENE)
    path.chmod(0)
    with pytest.raises(PermissionError):
        alhazen.render(path, backend="cpu")


def test_render_scene_and_text_are_one_or_the_other(tmp_path):
    with pytest.raises(TypeError, match="scene= .* or as text="):
        alhazen.render(backend="cpu")
    path = tmp_path / "s.toml"
    path.write_text(SCENE)
    with pytest.raises(TypeError, match="not both"):
        alhazen.render(path, text=SCENE, backend="cpu")
    with pytest.raises(TypeError, match="text: expected TOML text"):
        alhazen.render(text=path, backend="cpu")
    with pytest.raises(TypeError, match="scene: expected the path"):
        alhazen.render(3, backend="cpu")
    with pytest.raises(TypeError, match="out: expected a directory path"):
        alhazen.render(text=SCENE, out=3, backend="cpu")
    with pytest.raises(TypeError):
        alhazen.render(path, tmp_path)  # out is keyword-only


# --- resolution: two positive integers, named in the message -------------------

@pytest.mark.parametrize("resolution", [(-1, 5), (1e10, 1), (2.7, 3.9), (0, 4), (4.0, 4),
                                        (2**32, 1), (1, 2, 3), np.array([-3, 4])])
def test_resolution_values(resolution):
    with pytest.raises(ValueError, match="^resolution: "):
        alhazen.render(text=SCENE, resolution=resolution, backend="cpu")


def test_resolution_beyond_the_grid_limit_names_the_argument_and_the_field():
    with pytest.raises(ValueError, match=r"^resolution: scene: receivers\[0\].resolution: 20000 × 4: "
                                         r"each side must be 1 to 16384$"):
        alhazen.render(text=SCENE, resolution=(20000, 4), backend="cpu")


@pytest.mark.parametrize("resolution", [7, "256x128", (None, 4), (True, 4), ("8", "4")])
def test_resolution_kinds(resolution):
    with pytest.raises(TypeError, match="^resolution: expected"):
        alhazen.render(text=SCENE, resolution=resolution, backend="cpu")


def test_resolution_accepts_numpy_integers():
    r = alhazen.render(text=SCENE, resolution=np.array([8, 4]), backend="cpu")
    assert r["wall"]["status"].shape == (4, 8)
    r = alhazen.render(text=SCENE, resolution=(np.uint16(6), 2), backend="cpu")
    assert r["wall"]["status"].shape == (2, 6)


def test_resolution_on_points_only_warns_at_the_callers_line(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    np.save("p.npy", GOOD)
    scene = SCENE.split("[[receivers]]")[0] + '[[receivers]]\nkind = "points"\npath = "p.npy"\n'
    with pytest.warns(UserWarning, match="resolution: the scene has only points receivers") as w:
        result = alhazen.render(text=scene, resolution=(8, 4), backend="cpu")
    assert w[0].filename == __file__
    assert result["points"]["status"].shape == (2,)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        alhazen.render(text=scene, backend="cpu")  # no resolution, no warning


# --- render: names checked before any work; nothing said of deleted files ------

def test_a_receiver_named_summary_is_refused_before_any_work(tmp_path):
    scene = SCENE.replace('name = "wall"', 'name = "summary"')
    out = tmp_path / "out"
    with pytest.raises(ValueError, match=r"^scene: receivers\[0\].name: `summary` is the key of the summary"):
        alhazen.render(text=scene, out=out, backend="cpu")
    assert not out.exists()
    # With two lights the keys are summary.light1 and summary.light2: no clash.
    two = scene.replace("[[receivers]]", "[[lights]]\ndirection = [0.0, 0.0, 1.0]\n\n[[receivers]]", 1)
    result = alhazen.render(text=two, backend="cpu")
    assert {"summary.light1", "summary.light2"} <= set(result)


def test_render_without_out_names_no_file(tmp_path):
    result = alhazen.render(text=SCENE, backend="cpu")
    summary = result["summary"]
    assert "out_dir" not in summary
    assert all("files" not in r for r in summary["receivers"])
    kept = alhazen.render(text=SCENE, out=tmp_path / "o", backend="cpu")["summary"]
    assert Path(kept["out_dir"]) == tmp_path / "o"
    files = [Path(f) for r in kept["receivers"] for f in r["files"]]
    assert files and all(f.is_file() for f in files)


def test_render_write_errors_are_os_errors(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(OSError):
        alhazen.render(text=SCENE, out=blocker / "sub", backend="cpu")
