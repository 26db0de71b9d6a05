//! `alhazen render --format exr`: the float maps hold exactly the data of
//! the `.npz` arrays (f32 bit for bit from the f32 GPU kernel), one EXR per
//! receiver set and light, written with the rest or not at all.

mod common;

use std::collections::HashMap;
use std::path::Path;
use std::process::Command;

use alhazen::io::read_npz_f64;
use common::temp_dir;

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

/// Every channel of an EXR by name, and its size.
fn exr_channels(path: &Path) -> (HashMap<String, Vec<f32>>, (usize, usize)) {
    let image = exr::prelude::read_all_flat_layers_from_file(path).unwrap();
    assert_eq!(image.layer_data.len(), 1);
    let layer = &image.layer_data[0];
    let size = (layer.size.width(), layer.size.height());
    let channels = layer
        .channel_data
        .list
        .iter()
        .map(|c| {
            let values = match &c.sample_data {
                exr::prelude::FlatSamples::F32(v) => v.clone(),
                other => panic!("{}: {other:?} is not f32", c.name),
            };
            (c.name.to_string(), values)
        })
        .collect();
    (channels, size)
}

/// Checks `NAME.exr` against `NAME.npz`: each channel the array's values
/// as f32, bit for bit (NaN for NaN) when `exact`.
fn check_against_npz(dir: &Path, name: &str, exact: bool) -> usize {
    let (exr, (w, h)) = exr_channels(&dir.join(format!("{name}.exr")));
    let npz = dir.join(format!("{name}.npz"));
    let array = |a: &str| read_npz_f64(&npz, a).unwrap();
    let mut pairs: Vec<(&str, Vec<f64>)> = vec![("status", array("status").1)];
    let status = &pairs[0].1;
    let alpha: Vec<f64> = status
        .iter()
        .map(|&s| f64::from(u8::from(s == 0.0)))
        .collect();
    pairs.push(("A", alpha));
    let normal = array("normal").1;
    for (k, c) in ["R", "G", "B"].into_iter().enumerate() {
        pairs.push((c, normal.iter().skip(k).step_by(3).copied().collect()));
    }
    for a in ["path_length", "incidence", "irradiance"] {
        pairs.push((a, array(a).1));
    }
    assert_eq!(exr.len(), pairs.len(), "{:?}", exr.keys());
    for (channel, values) in &pairs {
        let got = &exr[*channel];
        assert_eq!(got.len(), w * h);
        for (i, (&g, &v)) in got.iter().zip(values).enumerate() {
            let want = v as f32;
            let same = if exact {
                g.to_bits() == want.to_bits() || (g.is_nan() && want.is_nan())
            } else {
                g == want || (g.is_nan() && want.is_nan())
            };
            assert!(same, "{name}.exr {channel}[{i}] = {g:e}, .npz {v:e}");
            if exact && !want.is_nan() {
                assert_eq!(f64::from(g), v, "{name}: the .npz value is f32");
            }
        }
    }
    w * h
}

#[test]
fn exr_maps_equal_the_npz_arrays_bit_for_bit() {
    let tmp = temp_dir("exr");
    let dir = tmp.path();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/wall.toml");
    let gpu = std::env::var(common::SKIP_ENV).map_or(true, |v| v != "1");
    let mut args = vec![
        "render",
        scene.to_str().unwrap(),
        "--out",
        "out",
        "--npz",
        "--resolution",
        "96x60",
        "--format",
        "png,exr",
    ];
    if !gpu {
        eprintln!(
            "GPU skipped ({}=1): the CPU's f64 arrays, rounded",
            common::SKIP_ENV
        );
        args.extend(["--backend", "cpu"]);
    }
    let (code, stdout, stderr) = run(dir, &args);
    assert_eq!(code, 0, "{stdout}{stderr}");
    let out = dir.join("out");
    assert!(stdout.contains("out/wall.exr"), "{stdout}");
    assert!(out.join("wall.normal.png").is_file());
    assert_eq!(check_against_npz(&out, "wall", gpu), 96 * 60);
    // EXR only: no PNG, and a scene with two lights gives one EXR per light.
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/environment.toml");
    let mut args = vec![
        "render",
        scene.to_str().unwrap(),
        "--out",
        "two",
        "--resolution",
        "64x32",
        "--format",
        "exr",
    ];
    if !gpu {
        args.extend(["--backend", "cpu"]);
    }
    let (code, stdout, stderr) = run(dir, &args);
    assert_eq!(code, 0, "{stdout}{stderr}");
    let files: Vec<String> = std::fs::read_dir(dir.join("two"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert!(files.iter().all(|f| !f.ends_with(".png")), "{files:?}");
    assert!(
        files.iter().any(|f| f.ends_with(".light2.exr")),
        "{files:?}"
    );
}
