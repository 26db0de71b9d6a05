//! CPU f64 reference, checked independently of the quartic: analytic cases,
//! the reflection law, coplanarity, visibility, and a second solver of a
//! different kind (bisection on the angle in the plane of S and L).

mod common;

use std::f64::consts::PI;

use alhazen::math::compare::angle_between;
use alhazen::math::eberly;
use alhazen::math::reference::{self, reflection_point};
use alhazen::{LocalLight, Status};
use glam::{DVec3, DVec4};

use common::Rng;

/// Reflection-law residual the f64 reference must meet.
const MAX_LAW_RESIDUAL: f64 = 1e-13;
/// Agreement with the independent bisection solver.
const MAX_DISAGREEMENT_WITH_BISECTION: f64 = 1e-12;

fn point(l: DVec3) -> LocalLight {
    LocalLight(l.extend(1.0))
}

/// |reflect(L − N) − (S − N) direction|: zero when the law of reflection holds.
fn law_residual(s: DVec3, light: &LocalLight, n: DVec3) -> f64 {
    let incoming = if light.is_directional() {
        light.xyz().normalize()
    } else {
        (light.xyz() - n).normalize()
    };
    let reflected = 2.0 * n.dot(incoming) * n - incoming;
    (reflected - (s - n).normalize()).length()
}

