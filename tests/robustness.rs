//! Bad input never panics: fuzz-style tests of the `.npy` parser, and
//! property tests of the reference across scales.

mod common;

use std::path::Path;

use alhazen::io::{parse_points, write_points_npy};
use alhazen::math::reference::reflection_point;
use alhazen::scene::Scene;
use alhazen::{Light, Setup, Sphere, Status};
use glam::DVec3;
use proptest::prelude::*;

/// Reflection-law residual the f64 reference meets at every scale.
const MAX_LAW_RESIDUAL: f64 = 1e-12;

fn valid_npy_bytes() -> Vec<u8> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("valid.npy");
    write_points_npy(
        &path,
        &Default::default(),
        &[DVec3::new(1.0, 2.0, 3.0), DVec3::new(-4.0, 5.0, 6.5)],
    )
    .unwrap();
    std::fs::read(&path).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    #[test]
    fn npy_parser_never_panics_on_arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        let _ = parse_points(Path::new("fuzz.npy"), &bytes);
    }

    #[test]
    fn npy_parser_never_panics_on_mutated_valid_files(
        flips in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..8),
        cut in any::<usize>(),
    ) {
        let mut bytes = valid_npy_bytes();
        for (at, value) in flips {
            let i = at % bytes.len();
            bytes[i] = value;
        }
        bytes.truncate(cut % (bytes.len() + 1));
        let _ = parse_points(Path::new("fuzz.npy"), &bytes);
    }
}

#[test]
fn npy_header_declaring_a_huge_array_is_rejected_before_allocating() {
    let bytes = valid_npy_bytes();
    // Same header length: the longer shape eats into the space padding.
    let (from, to) = (b"(2, 3, )".as_slice(), b"(4000000000000, 3, )".as_slice());
    let at = bytes.windows(from.len()).position(|w| w == from).unwrap();
    let newline = bytes.iter().position(|&b| b == b'\n').unwrap();
    let mut huge = bytes[..at].to_vec();
    huge.extend_from_slice(to);
    huge.extend_from_slice(&bytes[at + from.len()..newline - (to.len() - from.len())]);
    huge.extend_from_slice(&bytes[newline..]);
    assert_eq!(huge.len(), bytes.len());
    let err = parse_points(Path::new("huge.npy"), &huge).unwrap_err();
    assert!(err.to_string().contains("truncated"), "{err}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    #[test]
    fn scene_parser_never_panics_on_arbitrary_text(text in "\\PC{0,400}") {
        let _ = Scene::from_toml(&text, "fuzz.toml", Path::new("."));
    }

    #[test]
    fn scene_parser_never_panics_on_mutated_default_scene(
        edits in proptest::collection::vec((any::<usize>(), any::<char>()), 1..6),
        cut in any::<usize>(),
    ) {
        let mut chars: Vec<char> = alhazen::scene::DEFAULT_SCENE_TOML.chars().collect();
        for (at, c) in edits {
            let i = at % chars.len();
            chars[i] = c;
        }
        chars.truncate(cut % (chars.len() + 1));
        let text: String = chars.into_iter().collect();
        let _ = Scene::from_toml(&text, "fuzz.toml", Path::new("."));
    }

    #[test]
    fn scene_parser_never_panics_on_absurd_numbers(
        radius in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(-1.0), Just(0.0), Just(1e308), any::<f64>()],
        res in prop_oneof![Just(0u64), Just(1u64), Just(u32::MAX as u64), Just(u64::MAX), any::<u64>()],
    ) {
        let text = alhazen::scene::DEFAULT_SCENE_TOML
            .replace("radius = 1.0", &format!("radius = {radius:?}").replace("NaN", "nan"))
            .replace("resolution = [1024, 512]", &format!("resolution = [{res}, 512]"));
        let _ = Scene::from_toml(&text, "fuzz.toml", Path::new("."));
    }
}

fn scale() -> impl Strategy<Value = f64> {
    // Radii from 1e-3 to 1e3, centres up to 1e4 away.
    (-3.0f64..3.0).prop_map(|e| 10f64.powf(e))
}

fn direction() -> impl Strategy<Value = DVec3> {
    (-1.0f64..1.0, 0.0f64..std::f64::consts::TAU).prop_map(|(z, a)| {
        let r = (1.0 - z * z).sqrt();
        DVec3::new(r * a.cos(), r * a.sin(), z)
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1500))]

    #[test]
    fn reference_obeys_the_law_of_reflection_at_every_scale(
        radius in scale(),
        centre in proptest::array::uniform3(-1e4f64..1e4),
        light_dir in direction(),
        light_dist in (0.001f64..6.0).prop_map(|e| 1.0 + 10f64.powf(e - 3.0)),
        receiver_dir in direction(),
        receiver_dist in (0.001f64..6.0).prop_map(|e| 1.0 + 10f64.powf(e - 3.0)),
    ) {
        let sphere = Sphere::new(DVec3::from_array(centre), radius).unwrap();
        let light = sphere.to_world(light_dir * light_dist);
        let setup = Setup::new(sphere, Light::Point(light)).unwrap();
        let local_light = setup.local_light().unwrap();
        let s = sphere.to_local(sphere.to_world(receiver_dir * receiver_dist));
        let r = reflection_point(s, &local_light);
        if r.status == Status::Lit {
            let n = r.normal;
            let incoming = (local_light.xyz() - n).normalize();
            let reflected = 2.0 * n.dot(incoming) * n - incoming;
            let residual = (reflected - (s - n).normalize()).length();
            prop_assert!(residual < MAX_LAW_RESIDUAL, "residual {residual:e}");
            prop_assert!((s - n).dot(n) > 0.0 && (local_light.xyz() - n).dot(n) > 0.0);
        }
    }
}
