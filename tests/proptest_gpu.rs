//! Property tests across scales: random spheres (radius 1e-3 … 1e3, centres
//! up to 1e4 away), point and directional lights from 1 + 1e-3 to 1e6 radii,
//! and receivers from 1 + 1e-3 to 1e6 radii. The GPU kernel and the f64
//! reference must meet the stress suite's conditioning-relative tolerances
//! against the double-double truth, and the reflection law must hold.

mod common;

use alhazen::eval::stress::{Case, Category, run_scenes};
use alhazen::{Light, LocalLight, Setup, Sphere};
use glam::DVec3;
use proptest::prelude::*;

fn direction() -> impl Strategy<Value = DVec3> {
    (-1.0f64..1.0, 0.0f64..std::f64::consts::TAU).prop_map(|(z, a)| {
        let r = (1.0 - z * z).sqrt();
        DVec3::new(r * a.cos(), r * a.sin(), z)
    })
}

/// Distance from the centre in radii, log-uniform in 1 + 1e-3 … 1e6.
fn distance() -> impl Strategy<Value = f64> {
    (-3.0f64..6.0).prop_map(|e| 1.0 + 10f64.powf(e))
}

fn scene() -> impl Strategy<Value = Case> {
    (
        (-3.0f64..3.0).prop_map(|e| 10f64.powf(e)),
        proptest::array::uniform3(-1e4f64..1e4),
        direction(),
        distance(),
        any::<bool>(),
        proptest::collection::vec((direction(), distance()), 32),
    )
        .prop_map(
            |(radius, centre, light_dir, light_dist, directional, receivers)| {
                let sphere = Sphere::new(DVec3::from_array(centre), radius).expect("valid sphere");
                let light = if directional {
                    Light::Directional(light_dir)
                } else {
                    Light::Point(sphere.to_world(light_dir * light_dist))
                };
                let local = Setup::new(sphere, light)
                    .expect("valid light")
                    .local_light()
                    .expect("light");
                let light = LocalLight(local.rounded_to_f32().0);
                let receivers = receivers
                    .iter()
                    .map(|&(d, r)| sphere.to_local(sphere.to_world(d * r)).as_vec3().as_dvec3())
                    .collect();
                Case {
                    category: Category::Random,
                    light,
                    receivers,
                    world: Some(sphere),
                }
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn gpu_and_reference_meet_their_tolerances_across_scales(scenes in proptest::collection::vec(scene(), 4)) {
        // Without a GPU (ALHAZEN_SKIP_GPU_TESTS=1) the reference is still
        // measured against the truth.
        let mut gpu = common::gpu("gpu_and_reference_meet_their_tolerances_across_scales (GPU part)");
        let report = run_scenes(&scenes, gpu.as_deref_mut()).expect("stress run");
        prop_assert_eq!(report.adapter.is_some(), gpu.is_some());
        let failures = report.failures();
        prop_assert!(
            failures.is_empty(),
            "{}",
            failures.iter().map(|p| p.describe()).collect::<Vec<_>>().join("\n")
        );
        // The law of reflection at every lit point of the reference.
        for sc in &scenes {
            for &s in &sc.receivers {
                let r = alhazen::math::reference::reflection_point(s, &sc.light);
                if r.status == alhazen::Status::Lit {
                    let n = r.normal;
                    let incoming = if sc.light.is_directional() {
                        sc.light.xyz().normalize()
                    } else {
                        (sc.light.xyz() - n).normalize()
                    };
                    let reflected = 2.0 * n.dot(incoming) * n - incoming;
                    prop_assert!((reflected - (s - n).normalize()).length() < 1e-11);
                }
            }
        }
    }
}
