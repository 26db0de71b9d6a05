//! The unit-normal contract: every lit normal has ||N| − 1| ≤ 4 ulp of its
//! precision, on every backend and precision, including σ ≈ π (a far
//! receiver nearly opposite a point or directional light), where the plane
//! vector v used to come out far from unit length (|N| down to 0.49 on the
//! GPU before it was re-orthogonalised). Also: the grazing definition of the
//! world outputs and directional lights whose length under- or overflows.

mod common;

use alhazen::Precision;
use alhazen::gpu::Job;
use alhazen::gpu::{PackedReceivers, pack_receivers};
use alhazen::math::optics::optics;
use alhazen::math::reference::{self, Reflection};
use alhazen::{
    KernelParams, Light, LightKind, LocalLight, LocalPoint, Output, ReceiverKind, Setup, Solver,
    Sphere, Status, Variant,
};
use common::{Rng, gpu};
use glam::DVec3;

/// 4 ulp of 1 in f32 and in f64.
const F32_BOUND: f64 = 4.0 * f32::EPSILON as f64;
const F64_BOUND: f64 = 4.0 * f64::EPSILON;

/// A unit vector at angle `delta` from `-axis`.
fn near_opposite(axis: DVec3, delta: f64, spin: f64) -> DVec3 {
    let a = axis.normalize();
    let t = a.any_orthonormal_vector();
    let b = a.cross(t);
    let side = t * spin.cos() + b * spin.sin();
    (-a * delta.cos() + side * delta.sin()).normalize()
}

/// The σ ≈ π cases: π − σ from 1e-12 to 1e-3, point and directional
/// lights, receivers far enough behind the sphere to see the rim, plus the
/// issue's repro. Each case: the local light and the local receivers.
fn sigma_near_pi_cases() -> Vec<(LocalLight, Vec<DVec3>)> {
    let mut rng = Rng(1212);
    let mut cases = Vec::new();
    let axes = [
        DVec3::new(0.871438581367142, 0.22967829092299896, 0.4334082158698809),
        DVec3::new(0.0, 0.0, 1.0),
        DVec3::new(-0.3, 0.8, -0.52),
    ];
    for (k, &axis) in axes.iter().enumerate() {
        for directional in [true, false] {
            // A point light 1e15 radii away: its cap leaves room for
            // π − σ down to 1e-12 with the receiver 1e13 … 1e15 radii away.
            let light = if directional {
                LocalLight(axis.normalize().extend(0.0))
            } else {
                LocalLight((axis.normalize() * 1e15).extend(1.0))
            };
            let mut receivers = Vec::new();
            for e in 0..=90 {
                let delta = 10f64.powf(-12.0 + 9.0 * e as f64 / 90.0);
                let spin = rng.range(0.0, std::f64::consts::TAU);
                // Lit when 1/|S| + 1/|L| < sin δ (about): 3/δ … 1e30.
                let d = (10f64.powf(rng.range(0.5, 3.0)) / delta).min(1e30);
                receivers.push(near_opposite(axis, delta, spin) * d);
            }
            if k == 0 && directional {
                // The issue's repro (world = local: the unit sphere).
                receivers.push(DVec3::new(
                    -62508613581.40602,
                    -16474909240.92781,
                    -31088532536.498505,
                ));
            }
            cases.push((light, receivers));
        }
    }
    cases
}

/// Random scenes: the contract holds away from σ ≈ π too.
fn random_cases() -> Vec<(LocalLight, Vec<DVec3>)> {
    let mut rng = Rng(77);
    (0..8)
        .map(|k| {
            let dir = rng.direction();
            let light = if k % 2 == 0 {
                LocalLight(dir.extend(0.0))
            } else {
                LocalLight((dir * 10f64.powf(rng.range(0.01, 8.0))).extend(1.0))
            };
            let receivers = (0..400)
                .map(|_| {
                    let d = rng.direction();
                    d * 10f64.powf(rng.range(1e-6, 6.0))
                })
                .collect();
            (light, receivers)
        })
        .collect()
}

