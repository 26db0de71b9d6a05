"""alhazen.render: arrays and summary from a scene, PNGs only with `out`."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest

import alhazen
from conftest import run_cli, same_bits

SCENE = """
name = "py"
outputs = ["normal", "mask", "irradiance", "path_length"]

[sphere]
centre = [0.0, 0.0, 0.5]
radius = 0.5

[[lights]]
position = [1.5, 0.8, 2.0]
intensity = 5.0

[[receivers]]
kind = "plane"
name = "wall"
corner = [-1.2, -2.0, 0.0]
edge_u = [0.0, 4.0, 0.0]
edge_v = [0.0, 0.0, 2.5]
resolution = [64, 40]

[[receivers]]
kind = "environment"
name = "env"
centre = [0.0, 0.0, 0.5]
radius = 10.0
resolution = [64, 32]
"""

TWO_LIGHTS = SCENE.replace(
    "[[receivers]]",
    "[[lights]]\ndirection = [0.0, -0.6, 0.8]\nintensity = 1000.0\n\n[[receivers]]",
    1,
)


@pytest.fixture
def no_stray_temp(tmp_path, monkeypatch):
    """Temporary directories go under tmp_path/tmp, which must end empty."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    yield tmp
    assert list(tmp.iterdir()) == []


def test_render_returns_arrays_and_writes_nothing(no_stray_temp, backend, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    before = set(tmp_path.iterdir())
    result = alhazen.render(text=SCENE, backend=backend)
    assert set(tmp_path.iterdir()) == before
    summary = result["summary"]
    assert summary["backend"] == backend
    assert [s["name"] for s in summary["receivers"]] == ["wall", "env"]
    assert "out_dir" not in summary and not any("files" in s for s in summary["receivers"])
    wall, env = result["wall"], result["env"]
    assert wall["normal"].shape == (40, 64, 3) and env["status"].shape == (32, 64)
    assert wall["status"].dtype == np.uint8 and wall["mask"] is wall["status"]
    float_type = np.float32 if backend == "gpu" else np.float64
    assert wall["normal"].dtype == float_type and wall["irradiance"].dtype == float_type
    counts = summary["receivers"][0]["lights"][0]["counts"]
    for code, name in enumerate(["lit", "shadowed", "inside"]):
        assert counts[name] == np.count_nonzero(wall["status"] == code)
    lit = wall["status"] == 0
    assert lit.any()
    i = np.nanmax(wall["irradiance"][lit])
    assert np.isclose(i, summary["receivers"][0]["lights"][0]["irradiance"]["max"], rtol=1e-6)
    assert np.all(np.isnan(wall["normal"][~lit])) and not np.any(np.isnan(wall["normal"][lit]))


def test_render_matches_the_cli(cli, tmp_path, backend):
    scene = tmp_path / "scene.toml"
    scene.write_text(SCENE)
    p = run_cli(cli, "render", str(scene), "--out", str(tmp_path / "cli"), "--npz",
                "--backend", backend, "--resolution", "32x16")
    assert p.returncode == 0, p.stderr
    out = tmp_path / "py"
    result = alhazen.render(scene, out=out, resolution=(32, 16), backend=backend)
    for name in ("wall", "env"):
        with np.load(tmp_path / "cli" / f"{name}.npz") as z:
            assert set(z.files) <= set(result[name])
            for key in z.files:
                assert same_bits(z[key], result[name][key]), (name, key)
        assert result[name]["normal"].shape[:2] == (16, 32)
    pngs = sorted(f.name for f in out.glob("*.png"))
    assert pngs == sorted(f.name for f in (tmp_path / "cli").glob("*.png")) and pngs
    assert (out / "summary.json").is_file() and (out / "wall.npz").is_file()


def test_render_two_lights_and_a_scene_file(tmp_path, cpu_solver):
    scene = tmp_path / "two.toml"
    scene.write_text(TWO_LIGHTS)
    result = alhazen.render(str(scene), resolution=(16, 8), backend="cpu")
    assert {"wall.light1", "wall.light2", "env.light1", "env.light2"} <= set(result)
    assert result["summary"]["scene"] == "py"
    assert result["wall.light2"]["irradiance"].shape == (8, 16)


def test_render_bad_scene(tmp_path):
    with pytest.raises(ValueError, match=r"^scene: sphere.radius"):
        alhazen.render(text=SCENE.replace("radius = 0.5", "radius = -0.5"), backend="cpu")
    with pytest.raises(ValueError, match="^scene: not a valid scene"):
        alhazen.render(text="name = [", backend="cpu")
    bad = tmp_path / "bad.toml"
    bad.write_text(SCENE.replace("radius = 0.5", "radius = -0.5"))
    with pytest.raises(ValueError, match=f"^{bad}: sphere.radius"):
        alhazen.render(bad, backend="cpu")
    with pytest.raises(FileNotFoundError):
        alhazen.render("missing.toml", backend="cpu")


def test_render_points_set(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    pts = np.array([[2.0, 0.0, 2.0], [-3.0, -1.6, -2.5], [0.1, 0.0, 0.5]])
    np.save(tmp_path / "probes.npy", pts)
    scene = SCENE.split("[[receivers]]")[0] + '[[receivers]]\nkind = "points"\npath = "probes.npy"\n'
    result = alhazen.render(text=scene, backend="cpu")
    assert result["points"]["status"].tolist() == [0, 1, 2]
    assert Path("probes.npy").is_file()
