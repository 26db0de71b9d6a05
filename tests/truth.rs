//! The double-double ground truth against cases whose answer is known in
//! closed form, to 1e-15 rad, and its status classification against exact
//! boundaries.

mod common;

use std::f64::consts::PI;

use alhazen::math::compare::angle_between;
use alhazen::math::reference;
use alhazen::math::truth;
use alhazen::{LocalLight, Status};
use glam::{DVec3, DVec4};

use common::Rng;

/// Agreement with closed-form answers.
const MAX_ANALYTIC_ERROR_RAD: f64 = 1e-15;
/// The truth's certified τ bracket, relative.
const MAX_BRACKET: f64 = 1e-28;
/// Agreement with the f64 reference on friendly random scenes (a sanity
/// check of both; the stress suite measures the reference properly).
const MAX_REFERENCE_DISAGREEMENT_RAD: f64 = 1e-12;

fn point(l: DVec3) -> LocalLight {
    LocalLight(l.extend(1.0))
}

/// f32-rounded, so that the mirror image below is exact.
fn rounded(v: DVec3) -> DVec3 {
    v.as_vec3().as_dvec3()
}

/// Signed permutations of the axes: exact maps that move the test cases off
/// the coordinate planes' special roles.
fn axis_maps() -> Vec<Box<dyn Fn(DVec3) -> DVec3>> {
    vec![
        Box::new(|v| v),
        Box::new(|v: DVec3| DVec3::new(v.z, v.x, v.y)),
        Box::new(|v: DVec3| DVec3::new(-v.y, v.z, -v.x)),
        Box::new(|v: DVec3| DVec3::new(v.x, -v.z, v.y)),
    ]
}

fn lit_normal(s: DVec3, light: &LocalLight) -> DVec3 {
    let t = truth::solve(s, light).unwrap();
    assert_eq!(t.status, Status::Lit, "S {s} light {:?}", light.0);
    assert!(t.bracket <= MAX_BRACKET, "bracket {:e}", t.bracket);
    t.normal
}

#[test]
fn mirror_symmetric_receiver_reflects_at_the_bisector() {
    let mut checked = 0;
    for map in axis_maps() {
        for &d in &[1.0 + 2f64.powi(-16), 1.001, 1.5, 3.0, 100.0, 1e6, 1e30] {
            let alpha = (1.0 / d).acos();
            // Half angles across the lit range, up to grazing.
            let halves = [
                1e-9,
                1e-3,
                0.3 * alpha,
                0.7 * alpha,
                alpha * (1.0 - 1e-6),
                alpha - 1e-9,
            ];
            for &half in &halves {
                let l = rounded(d * DVec3::new(half.cos(), half.sin(), 0.0));
                let s = DVec3::new(l.x, -l.y, l.z);
                let (l, s) = (map(l), map(s));
                let light = point(l);
                if truth::status(s, &light).unwrap() != Status::Lit {
                    // Rounding can push the grazing case over the edge.
                    assert!(half > alpha - 1e-6, "d {d} half {half}");
                    continue;
                }
                let n = lit_normal(s, &light);
                let e = angle_between(n, map(DVec3::X));
                assert!(e <= MAX_ANALYTIC_ERROR_RAD, "d {d} half {half}: {e:e}");
                checked += 1;
            }
        }
    }
    // All but the two grazing half angles are lit whatever the rounding.
    assert!(checked >= 4 * 7 * 4, "only {checked} cases were lit");
}

#[test]
fn receiver_on_the_light_axis_reflects_at_the_light_direction() {
    let l = DVec3::new(1.0, 2.0, -2.0);
    for &k in &[0.5, 2.0, 1024.0, 2f64.powi(-1)] {
        let n = lit_normal(k * l, &point(l));
        assert!(angle_between(n, l.normalize()) <= MAX_ANALYTIC_ERROR_RAD);
    }
    // Exactly behind the sphere: shadowed, whatever the distances.
    for &k in &[-0.5, -2.0, -1024.0] {
        assert_eq!(truth::status(k * l, &point(l)).unwrap(), Status::Shadowed);
    }
}

