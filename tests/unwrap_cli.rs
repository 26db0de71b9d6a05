//! `alhazen ball` and `alhazen unwrap` end to end: the files they write,
//! `--detect`, the two-shot merge on the command line, and inputs that
//! must fail with exit code 2 and write nothing.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use alhazen::eval::probe::{decode, direction_coded};
use alhazen::probe::{Image, map_direction, read_image, write_image};
use common::temp_dir;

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

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A direction-coded environment map as an EXR in `dir`.
fn env_file(dir: &Path) -> PathBuf {
    let path = dir.join("env.exr");
    write_image(&path, &direction_coded([512, 256]), &Default::default()).unwrap();
    path
}

/// A 200 × 200 photo of a ball at 4 radii, f = 350 (radius 90.4 px).
fn photo_file(dir: &Path, env: &Path, name: &str, yaw: &str) -> PathBuf {
    let out = dir.join(name);
    let (code, stdout, stderr) = run(&[
        "ball",
        s(env),
        "--distance",
        "4",
        "--focal",
        "350",
        "--size",
        "200x200",
        "--yaw",
        yaw,
        "--out",
        s(&out),
    ]);
    assert_eq!(code, 0, "{stdout}{stderr}");
    assert!(stdout.contains("--ball 100,100,90.3"), "{stdout}");
    out
}

#[test]
fn ball_then_unwrap_round_trips_and_detect_finds_the_ball() {
    let tmp = temp_dir("unwrap-cli");
    let dir = tmp.path();
    let env = env_file(dir);
    let photo = photo_file(dir, &env, "photo.exr", "0");
    let p = read_image(&photo).unwrap();
    assert_eq!((p.width, p.height, p.channels), (200, 200, 4));
    assert_eq!(p.pixel(0, 0), &[0.0; 4]);
    let out = dir.join("map.exr");
    let preview = dir.join("map.png");
    let (code, stdout, stderr) = run(&[
        "unwrap",
        s(&photo),
        "--detect",
        "--focal",
        "350",
        "--size",
        "256x128",
        "--backend",
        "cpu",
        "--out",
        s(&out),
        "--preview",
        s(&preview),
    ]);
    assert_eq!(code, 0, "{stdout}{stderr}");
    // The printed silhouette, within half a pixel of (100, 100, 90.35).
    let found = stdout
        .split("ball found at ")
        .nth(1)
        .unwrap_or_else(|| panic!("{stdout}"));
    let nums: Vec<f64> = found
        .split([',', ' '])
        .filter_map(|t| t.parse().ok())
        .take(3)
        .collect();
    assert!(
        (nums[0] - 100.0).abs() < 0.5 && (nums[1] - 100.0).abs() < 0.5,
        "{stdout}"
    );
    assert!((nums[2] - 90.35).abs() < 0.5, "{stdout}");
    let map = read_image(&out).unwrap();
    assert_eq!((map.width, map.height, map.channels), (256, 128, 4));
    assert!(preview.exists());
    // The middle of the ball: the map's left edge, on the equator.
    let px = map.pixel(0, 64);
    assert_eq!(px[3], 1.0);
    let err = decode(px).angle_between(map_direction([256, 128], 0, 64));
    assert!(err < 2e-3, "{err} {px:?}");
    // The blind cone, straight behind the ball.
    assert_eq!(map.pixel(128, 64), &[0.0; 4]);
}

#[test]
fn two_photos_ninety_degrees_apart_leave_no_blind_cone() {
    let tmp = temp_dir("unwrap-two");
    let dir = tmp.path();
    let env = env_file(dir);
    let a = photo_file(dir, &env, "a.exr", "0");
    let b = photo_file(dir, &env, "b.exr", "90");
    let out = dir.join("map.hdr");
    let (code, stdout, stderr) = run(&[
        "unwrap",
        s(&a),
        s(&b),
        "--ball",
        "100,100,90.35",
        "--ball",
        "100,100,90.35",
        "--focal",
        "350",
        "--yaw",
        "0",
        "--yaw",
        "90",
        "--size",
        "128x64",
        "--backend",
        "cpu",
        "--out",
        s(&out),
    ]);
    assert_eq!(code, 0, "{stdout}{stderr}");
    assert!(stdout.contains("100.0 % of its pixels seen"), "{stdout}");
    let map = read_image(&out).unwrap();
    assert_eq!(map.channels, 3);
}

/// Every refusal: exit code 2, a message naming what is wrong, no output.
#[test]
fn bad_inputs_fail_with_code_2_and_write_nothing() {
    let tmp = temp_dir("unwrap-bad");
    let dir = tmp.path();
    let env = env_file(dir);
    let photo = photo_file(dir, &env, "photo.exr", "0");
    let corrupt = dir.join("corrupt.exr");
    let mut bytes = std::fs::read(&photo).unwrap();
    bytes.truncate(bytes.len() / 3);
    std::fs::write(&corrupt, &bytes).unwrap();
    let nan = dir.join("nan.exr");
    let mut img: Image = read_image(&photo).unwrap();
    img.data[(50 * 200 + 60) * 4] = f32::NAN;
    write_image(&nan, &img, &Default::default()).unwrap();
    let out = dir.join("out.exr");
    let p = s(&photo);
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec![p, "--ball", "300,100,50", "--focal", "350"],
            "outside the 200 x 200 photo",
        ),
        (
            vec![p, "--ball", "100,100,0", "--focal", "350"],
            "must be > 0",
        ),
        (
            vec![p, "--ball", "100,100,-4", "--focal", "350"],
            "must be > 0",
        ),
        (
            vec![p, "--ball", "100,100,150", "--focal", "350"],
            "larger than the 200 x 200 photo",
        ),
        (vec![p, "--ball", "100,100,90", "--focal", "0"], "--focal"),
        (
            vec![p, "--ball", "100,100,90", "--focal", "-350"],
            "--focal",
        ),
        (vec![p, "--ball", "100,100,90", "--fov", "0"], "--fov"),
        (
            vec![s(&corrupt), "--ball", "100,100,90", "--focal", "350"],
            "corrupt.exr",
        ),
        (
            vec![s(&nan), "--ball", "100,100,90", "--focal", "350"],
            "pixel (60, 50)",
        ),
        (
            vec![p, p, "--ball", "100,100,90", "--focal", "350"],
            "2 photos",
        ),
    ];
    for (args, message) in cases {
        let mut all = vec!["unwrap"];
        all.extend(args);
        all.extend(["--backend", "cpu", "--size", "64x32", "--out", s(&out)]);
        let (code, stdout, stderr) = run(&all);
        assert_eq!(code, 2, "{all:?}: {stdout}{stderr}");
        assert!(stderr.contains(message), "{all:?}: {stderr}");
        assert!(!out.exists(), "{all:?} wrote {}", out.display());
        let left: Vec<_> = std::fs::read_dir(dir)
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .collect();
        assert_eq!(left.len(), 4, "{all:?} left {left:?}");
    }
    // ball: a distance inside the ball, and an output over its input.
    let (code, _, stderr) = run(&[
        "ball",
        s(&env),
        "--distance",
        "0.5",
        "--focal",
        "100",
        "--size",
        "64x64",
        "--out",
        s(&out),
    ]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("--distance"), "{stderr}");
    let (code, _, stderr) = run(&[
        "ball",
        s(&env),
        "--distance",
        "4",
        "--focal",
        "100",
        "--size",
        "64x64",
        "--out",
        s(&env),
    ]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("refusing to overwrite"), "{stderr}");
    assert!(!out.exists());
}