/// Receivers already sphere-local (these tests use the unit sphere or
/// build local coordinates directly).
fn pack_local(local: &[DVec3], precision: Precision) -> PackedReceivers {
    let local: Vec<LocalPoint> = local.iter().map(|&p| LocalPoint::from_local(p)).collect();
    pack_receivers(&local, precision)
}

/// The setup of a light given in the unit sphere's coordinates (a
/// directional one is normalised again, to within an ulp).
fn unit_setup(light: &LocalLight) -> Setup {
    let light = if light.is_directional() {
        Light::Directional(light.xyz())
    } else {
        Light::Point(light.xyz())
    };
    Setup::new(Sphere::UNIT, light).unwrap()
}

fn unit_error(n: DVec3) -> f64 {
    (n.length() - 1.0).abs()
}

/// Checks the contract on one backend's normals; returns the lit count.
fn check(
    name: &str,
    light: &LocalLight,
    receivers: &[DVec3],
    results: &[(DVec3, Status)],
    bound: f64,
) -> usize {
    let mut lit = 0;
    for (s, &(n, status)) in receivers.iter().zip(results) {
        if status == Status::Lit {
            lit += 1;
            assert!(
                unit_error(n) <= bound,
                "{name}: light {:?}, receiver {s:?}: |N| − 1 = {:e} (N = {n:?}), bound {bound:e}",
                light.0,
                n.length() - 1.0
            );
        } else {
            assert!(
                n.is_nan(),
                "{name}: {status:?} receiver {s:?} has N = {n:?}"
            );
        }
    }
    lit
}

fn cpu_f64(light: &LocalLight, receivers: &[DVec3]) -> Vec<(DVec3, Status)> {
    reference::reflection_points(receivers, light)
        .into_iter()
        .map(|r: Reflection| (r.normal, r.status))
        .collect()
}

fn cpu_f32(light: &LocalLight, receivers: &[DVec3]) -> Vec<(DVec3, Status)> {
    receivers
        .iter()
        .map(|s| {
            let (n, status) = reference::reflection_point_f32(s.as_vec3(), light);
            (n.as_dvec3(), status)
        })
        .collect()
}

#[test]
fn cpu_normals_are_unit_near_sigma_pi_and_everywhere() {
    let mut lit = [0usize; 2];
    for (light, receivers) in sigma_near_pi_cases().iter().chain(&random_cases()) {
        lit[0] += check(
            "cpu f64",
            light,
            receivers,
            &cpu_f64(light, receivers),
            F64_BOUND,
        );
        lit[1] += check(
            "cpu f32 twin",
            light,
            receivers,
            &cpu_f32(light, receivers),
            F32_BOUND,
        );
    }
    eprintln!(
        "lit normals checked: cpu f64 {}, cpu f32 twin {}",
        lit[0], lit[1]
    );
    // The cases are built to be lit: most of them must be, or the test
    // checks nothing.
    assert!(
        lit.iter().all(|&l| l > 2500),
        "too few lit receivers: {lit:?}"
    );
}

#[test]
fn the_issue_repro_is_lit_with_a_unit_normal() {
    let setup = Setup::new(
        Sphere::UNIT,
        Light::Directional(DVec3::new(
            0.871438581367142,
            0.22967829092299896,
            0.4334082158698809,
        )),
    )
    .unwrap();
    let light = setup.local_light().unwrap();
    let s = DVec3::new(-62508613581.40602, -16474909240.92781, -31088532536.498505);
    let (n, status) = reference::reflection_point_f32(s.as_vec3(), &light);
    assert_eq!(status, Status::Lit);
    assert!(
        unit_error(n.as_dvec3()) <= F32_BOUND,
        "|N| = {}",
        n.length()
    );
    // N is on the rim seen from S: perpendicular to the light's axis, to
    // within the conditioning of f32 inputs there.
    let r = reference::reflection_point(s, &light);
    assert!(unit_error(r.normal) <= F64_BOUND);
    assert!(
        r.normal.dot(light.xyz()).abs() < 1e-9,
        "N·u = {}",
        r.normal.dot(light.xyz())
    );
}