#[test]
fn directional_light_and_distant_receiver_reflect_at_the_bisector() {
    // A receiver at 1e30 radii is at infinity to 1e-30: N bisects the light
    // direction and the receiver direction.
    let mut rng = Rng(21);
    for _ in 0..200 {
        let d = rng.direction();
        let e = rng.direction();
        if angle_between(d, e) > PI - 0.1 {
            continue;
        }
        let s = 1e30 * e;
        let light = LocalLight(DVec4::from((d, 0.0)));
        let n = lit_normal(s, &light);
        let bisector = (d.normalize() + e).normalize();
        let err = angle_between(n, bisector);
        assert!(err <= MAX_ANALYTIC_ERROR_RAD, "{err:e}");
    }
}

#[test]
fn receiver_on_the_surface_limit_reflects_below_itself() {
    // As |S| -> 1 the arc that S sees shrinks to S itself: N is within
    // α_s = acos(1/|S|) ≈ sqrt(2h) of S, for h down to 2⁻⁵⁰.
    for map in axis_maps() {
        let l = map(DVec3::new(3.0, 0.5, -0.25));
        for &k in &[10, 20, 30, 40, 50] {
            let h = 2f64.powi(-k);
            let s = map(DVec3::new(1.0 + h, 0.0, 0.0));
            let n = lit_normal(s, &point(l));
            let alpha_s = (2.0 * h).sqrt();
            let e = angle_between(n, s);
            assert!(e <= alpha_s, "k {k}: {e:e} > {alpha_s:e}");
        }
    }
}

#[test]
fn status_resolves_exact_boundaries() {
    // |L| = |S| = sqrt 2: α_l = α_s = 45°, so S at 90° from L is exactly on
    // the terminator (shadowed: no open arc is seen by both).
    let l = DVec3::new(1.0, 1.0, 0.0);
    let s = DVec3::new(1.0, -1.0, 0.0);
    assert_eq!(truth::status(s, &point(l)).unwrap(), Status::Shadowed);
    // Turned towards the light by ~1e-16 rad: lit.
    let s_in = DVec3::new(1.0 + 2f64.powi(-52), -1.0, 0.0);
    assert_eq!(truth::status(s_in, &point(l)).unwrap(), Status::Lit);
    let s_out = DVec3::new(1.0 - 2f64.powi(-52), -1.0, 0.0);
    assert_eq!(truth::status(s_out, &point(l)).unwrap(), Status::Shadowed);
    // Directional light along z: the shadow is the half cylinder x² + y² < 1,
    // z < 0, so (1, 0, −1) is on its boundary and 2⁻⁵² either side decides.
    let light = LocalLight(DVec4::new(0.0, 0.0, 1.0, 0.0));
    let s = DVec3::new(1.0, 0.0, -1.0);
    assert_eq!(truth::status(s, &light).unwrap(), Status::Shadowed);
    let s_in = DVec3::new(1.0 + 2f64.powi(-52), 0.0, -1.0);
    assert_eq!(truth::status(s_in, &light).unwrap(), Status::Lit);
    let s_out = DVec3::new(1.0 - 2f64.powi(-52), 0.0, -1.0);
    assert_eq!(truth::status(s_out, &light).unwrap(), Status::Shadowed);
    // The surface: |S|² − 1 ≤ 0 is inside. The f64 values nearest 0.6 and
    // 0.8 have 0.6² + 0.8² = 1 + 4.4e-17: outside, and beyond the light's
    // horizon.
    let light = point(DVec3::new(0.0, 0.0, 3.0));
    for inside in [DVec3::X, DVec3::new(0.5, -0.5, 0.5), DVec3::ZERO] {
        assert_eq!(truth::status(inside, &light).unwrap(), Status::Inside);
    }
    assert_eq!(
        truth::status(DVec3::new(0.6, 0.8, 0.0), &light).unwrap(),
        Status::Shadowed
    );
    // 2⁻⁶⁰ above the surface, under a light overhead: lit.
    let s = DVec3::new(1.0, 0.0, 2f64.powi(-30));
    assert_eq!(
        truth::status(s, &point(3.0 * DVec3::X)).unwrap(),
        Status::Lit
    );
}

