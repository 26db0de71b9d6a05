//! `alhazen render` and bare `alhazen` end to end: the default path a
//! person runs, scene files, the summary, and clear errors with exit code 2.

mod common;

use common::temp_dir;

use std::path::Path;
use std::process::Command;

/// Runs the binary in `cwd`; returns (exit code, stdout, stderr).
fn run(cwd: &Path, args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_alhazen"))
        .current_dir(cwd)
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `--backend cpu` when GPU tests are skipped, so that the CLI path is
/// still tested without a GPU.
fn backend_args() -> Vec<&'static str> {
    if std::env::var(common::SKIP_ENV).is_ok_and(|v| v == "1") {
        eprintln!("GPU skipped ({}=1): rendering on the CPU", common::SKIP_ENV);
        vec!["--backend", "cpu"]
    } else {
        Vec::new()
    }
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

#[test]
fn bare_alhazen_renders_the_default_scene_into_out() {
    let tmp = temp_dir("bare");
    let dir = tmp.path().to_path_buf();
    let mut args = vec!["--resolution", "32x16"];
    args.extend(backend_args());
    let (code, stdout, stderr) = run(&dir, &args);
    assert_eq!(code, 0, "{stderr}");
    let out = dir.join("out");
    let default = alhazen::scene::Scene::default_scene().unwrap();
    // One line per written file, and the summary names every receiver set.
    for spec in &default.receivers {
        assert!(stdout.contains(&format!("  {} (", spec.name())), "{stdout}");
        for map in ["normal", "mask", "irradiance"] {
            let file = format!("{}.{map}.png", spec.name());
            assert!(out.join(&file).is_file(), "{file} missing");
            assert!(stdout.contains(&format!("out/{file}")), "{stdout}");
            image::open(out.join(&file)).unwrap();
        }
    }
    assert!(
        stdout.contains("wrote ") && stdout.contains("out/summary.json"),
        "{stdout}"
    );
    let summary = json(&out.join("summary.json"));
    assert_eq!(summary["scene"], "default");
    assert_eq!(
        summary["receivers"].as_array().unwrap().len(),
        default.receivers.len()
    );
    assert_eq!(
        summary["receivers"][0]["resolution"],
        serde_json::json!([32, 16])
    );
    for key in ["total_s", "gpu_wall_s", "cpu_reference_s", "png_s"] {
        assert!(
            summary["timing"][key].is_number(),
            "timing.{key}: {summary}"
        );
    }
    // The progress bar stays hidden when stdout is not a terminal.
    assert!(!stdout.contains(" left"), "{stdout}");
    // A second run replaces the files atomically and leaves no temporaries.
    let (code, _, stderr) = run(&dir, &args);
    assert_eq!(code, 0, "{stderr}");
    let hidden: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(hidden.is_empty(), "{hidden:?}");
}

#[test]
fn render_a_scene_file_with_npz_into_a_directory() {
    let tmp = temp_dir("scene");
    let dir = tmp.path().to_path_buf();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/sun.toml");
    let out = dir.join("maps");
    let mut args = vec![
        "render",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--resolution",
        "24x24",
        "--npz",
    ];
    args.extend(backend_args());
    let (code, stdout, stderr) = run(&dir, &args);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("scene \"sun\""), "{stdout}");
    assert!(stdout.contains("lawn (plane, 24 x 24)"), "{stdout}");
    let (shape, status) = alhazen::io::read_npz_f64(&out.join("lawn.npz"), "status").unwrap();
    assert_eq!(shape, [24, 24]);
    assert!(
        status.iter().all(|&s| s == 0.0 || s == 1.0),
        "a lawn below the ball is never inside it"
    );
    let summary = json(&out.join("summary.json"));
    let counts = &summary["receivers"][0]["lights"][0]["counts"];
    let lit = status.iter().filter(|&&s| s == 0.0).count() as u64;
    assert_eq!(counts["lit"].as_u64(), Some(lit));
    assert_eq!(summary["receivers"][0]["lights"][0]["kind"], "directional");
}

#[test]
fn default_scene_prints_a_scene_that_renders() {
    let tmp = temp_dir("print");
    let dir = tmp.path().to_path_buf();
    let (code, stdout, _) = run(&dir, &["default-scene"]);
    assert_eq!(code, 0);
    assert_eq!(stdout, alhazen::scene::DEFAULT_SCENE_TOML);
    let scene = alhazen::scene::Scene::from_toml(&stdout, "printed", &dir).unwrap();
    assert_eq!(scene.display_name(), "default");
}

#[test]
fn bad_scenes_and_arguments_exit_with_2_and_say_why() {
    let tmp = temp_dir("bad");
    let dir = tmp.path().to_path_buf();
    let write = |name: &str, text: &str| {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        path.to_str().unwrap().to_string()
    };
    let good = alhazen::scene::DEFAULT_SCENE_TOML;
    let unknown = write(
        "unknown.toml",
        &good.replace("radius = 1.0", "radius = 1.0\nshine = 2"),
    );
    let inside = write(
        "inside.toml",
        &good.replace("position = [2.0, 3.0, 2.0]", "position = [0.2, 0.3, 0.2]"),
    );
    let missing_points = write(
        "points.toml",
        &format!("{good}\n[[receivers]]\nkind = \"points\"\npath = \"nowhere.npy\"\n"),
    );
    let cases: &[(&[&str], &str)] = &[
        (&["render", &unknown], "unknown field `shine`"),
        (&["render", &inside], "lights[0].position"),
        (&["render", "missing.toml"], "missing.toml"),
        (
            &[
                "render",
                &missing_points,
                "--resolution",
                "8x4",
                "--backend",
                "cpu",
            ],
            "nowhere.npy",
        ),
        (&["--resolution", "0x16"], "receivers[0].resolution"),
    ];
    for (args, expected) in cases {
        let (code, _, stderr) = run(&dir, args);
        assert_eq!(code, 2, "{args:?}: {stderr}");
        assert!(
            stderr.contains(expected),
            "{args:?}: {stderr:?} should mention {expected:?}"
        );
    }
    // clap's own usage errors also exit with 2.
    let (code, _, stderr) = run(&dir, &["--resolution", "16by8"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("WIDTHxHEIGHT"), "{stderr}");
}
