//! `alhazen solve` end to end: the exact CLI contract, and clear errors on bad input.

mod common;

use common::temp_dir;

use std::path::{Path, PathBuf};
use std::process::Command;

use alhazen::io::{npz_dtype, read_npz_f64, write_points_npy};
use glam::DVec3;

fn alhazen() -> Command {
    Command::new(env!("CARGO_BIN_EXE_alhazen"))
}

fn run(args: &[&str]) -> (i32, String, String) {
    let out = alhazen().args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn points_file(dir: &Path, points: &[DVec3]) -> PathBuf {
    let path = dir.join("points.npy");
    write_points_npy(&path, &Default::default(), points).unwrap();
    path
}

fn gpu_tests_skipped() -> bool {
    if std::env::var(common::SKIP_ENV).is_ok_and(|v| v == "1") {
        eprintln!("SKIPPED GPU part: {}=1", common::SKIP_ENV);
        return true;
    }
    false
}

#[test]
fn solve_writes_normal_and_status_for_both_backends() {
    let tmp = temp_dir("ok");
    let dir = tmp.path().to_path_buf();
    let points = [
        DVec3::new(3.0, 4.0, 0.0),  // lit, close to the shadow cone
        DVec3::new(-5.0, 0.0, 0.0), // right behind the sphere: shadowed
        DVec3::new(10.2, 0.5, 1.0), // inside (sphere at 10,0,0 radius 2)
        DVec3::new(0.0, 0.0, 9.0),  // lit
    ];
    let input = points_file(&dir, &points);
    for (backend, dtype) in [("cpu", "<f8"), ("gpu", "<f4")] {
        if backend == "gpu" && gpu_tests_skipped() {
            continue;
        }
        let out = dir.join(format!("{backend}.npz"));
        let (code, stdout, stderr) = run(&[
            "solve",
            "--light",
            "20,0,0",
            "--sphere",
            "10,0,0,2",
            "--points",
            input.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--backend",
            backend,
        ]);
        assert_eq!(code, 0, "{backend}: {stderr}");
        assert_eq!(stdout.lines().count(), 1, "one summary line: {stdout}");
        assert!(stdout.contains("4 receivers"), "{stdout}");
        assert_eq!(npz_dtype(&out, "normal").unwrap(), dtype);
        assert_eq!(npz_dtype(&out, "status").unwrap(), "|u1");
        let (shape, normal) = read_npz_f64(&out, "normal").unwrap();
        assert_eq!(shape, [4, 3]);
        let (shape, status) = read_npz_f64(&out, "status").unwrap();
        assert_eq!(shape, [4]);
        assert_eq!(status, [0.0, 1.0, 2.0, 0.0], "{backend}");
        assert!(normal[3..9].iter().all(|v| v.is_nan()));
        let n = DVec3::new(normal[9], normal[10], normal[11]);
        assert!((n.length() - 1.0).abs() < 1e-6);
        assert!(
            n.x > 0.0 && n.z > 0.0,
            "reflection faces light and receiver: {n}"
        );
    }
}

#[test]
fn solve_accepts_empty_input_and_directional_light() {
    let tmp = temp_dir("empty");
    let dir = tmp.path().to_path_buf();
    let input = points_file(&dir, &[]);
    let out = dir.join("out.npz");
    let (code, stdout, stderr) = run(&[
        "solve",
        "--light",
        "0,0,1",
        "--directional",
        "--points",
        input.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("0 receivers"));
    assert_eq!(read_npz_f64(&out, "normal").unwrap().0, [0, 3]);
    assert_eq!(read_npz_f64(&out, "status").unwrap().0, [0]);
}

#[test]
fn bad_input_gets_a_clear_error_and_exit_code_2() {
    let tmp = temp_dir("bad");
    let dir = tmp.path().to_path_buf();
    let good = points_file(&dir, &[DVec3::new(3.0, 0.0, 0.0)]);
    let nan = dir.join("nan.npy");
    write_points_npy(
        &nan,
        &Default::default(),
        &[DVec3::new(3.0, 0.0, 0.0), DVec3::new(f64::NAN, 0.0, 0.0)],
    )
    .unwrap();
    let wrong_shape = dir.join("shape.npy");
    npyz::to_file_1d(&wrong_shape, vec![1.0f64, 2.0]).unwrap();
    let out = dir.join("out.npz");
    let (g, o, n, w) = (
        good.to_str().unwrap(),
        out.to_str().unwrap(),
        nan.to_str().unwrap(),
        wrong_shape.to_str().unwrap(),
    );
    let cases: &[(&[&str], &str)] = &[
        (
            &[
                "solve",
                "--light",
                "3,0,0",
                "--points",
                "missing.npy",
                "--out",
                o,
                "--backend",
                "cpu",
            ],
            "missing.npy",
        ),
        (
            &[
                "solve",
                "--light",
                "3,0,0",
                "--points",
                w,
                "--out",
                o,
                "--backend",
                "cpu",
            ],
            "shape (n, 3)",
        ),
        (
            &[
                "solve",
                "--light",
                "3,0,0",
                "--points",
                n,
                "--out",
                o,
                "--backend",
                "cpu",
            ],
            "row 1",
        ),
        (
            &[
                "solve",
                "--light",
                "0.5,0,0",
                "--points",
                g,
                "--out",
                o,
                "--backend",
                "cpu",
            ],
            "inside or on the sphere",
        ),
        (
            &[
                "solve", "--light", "3,0,0", "--sphere", "0,0,0,0", "--points", g, "--out", o,
            ],
            "radius",
        ),
        (
            &[
                "solve", "--light", "3,0,0", "--sphere", "0,0,0,-1", "--points", g, "--out", o,
            ],
            "radius",
        ),
        (
            &["solve", "--light", "nan,0,0", "--points", g, "--out", o],
            "not finite",
        ),
        (
            &[
                "solve",
                "--light",
                "0,0,0",
                "--directional",
                "--points",
                g,
                "--out",
                o,
                "--backend",
                "cpu",
            ],
            "zero",
        ),
        (
            &[
                "solve",
                "--light",
                "3,0,0",
                "--points",
                g,
                "--out",
                g,
                "--backend",
                "cpu",
            ],
            "overwrite",
        ),
    ];
    for (args, needle) in cases {
        let (code, _, stderr) = run(args);
        assert_ne!(code, 0, "{args:?} should fail");
        assert_ne!(code, 101, "{args:?} panicked: {stderr}");
        assert!(code == 2, "{args:?}: exit code {code}, {stderr}");
        assert!(
            stderr.contains(needle),
            "{args:?}: expected '{needle}' in: {stderr}"
        );
        let first = stderr.lines().next().unwrap_or_default();
        assert!(
            first.starts_with("error:") && first.contains(needle),
            "one clear line: {stderr}"
        );
    }
    assert!(!out.exists(), "no output on failure");
}

#[test]
fn missing_gpu_backend_exits_3_with_an_install_hint_and_auto_falls_back() {
    let tmp = temp_dir("nogpu");
    let dir = tmp.path().to_path_buf();
    let input = points_file(&dir, &[DVec3::new(2.0, 0.0, 2.0)]);
    let out = dir.join("out.npz");
    let args = [
        "solve",
        "--light",
        "3,0,0",
        "--points",
        input.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    // No Metal adapter exists on Linux: the GPU backend must fail clearly.
    let run_with = |extra: &[&str]| {
        alhazen()
            .args(args)
            .args(extra)
            .env("WGPU_BACKEND", "metal")
            .output()
            .unwrap()
    };
    let failed = run_with(&[]);
    let stderr = String::from_utf8_lossy(&failed.stderr);
    assert_eq!(failed.status.code(), Some(3), "{stderr}");
    assert!(
        stderr.contains("mesa-vulkan-drivers") && stderr.contains("--backend cpu"),
        "{stderr}"
    );
    assert!(!out.exists());
    let auto = run_with(&["--backend", "auto"]);
    let stderr = String::from_utf8_lossy(&auto.stderr);
    assert_eq!(auto.status.code(), Some(0), "{stderr}");
    assert!(
        stderr.contains("warning") && stderr.contains("falling back"),
        "{stderr}"
    );
    assert!(String::from_utf8_lossy(&auto.stdout).contains("(cpu)"));
    assert_eq!(npz_dtype(&out, "normal").unwrap(), "<f8");
}

/// A backend name that wgpu does not know in `WGPU_BACKEND` is an error
/// that names it, for `auto` too, not a log line and no adapter.
#[test]
fn an_unknown_wgpu_backend_is_an_error_naming_it() {
    let tmp = temp_dir("badbackend");
    let dir = tmp.path().to_path_buf();
    let input = points_file(&dir, &[DVec3::new(2.0, 0.0, 2.0)]);
    let out = dir.join("out.npz");
    for backend in ["gpu", "auto"] {
        let run = alhazen()
            .args([
                "solve",
                "--light",
                "3,0,0",
                "--backend",
                backend,
                "--points",
            ])
            .args([input.to_str().unwrap(), "--out", out.to_str().unwrap()])
            .env("WGPU_BACKEND", "vulkan, bogus")
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(!run.status.success(), "{backend}: {stderr}");
        assert!(
            stderr.contains("WGPU_BACKEND: unknown wgpu backend 'bogus'"),
            "{backend}: {stderr}"
        );
        assert!(!out.exists());
    }
}

/// `--backend auto` on a software adapter (lavapipe) runs the CPU backend
/// and says so in one note; `--backend gpu` runs on the adapter. On a
/// hardware GPU, `auto` runs the kernel and says nothing. The f64 backends
/// take receivers beyond the f32 kernel's 1e30 radii, which it refuses.
#[test]
fn auto_prefers_the_cpu_to_a_software_adapter_and_f64_takes_any_distance() {
    if gpu_tests_skipped() {
        return;
    }
    let tmp = temp_dir("auto");
    let dir = tmp.path().to_path_buf();
    let input = points_file(
        &dir,
        &[DVec3::new(0.0, 0.0, 9.0), DVec3::new(3e35, 0.0, 2e35)],
    );
    let out = dir.join("out.npz");
    let solve = |extra: &[&str]| {
        let mut args = vec![
            "solve",
            "--light",
            "0,0,5",
            "--points",
            input.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend(extra);
        run(&args)
    };
    let (code, stdout, stderr) = solve(&["--backend", "gpu", "-v"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("row 1") && stderr.contains("beyond f32 range"),
        "{stderr}"
    );
    let software = stderr.contains(", Cpu");
    let (code, stdout_auto, stderr) = solve(&["--backend", "auto"]);
    assert_eq!(code, 0, "{stderr}");
    if software {
        assert_eq!(stderr.matches("note:").count(), 1, "{stderr}");
        assert!(
            stderr.contains("software") && !stderr.contains("warning"),
            "{stderr}"
        );
        assert!(stdout_auto.contains("(cpu)"), "{stdout_auto}");
    } else {
        assert!(
            stderr.is_empty() && stdout_auto.contains("(gpu"),
            "{stdout} {stderr}"
        );
    }
    for extra in [
        &["--backend", "cpu"][..],
        &["--backend", "gpu", "--precision", "f64"],
    ] {
        let (code, _, stderr) = solve(extra);
        assert_eq!(code, 0, "{extra:?}: {stderr}");
        assert_eq!(
            read_npz_f64(&out, "status").unwrap().1,
            [0.0, 0.0],
            "{extra:?}"
        );
    }
}