#[test]
fn grazing_symmetric_case_reflects_at_the_bisector() {
    // |L| = |S| = 2: α = 60°. Mirror images at ±(60° − ε) from the x axis
    // (f64 inputs, mirrored exactly): N is the x axis, ε inside both horizons.
    for map in axis_maps() {
        for &eps in &[1e-3, 1e-6, 1e-9, 1e-12] {
            let half = PI / 3.0 - eps;
            let l = 2.0 * DVec3::new(half.cos(), half.sin(), 0.0);
            let s = DVec3::new(l.x, -l.y, 0.0);
            let n = lit_normal(map(s), &point(map(l)));
            let e = angle_between(n, map(DVec3::X));
            assert!(e <= MAX_ANALYTIC_ERROR_RAD, "eps {eps}: {e:e}");
        }
    }
}

#[test]
fn residual_is_the_reflection_law() {
    // sin(σ − 2φ) + q sin φ − p sin(σ − φ): the law written with angles.
    let mut rng = Rng(5);
    for _ in 0..1000 {
        let sigma = rng.range(0.0, PI);
        let phi = rng.range(0.0, sigma);
        let p = rng.range(0.0, 1.0);
        let q = rng.range(0.0, 1.0);
        let expected = (sigma - 2.0 * phi).sin() + q * phi.sin() - p * (sigma - phi).sin();
        let got = truth::residual_at(phi, sigma, p, q);
        assert!((got - expected).abs() < 1e-14, "{got} vs {expected}");
    }
}

#[test]
fn agrees_with_the_reference_on_friendly_scenes() {
    let mut rng = Rng(9);
    let mut compared = 0;
    while compared < 2000 {
        let light = if compared % 4 == 0 {
            LocalLight(DVec4::from((rng.direction(), 0.0)))
        } else {
            point(rng.direction() * rng.range(1.1, 30.0))
        };
        let s = rng.direction() * rng.range(1.1, 30.0);
        let t = truth::solve(s, &light).unwrap();
        let r = reference::reflection_point(s, &light);
        assert_eq!(t.status, r.status, "S {s} light {:?}", light.0);
        if t.status == Status::Lit {
            let e = angle_between(t.normal, r.normal);
            assert!(e <= MAX_REFERENCE_DISAGREEMENT_RAD, "{e:e}");
            assert!(t.bracket <= MAX_BRACKET);
            compared += 1;
        }
    }
}

#[test]
fn directional_light_is_the_limit_of_far_point_lights() {
    let mut rng = Rng(17);
    let mut compared = 0;
    while compared < 300 {
        let d = rng.direction();
        let s = rng.direction() * rng.range(1.01, 100.0);
        let light = LocalLight(DVec4::from((d, 0.0)));
        if truth::status(s, &light).unwrap() != Status::Lit {
            continue;
        }
        let far = point(1e30 * d);
        if truth::status(s, &far).unwrap() != Status::Lit {
            continue;
        }
        let e = angle_between(lit_normal(s, &light), lit_normal(s, &far));
        assert!(e <= MAX_ANALYTIC_ERROR_RAD, "{e:e}");
        compared += 1;
    }
}

#[test]
fn invalid_inputs_are_errors_not_panics() {
    assert!(truth::solve(DVec3::NAN, &point(DVec3::X * 2.0)).is_err());
    assert!(truth::solve(DVec3::X * 2.0, &point(DVec3::X * 0.5)).is_err());
    assert!(truth::solve(DVec3::X * 2.0, &LocalLight(DVec4::ZERO)).is_err());
}
