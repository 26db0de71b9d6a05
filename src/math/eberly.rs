//! Eberly's quartic on the CPU in f64: an independent check of the kernel's
//! method, not a twin of it.
//!
//! D. Eberly writes N = xS + yL and eliminates x to a quartic in y. Here it
//! is scaled so that its coefficients are O(1) for any distance
//! ([`eberly_roots`]), solved for all real roots with the `roots` crate, and
//! the root with x > 0, y > 0 inside the arc that both the light and S see
//! is polished by bracketed Newton in f64 on the reflection residual
//! divided by 1 + τ². This was the crate's CPU reference before the kernel's
//! own method in f64 ([`crate::math::twin`]) took its place.
//!
//! What it shares with the twin: the factored residual (in its divided
//! form), the visible bracket, the shadow test and the formulas of the
//! distance terms, and the exact helpers `norm2_minus_one` and
//! `difference_of_products`. What it does not: the root (the quartic's, not
//! Newton from the flat-mirror guess), the plane of S and L (set up from the
//! inputs directly, without the kernel's power-of-two scalings or prepared
//! light) and the stopping rule. The independent check of both is the
//! double-double truth ([`crate::math::truth`]); the report times both.
//!
//! Visibility is classified explicitly ([`is_shadowed`]): x > 0, y > 0 alone
//! does not detect shadow, because a receiver just below the horizon still
//! has one such root with `(S - N) · N < 0`.
//!
//! ```
//! use alhazen::math::eberly;
//! use alhazen::{LocalLight, Status};
//! use glam::{DVec3, DVec4};
//! let light = LocalLight(DVec4::new(0.0, 0.0, 3.0, 1.0));
//! let r = eberly::reflection_point(DVec3::new(2.0, 0.0, 2.0), &light);
//! let twin = alhazen::math::reference::reflection_point(DVec3::new(2.0, 0.0, 2.0), &light);
//! assert_eq!(r.status, Status::Lit);
//! assert!(r.normal.distance(twin.normal) < 1e-15);
//! ```

use glam::{DVec2, DVec3};
use rayon::prelude::*;

use crate::math::real::V3;
use crate::math::reference::Reflection;
use crate::math::twin::{BodyTerms, cross_accurate, norm2_minus_one};
use crate::problem::{LocalLight, Status};

/// Newton steps after the quartic's root; the bracket guarantees progress.
const MAX_POLISH_STEPS: usize = 64;

/// The plane of S and L, set up from the inputs directly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Unit vector towards the light.
    pub u: DVec3,
    /// Unit vector perpendicular to `u` in the plane, towards S (0 when S ∥ L).
    pub v: DVec3,
    /// (cos(σ/2), sin(σ/2)), σ the angle between S and L.
    pub half_sigma: DVec2,
}

fn terms_from_inv(inv: f64, one_minus_inv: f64, inside: bool) -> BodyTerms<f64> {
    let opi = 1.0 + inv;
    let t = (one_minus_inv.max(0.0) / opi).sqrt();
    BodyTerms {
        inv,
        one_minus_inv,
        tan_half_cap: t,
        one_minus_tan_half_cap: (2.0 * inv / opi) / (1.0 + t),
        inside,
    }
}

/// Distance terms of a point at `v`, from its length.
pub fn body_terms(v: DVec3) -> BodyTerms<f64> {
    let d = v.length();
    if d < 2.0 {
        let d2m1 = norm2_minus_one(V3::from(v));
        terms_from_inv(1.0 / d, (d2m1 / (d + 1.0)) / d, d2m1 <= 0.0)
    } else {
        terms_from_inv(1.0 / d, 1.0 - 1.0 / d, false)
    }
}

/// Distance terms of a light (a directional light is at distance ∞).
pub fn light_terms(light: &LocalLight) -> BodyTerms<f64> {
    if light.is_directional() {
        terms_from_inv(0.0, 1.0, false)
    } else {
        body_terms(light.xyz())
    }
}

/// The plane of `s` and the light direction `l`, with σ/2.
pub fn frame(s: DVec3, l: DVec3) -> Frame {
    let u = l.normalize();
    let w = DVec3::from(cross_accurate(V3::from(s), V3::from(l)));
    let w_len = w.length();
    let v = if w_len > 0.0 {
        u.cross(w / w_len)
    } else {
        DVec3::ZERO
    };
    let norms = s.length() * l.length();
    let sin_sigma = w_len / norms;
    let cos_sigma = s.dot(l) / norms;
    let one_plus_cos = if cos_sigma < 0.0 {
        sin_sigma * sin_sigma / (1.0 - cos_sigma)
    } else {
        1.0 + cos_sigma
    };
    let h = DVec2::new(one_plus_cos, sin_sigma);
    let half_sigma = if h.length() > 0.0 {
        h / h.length()
    } else {
        DVec2::Y
    };
    Frame { u, v, half_sigma }
}

/// True when no point of the sphere is seen by both the light and S.
pub fn is_shadowed(frame: &Frame, light: &BodyTerms<f64>, receiver: &BodyTerms<f64>) -> bool {
    let one_minus_tt =
        light.one_minus_tan_half_cap + light.tan_half_cap * receiver.one_minus_tan_half_cap;
    let tan_sum = light.tan_half_cap + receiver.tan_half_cap;
    frame.half_sigma.y * one_minus_tt >= frame.half_sigma.x * tan_sum
}