#[test]
fn gpu_normals_are_unit_near_sigma_pi_and_everywhere() {
    let Some(mut gpu) = gpu("gpu_normals_are_unit_near_sigma_pi_and_everywhere") else {
        return;
    };
    let has_f64 = gpu.context.has_f64();
    // (solver, precision, bound): the f32 kernel, the f64 solve with f32
    // in and out, and the kernel f64 end to end (f64 normals).
    let mut solvers = vec![(Solver::Robust, Precision::F32, F32_BOUND)];
    if has_f64 {
        solvers.push((Solver::F64, Precision::F32, F32_BOUND));
        solvers.push((Solver::Robust, Precision::F64, F64_BOUND));
    } else {
        eprintln!("the adapter has no SHADER_F64: the f64 kernels are not checked");
    }
    let mut lit = 0;
    for (light, receivers) in sigma_near_pi_cases().iter().chain(&random_cases()) {
        // The light as the kernel's parameters take it, for the reference too.
        let setup = unit_setup(light);
        let light = &setup.local_light().unwrap();
        for &(solver, precision, bound) in &solvers {
            let variant = Variant::new(ReceiverKind::Points, &[Output::Normal, Output::Mask])
                .unwrap()
                .with_light(LightKind::of(light))
                .with_solver(solver)
                .with_precision(precision);
            let packed = pack_local(receivers, precision);
            let job = Job::points(KernelParams::points(&setup, 1.0, 0).unwrap(), &packed);
            let (data, _) = gpu.run_collect(&variant, &job).unwrap();
            let results: Vec<_> = data
                .normals()
                .into_iter()
                .zip(data.statuses().unwrap())
                .collect();
            lit += check(
                &format!("gpu {} {}", solver.name(), precision.name()),
                light,
                receivers,
                &results,
                bound,
            );
        }
    }
    assert!(lit > 2500 * solvers.len(), "too few lit receivers: {lit}");
}

#[test]
fn exact_grazing_gives_zero_irradiance_and_incidence() {
    // N on the terminator of a light along +z: cos θ = 0 exactly. The
    // reflected ray continues along the beam, to S = N − 3 u.
    let n = DVec3::X;
    let s = DVec3::new(1.0, 0.0, -3.0);
    let reflection = Reflection {
        normal: n,
        status: Status::Lit,
    };
    let sphere = Sphere::new(DVec3::new(5.0, 0.0, 0.0), 2.0).unwrap();
    for light in [
        LocalLight(DVec3::Z.extend(0.0)),
        LocalLight(DVec3::new(1.0, 0.0, 7.0).extend(1.0)),
    ] {
        let o = optics(s, &light, &reflection, &sphere, 3.0);
        assert_eq!(o.cos_incidence, 0.0, "{light:?}");
        assert_eq!(o.irradiance, 0.0, "{light:?}");
        assert!(o.path_length.is_finite() && o.path_length > 0.0);
    }
    // Directional: the first leg is R (1 − cos θ) = R at grazing, 0 at the
    // sub-light point; never negative.
    let sun = LocalLight(DVec3::Z.extend(0.0));
    let o = optics(s, &sun, &reflection, &sphere, 1.0);
    assert!(
        (o.path_length - 2.0 * (1.0 + 3.0)).abs() < 1e-12,
        "{}",
        o.path_length
    );
    // Rounding just past grazing (cos θ = −1e-17) is clamped to 0 too.
    let past = Reflection {
        normal: DVec3::new(1.0, 0.0, -1e-17),
        status: Status::Lit,
    };
    let o = optics(s, &sun, &past, &sphere, 1.0);
    assert_eq!((o.cos_incidence, o.irradiance), (0.0, 0.0));
}