/// A solver that shares nothing with the reference: bisection on the angle
/// φ of N from L in the plane of S and L, on sin(α + β) = 0 with α, β the
/// angles of L − N and S − N from N, using the library's trigonometry.
/// (sin α + sin β would lose half the digits near grazing.)
fn bisection_solver(s: DVec3, light: &LocalLight) -> Option<DVec3> {
    let l = light.xyz();
    let u = l.normalize();
    let v = (s - s.dot(u) * u).normalize();
    let sigma = angle_between(s, u);
    let alpha_l = if light.is_directional() {
        PI / 2.0
    } else {
        (1.0 / l.length()).acos()
    };
    let alpha_s = (1.0 / s.length()).acos();
    let (mut lo, mut hi) = ((sigma - alpha_s).max(0.0), sigma.min(alpha_l));
    if lo >= hi {
        return None;
    }
    let at = |phi: f64| phi.cos() * u + phi.sin() * v;
    let f = |phi: f64| {
        let n = at(phi);
        let t = -phi.sin() * u + phi.cos() * v;
        let a = if light.is_directional() {
            u
        } else {
            (l - n).normalize()
        };
        let b = (s - n).normalize();
        a.dot(t) * b.dot(n) + a.dot(n) * b.dot(t)
    };
    let f_lo = f(lo);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if (f(mid) > 0.0) == (f_lo > 0.0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(at(0.5 * (lo + hi)))
}

#[test]
fn mirror_symmetric_receiver_reflects_at_the_bisector() {
    for &d in &[1.001f64, 1.5, 3.0, 100.0, 1e6] {
        for &half in &[1e-6f64, 0.1, 0.5, 1.0, 1.4] {
            let l = d * DVec3::new(half.cos(), half.sin(), 0.0);
            let s = d * DVec3::new(half.cos(), -half.sin(), 0.0);
            let r = reflection_point(s, &point(l));
            if half > (1.0 / d).acos() {
                assert_eq!(r.status, Status::Shadowed, "d {d} half {half}");
                continue;
            }
            assert_eq!(r.status, Status::Lit, "d {d} half {half}");
            let e = angle_between(r.normal, DVec3::X);
            assert!(e < 1e-15, "d {d} half {half}: {e:e}");
        }
    }
}

#[test]
fn receiver_on_the_light_side_of_the_axis_reflects_at_the_light_direction() {
    let l = DVec3::new(1.0, 2.0, -2.0);
    let light = point(l);
    for &k in &[1.0001, 2.0, 3.0, 1e8] {
        let r = reflection_point(k * l.normalize(), &light);
        assert_eq!(r.status, Status::Lit);
        assert!(angle_between(r.normal, l.normalize()) < 1e-15);
    }
    let behind = reflection_point(-3.0 * l.normalize(), &light);
    assert_eq!(behind.status, Status::Shadowed);
}

#[test]
fn receivers_inside_or_on_the_sphere_are_inside() {
    let light = point(DVec3::new(0.0, 0.0, 3.0));
    for s in [
        DVec3::ZERO,
        DVec3::new(0.5, 0.1, 0.2),
        DVec3::X,
        DVec3::NEG_Z,
        DVec3::new(0.0, 0.5, -0.5),
    ] {
        assert_eq!(reflection_point(s, &light).status, Status::Inside, "{s}");
    }
}

#[test]
fn receiver_below_the_horizon_is_shadowed_although_the_quartic_has_a_positive_root() {
    // Light above the north pole, receiver just below the light's horizon
    // on the far side: Eberly's x > 0, y > 0 root exists but is not visible.
    let l = DVec3::new(0.0, 0.0, 2.0);
    let alpha_l = (1.0f64 / 2.0).acos();
    let s = 1.2 * DVec3::new((alpha_l + 0.7).sin(), 0.0, (alpha_l + 0.7).cos());
    assert_eq!(reflection_point(s, &point(l)).status, Status::Shadowed);
}

fn lit_random_cases(seed: u64, n: usize, directional: bool) -> Vec<(DVec3, LocalLight)> {
    let mut rng = Rng(seed);
    let mut cases = Vec::new();
    while cases.len() < n {
        let light = if directional {
            LocalLight(DVec4::from((rng.direction(), 0.0)))
        } else {
            point(rng.direction() * rng.range(1.05, 30.0))
        };
        let s = rng.direction() * rng.range(1.01, 30.0);
        if reference::receiver_status(s, &light) == Status::Lit {
            cases.push((s, light));
        }
    }
    cases
}

#[test]
fn reflection_law_holds_and_n_is_visible_and_coplanar() {
    for directional in [false, true] {
        for (s, light) in lit_random_cases(7, 2000, directional) {
            let n = reflection_point(s, &light).normal;
            assert!((n.length() - 1.0).abs() < 1e-15);
            let residual = law_residual(s, &light, n);
            assert!(
                residual < MAX_LAW_RESIDUAL,
                "S {s} L {:?}: residual {residual:e}",
                light.0
            );
            let incoming = if directional {
                light.xyz()
            } else {
                light.xyz() - n
            };
            assert!(incoming.dot(n) > 0.0, "N not visible from the light");
            assert!((s - n).dot(n) > 0.0, "N not visible from S");
            let plane = s.cross(light.xyz()).normalize();
            assert!(n.dot(plane).abs() < 1e-14, "N off the plane of S and L");
        }
    }
}

#[test]
fn agrees_with_bisection_on_the_angle() {
    for directional in [false, true] {
        for (s, light) in lit_random_cases(11, 2000, directional) {
            let n = reflection_point(s, &light).normal;
            let m = bisection_solver(s, &light).expect("lit receiver has a bracket");
            let e = angle_between(n, m);
            assert!(
                e < MAX_DISAGREEMENT_WITH_BISECTION,
                "S {s} L {:?}: {e:e}",
                light.0
            );
        }
    }
}

#[test]
fn eberly_quartic_alone_is_close_before_polish() {
    for (s, light) in lit_random_cases(13, 500, false) {
        let frame = eberly::frame(s, light.xyz());
        let lt = eberly::light_terms(&light);
        let rt = eberly::body_terms(s);
        let roots = eberly::eberly_roots(frame.half_sigma, &lt, &rt);
        let tau = eberly::solve(frame.half_sigma, &lt, &rt);
        assert_eq!(roots.len(), 1, "S {s} L {:?}: roots {roots:?}", light.0);
        assert!(
            (roots[0] - tau).abs() < 1e-8 * tau.max(1e-3),
            "{} vs {tau}",
            roots[0]
        );
    }
}

/// The reference (the kernel's method in f64) and Eberly's quartic, which
/// share only the statement of the problem, agree to a few f64 ulp of angle
/// (measured 9.7e-16 at worst on the default scene's grid).
const MAX_DISAGREEMENT_WITH_EBERLY: f64 = 4e-15;

#[test]
fn reference_agrees_with_eberly_quartic() {
    for directional in [false, true] {
        for (s, light) in lit_random_cases(17, 2000, directional) {
            let twin = reflection_point(s, &light);
            let quartic = eberly::reflection_point(s, &light);
            assert_eq!(twin.status, quartic.status, "S {s} L {:?}", light.0);
            let e = angle_between(twin.normal, quartic.normal);
            assert!(
                e < MAX_DISAGREEMENT_WITH_EBERLY,
                "S {s} L {:?}: {e:e}",
                light.0
            );
        }
    }
}

/// The f32 twin meets the f32 kernel's accuracy floor against the f64 one on
/// well-conditioned random cases.
#[test]
fn f32_twin_is_close_to_the_f64_twin() {
    for (s, light) in lit_random_cases(19, 2000, false) {
        let (s, light) = (s.as_vec3().as_dvec3(), light.rounded_to_f32());
        let (n32, status) = reference::reflection_point_f32(s.as_vec3(), &light);
        let r = reflection_point(s, &light);
        assert_eq!(status, r.status, "S {s}");
        let e = angle_between(n32.as_dvec3(), r.normal);
        assert!(e < 1e-6, "S {s} L {:?}: {e:e}", light.0);
    }
}