/// The reflection residual g(τ)/(1 + τ²) and its derivative.
fn residual(tau: f64, h: DVec2, light: &BodyTerms<f64>, receiver: &BodyTerms<f64>) -> (f64, f64) {
    let a = h.y - h.x * tau;
    let b = h.y * (1.0 - tau * tau) - 2.0 * h.x * tau;
    let c = h.x + h.y * tau;
    let k2 = 1.0 / (1.0 + tau * tau);
    let k = tau * k2;
    let dk = (1.0 - tau * tau) * k2 * k2;
    let g = 2.0 * k * a * b + light.one_minus_inv * a * c - receiver.one_minus_inv * tau;
    let dg = 2.0 * dk * a * b
        + 2.0 * k * (-h.x * b + a * (-2.0 * h.y * tau - 2.0 * h.x))
        + light.one_minus_inv * (-h.x * c + a * h.y)
        - receiver.one_minus_inv;
    (g, dg)
}

/// The arc of the plane that both the light and S see, as a τ bracket.
fn bracket(h: DVec2, light: &BodyTerms<f64>, receiver: &BodyTerms<f64>) -> (f64, f64) {
    let hi = if h.y < light.tan_half_cap * h.x {
        h.y / h.x
    } else {
        light.tan_half_cap
    };
    let ts = receiver.tan_half_cap;
    ((((h.y - h.x * ts) / (h.x + h.y * ts)).max(0.0)), hi)
}

/// Roots τ of Eberly's quartic inside the visible bracket with x > 0, y > 0.
///
/// With X = x|S|, Y = y|L| (both O(1)), p = 1/|L|, q = 1/|S|, his quartic
/// becomes `4 sin²σ Y⁴ - 4p sin²σ Y³ + (p² + q² + 2pq cos σ - 4) Y² +
/// 2(p - q cos σ) Y + 1 - q²`, and his x equation `X = (1 + pY - 2Y²) / (q +
/// 2Y cos σ)`. The coefficients do not overflow for distant lights, and
/// p = 0 is a directional light.
pub fn eberly_roots(h: DVec2, light: &BodyTerms<f64>, receiver: &BodyTerms<f64>) -> Vec<f64> {
    let (p, q) = (light.inv, receiver.inv);
    let cos_sigma = (h.x - h.y) * (h.x + h.y);
    let sin_sigma = 2.0 * h.x * h.y;
    let s2 = sin_sigma * sin_sigma;
    let roots = roots::find_roots_quartic(
        4.0 * s2,
        -4.0 * p * s2,
        p * p + q * q + 2.0 * p * q * cos_sigma - 4.0,
        2.0 * (p - q * cos_sigma),
        (1.0 - q) * (1.0 + q),
    );
    let (lo, hi) = bracket(h, light, receiver);
    roots
        .as_ref()
        .iter()
        .filter_map(|&y| {
            let x = (1.0 + p * y - 2.0 * y * y) / (q + 2.0 * y * cos_sigma);
            if !(x > 0.0 && y > 0.0) {
                return None;
            }
            // N = X ŝ + Y û in (u, v) coordinates, then τ = N_v / (|N| + N_u).
            let n = DVec2::new(x * cos_sigma + y, x * sin_sigma);
            let tau = n.y / (n.length() + n.x);
            (tau >= lo && tau <= hi).then_some(tau)
        })
        .collect()
}

/// τ of a lit receiver: Eberly's root, polished by bracketed Newton in f64.
pub fn solve(h: DVec2, light: &BodyTerms<f64>, receiver: &BodyTerms<f64>) -> f64 {
    let (mut lo, mut hi) = bracket(h, light, receiver);
    let mut tau = eberly_roots(h, light, receiver)
        .first()
        .copied()
        .unwrap_or(0.5 * (lo + hi));
    for _ in 0..MAX_POLISH_STEPS {
        let (g, dg) = residual(tau, h, light, receiver);
        if g == 0.0 {
            break;
        }
        if g > 0.0 {
            lo = tau;
        } else {
            hi = tau;
        }
        let mut next = tau - g / dg;
        if !(next >= lo && next <= hi) {
            next = 0.5 * (lo + hi);
        }
        let step = next - tau;
        tau = next;
        if step.abs() <= 1e-17 * tau || hi - lo <= 1e-17 * hi {
            break;
        }
    }
    tau
}

/// Point of reflection on the unit sphere for a receiver at sphere-local `s`.
pub fn reflection_point(s: DVec3, light: &LocalLight) -> Reflection {
    let receiver = body_terms(s);
    if receiver.inside {
        return Reflection::none(Status::Inside);
    }
    let lt = light_terms(light);
    let f = frame(s, light.xyz());
    if is_shadowed(&f, &lt, &receiver) {
        return Reflection::none(Status::Shadowed);
    }
    let tau = solve(f.half_sigma, &lt, &receiver);
    let k2 = 1.0 / (1.0 + tau * tau);
    Reflection {
        normal: ((1.0 - tau) * (1.0 + tau) * k2) * f.u + (2.0 * tau * k2) * f.v,
        status: Status::Lit,
    }
}

/// [`reflection_point`] for many receivers, on all cores (rayon).
pub fn reflection_points(receivers: &[DVec3], light: &LocalLight) -> Vec<Reflection> {
    receivers
        .par_iter()
        .map(|&s| reflection_point(s, light))
        .collect()
}
