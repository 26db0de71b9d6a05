//! `--precision f64` for `solve` and `render`, and `precision = "f64"` in
//! scenes: f64 receivers in, float64 normals out, at Earth scale where f32
//! receivers are decimetres off.

mod common;

use std::process::Command;

use alhazen::io::{npz_dtype, read_npz_f64, write_points_npy};
use alhazen::math::reference;
use alhazen::{Light, Setup, Sphere};
use common::temp_dir;
use glam::DVec3;

fn run(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_alhazen"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn skipped() -> bool {
    let skip = std::env::var(common::SKIP_ENV).is_ok_and(|v| v == "1");
    if skip {
        eprintln!("SKIPPED: {}=1", common::SKIP_ENV);
    }
    skip
}

#[test]
fn solve_precision_f64_writes_float64_normals_at_earth_scale() {
    if skipped() {
        return;
    }
    let tmp = temp_dir("precision");
    let dir = tmp.path();
    let earth = 6.371e6;
    // Receivers 10 m above the surface, a satellite 2.66e7 m from the centre.
    let points: Vec<DVec3> = (0..64)
        .map(|k| {
            let a = 0.01 * k as f64;
            DVec3::new(a.sin(), 0.3 * a.cos(), a.cos()).normalize() * (earth + 10.0)
        })
        .collect();
    let input = dir.join("points.npy");
    write_points_npy(&input, &Default::default(), &points).unwrap();
    let sat = "0,1.0e7,2.466e7";
    let sphere = format!("0,0,0,{earth}");
    let mut normals = Vec::new();
    for (backend, precision) in [("gpu", "f64"), ("cpu", "f32"), ("gpu", "f32")] {
        let out = dir.join(format!("{backend}-{precision}.npz"));
        let (code, stdout, stderr) = run(&[
            "solve",
            "--light",
            sat,
            "--sphere",
            &sphere,
            "--points",
            input.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--backend",
            backend,
            "--precision",
            precision,
        ]);
        assert_eq!(code, 0, "{backend} {precision}: {stdout}{stderr}");
        let dtype = npz_dtype(&out, "normal").unwrap();
        let expect = if backend == "gpu" && precision == "f32" {
            "<f4"
        } else {
            "<f8"
        };
        assert_eq!(dtype, expect, "{backend} {precision}");
        normals.push(read_npz_f64(&out, "normal").unwrap().1);
    }
    // f64 end to end agrees with the CPU f64 twin to ~1e-15; f32 is ~1e-7 off.
    let setup = Setup::new(
        Sphere::new(DVec3::ZERO, earth).unwrap(),
        Light::Point(DVec3::new(0.0, 1.0e7, 2.466e7)),
    )
    .unwrap();
    let light = setup.local_light().unwrap();
    let worst = |n: &[f64]| {
        points
            .iter()
            .enumerate()
            .map(|(i, &p)| {
                let r = reference::reflection_point(setup.sphere.to_local(p), &light);
                let g = DVec3::new(n[3 * i], n[3 * i + 1], n[3 * i + 2]);
                g.cross(r.normal).length()
            })
            .fold(0.0, f64::max)
    };
    let (f64_gpu, cpu, f32_gpu) = (worst(&normals[0]), worst(&normals[1]), worst(&normals[2]));
    eprintln!("worst angle: gpu f64 {f64_gpu:.2e}, cpu {cpu:.2e}, gpu f32 {f32_gpu:.2e}");
    assert!(f64_gpu < 1e-13 && cpu < 1e-13, "{f64_gpu:e} {cpu:e}");
    assert!(
        f32_gpu > 1e-9,
        "f32 should be visibly worse here: {f32_gpu:e}"
    );
}

/// Renders `scene` with `--npz`, checks that the normals are float64, and
/// returns the worst error of the error map of receiver set `set`.
fn render_f64(scene: &std::path::Path, out: &std::path::Path, set: &str) -> f64 {
    let (code, stdout, stderr) = run(&[
        "render",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--npz",
    ]);
    assert_eq!(code, 0, "{stdout}{stderr}");
    let npz = out.join(format!("{set}.npz"));
    assert_eq!(npz_dtype(&npz, "normal").unwrap(), "<f8");
    let (_, err) = read_npz_f64(&npz, "error").unwrap();
    err.iter()
        .copied()
        .filter(|e| e.is_finite())
        .fold(0.0, f64::max)
}

#[test]
fn render_precision_f64_runs_plane_and_environment_grids() {
    if skipped() {
        return;
    }
    let tmp = temp_dir("precision-render");
    let dir = tmp.path();
    let scene = dir.join("s.toml");
    std::fs::write(
        &scene,
        r#"
outputs = ["normal", "mask", "path_length", "error"]
precision = "f64"
[sphere]
centre = [0.0, 0.0, 6.371e6]
radius = 6.371e6
[[lights]]
position = [1.0e7, 0.0, 3.3e7]
[[receivers]]
kind = "plane"
corner = [-500.0, -500.0, 12742010.0]
edge_u = [1000.0, 0.0, 0.0]
edge_v = [0.0, 1000.0, 0.0]
resolution = [32, 32]
"#,
    )
    .unwrap();
    // The error map compares the f64 kernel with the reference at the same
    // f64 receivers: f64-level differences, not f32 input rounding.
    let worst = render_f64(&scene, &dir.join("out"), "plane");
    assert!(worst < 1e-12, "worst error {worst:e}");
    // An environment grid in f64 too: generated from the f64 table.
    let env = dir.join("env.toml");
    std::fs::write(
        &env,
        r#"
outputs = ["normal", "mask", "error"]
precision = "f64"
[sphere]
centre = [0.0, 0.0, 0.0]
radius = 1.0
[[lights]]
position = [0.0, 0.0, 3.0]
[[receivers]]
kind = "environment"
centre = [0.0, 0.0, 0.0]
radius = 5.0
resolution = [32, 16]
"#,
    )
    .unwrap();
    let worst = render_f64(&env, &dir.join("env-out"), "environment");
    assert!(worst < 1e-12, "environment grid: worst error {worst:e}");
}