#[test]
fn directional_path_length_is_non_negative_on_cpu_and_gpu() {
    let mut rng = Rng(5);
    let sphere = Sphere::new(DVec3::new(1.0, -2.0, 0.5), 3.0).unwrap();
    let sun_setup = Setup::new(sphere, Light::Directional(DVec3::new(0.2, -0.4, 0.9))).unwrap();
    let sun = sun_setup.local_light().unwrap();
    let receivers: Vec<DVec3> = (0..2000)
        .map(|_| {
            let d = rng.direction();
            d * 10f64.powf(rng.range(1e-4, 3.0))
        })
        .collect();
    let mut lit = 0;
    for &s in &receivers {
        let r = reference::reflection_point(s, &sun);
        let o = optics(s, &sun, &r, &sphere, 1.0);
        if r.status == Status::Lit {
            lit += 1;
            assert!(o.path_length >= 0.0, "{s:?}: {}", o.path_length);
            // |P − S| ≤ path ≤ |P − S| + R.
            let leg = sphere.radius * (s - r.normal).length();
            assert!(o.path_length >= leg && o.path_length <= leg + sphere.radius * (1.0 + 1e-12));
        }
    }
    assert!(lit > 500);
    let Some(mut gpu) = gpu("directional_path_length_is_non_negative_on_cpu_and_gpu") else {
        return;
    };
    let packed = pack_local(&receivers, Precision::F32);
    let variant = Variant::new(ReceiverKind::Points, &[Output::PathLength, Output::Mask])
        .unwrap()
        .with_light(LightKind::Directional);
    let job = Job::points(KernelParams::points(&sun_setup, 1.0, 0).unwrap(), &packed);
    let (data, _) = gpu.run_collect(&variant, &job).unwrap();
    for (i, (&p, &m)) in data.path_length.iter().zip(&data.mask).enumerate() {
        if m == 0 {
            assert!(p >= 0.0, "receiver {i}: GPU path length {p}");
            let r = reference::reflection_point(receivers[i], &sun);
            let cpu = optics(receivers[i], &sun, &r, &sphere, 1.0).path_length;
            assert!(
                ((p as f64) - cpu).abs() <= 1e-5 * cpu.max(1.0),
                "{p} vs {cpu}"
            );
        }
    }
}

#[test]
fn directional_lights_of_any_finite_length_are_valid() {
    for (d, expect) in [
        (
            DVec3::new(1e-200, 0.0, 1e-200),
            DVec3::new(1.0, 0.0, 1.0).normalize(),
        ),
        (DVec3::new(5e-324, 0.0, 0.0), DVec3::X),
        (
            DVec3::new(1e200, 1e200, 0.0),
            DVec3::new(1.0, 1.0, 0.0).normalize(),
        ),
        (
            DVec3::new(-f64::MAX, f64::MAX, f64::MAX),
            DVec3::new(-1.0, 1.0, 1.0).normalize(),
        ),
    ] {
        let light = Setup::new(Sphere::UNIT, Light::Directional(d))
            .unwrap_or_else(|e| panic!("{d:?}: {e}"))
            .local_light()
            .unwrap();
        assert!(light.is_directional());
        assert!(
            (light.xyz() - expect).length() < 4.0 * f64::EPSILON,
            "{d:?}: {:?}",
            light.0
        );
    }
    let err = Setup::new(Sphere::UNIT, Light::Directional(DVec3::ZERO)).unwrap_err();
    assert!(err.to_string().contains("zero"), "{err}");
    // Messages print numbers in at most 17 significant digits.
    let err = Setup::new(
        Sphere::UNIT,
        Light::Directional(DVec3::new(1e-300, f64::NAN, 0.0)),
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("1e-300") && err.len() < 120, "{err}");
    let err = Sphere::new(DVec3::new(1e300 * 1e10, 0.1, 0.0), 1.0)
        .unwrap_err()
        .to_string();
    assert!(err.len() < 120, "{err}");
}
