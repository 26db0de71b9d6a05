//! CPU f64 reference solver: the source of truth for every GPU result.
//!
//! Keep in sync with `shaders/reflection.wgsl`: the stages have the same
//! names and the same shape (`body_terms`, `plane_frame`, `is_shadowed`,
//! `reflection_residual`, `solve_in_plane`, `reflection_point`). The two
//! differences are deliberate:
//!
//! * the initial root comes from Eberly's quartic (scaled so that its
//!   coefficients are O(1), solved for all real roots, the root with x > 0,
//!   y > 0 inside the visible arc taken), not from the shader's cheap guess;
//! * the Newton polish runs in f64 to convergence, on the same bracketed,
//!   factored residual as the shader (the shader's form is multiplied by
//!   1 + τ² to save a division; the roots and signs are the same).
//!
//! The shader also splits two stages for speed, which the reference keeps
//! whole: it prepares the light once per dispatch (`prepare_light`,
//! `PreparedLight`; here [`light_terms`] on each call), and it classifies
//! with an unnormalised half-angle (`sigma_frame`) before it builds the
//! rest of the frame (`plane_frame`); here [`plane_frame`] does both, and
//! [`is_shadowed`] reads the normalised half-angle, which gives the same
//! answer.
//!
//! Visibility is classified explicitly (`is_shadowed`): x > 0, y > 0 alone
//! does not detect shadow, because a receiver just below the horizon still
//! has one such root with `(S - N) · N < 0`.

use glam::{DVec2, DVec3};
use rayon::prelude::*;

use crate::scene::{LocalLight, Status};

/// Newton steps after the initial root; the bracket guarantees progress,
/// convergence to f64 precision takes a handful.
const MAX_NEWTON_STEPS: usize = 64;

/// Result of [`reflection_point`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reflection {
    /// Unit outward normal N (sphere-local = world orientation); NaN unless lit.
    pub normal: DVec3,
    /// What the receiver sees.
    pub status: Status,
}

impl Reflection {
    fn none(status: Status) -> Reflection {
        Reflection {
            normal: DVec3::NAN,
            status,
        }
    }
}

/// Distance terms of one body (light or receiver); see the WGSL twin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyTerms {
    /// 1/d; 0 for a light at infinity.
    pub inv: f64,
    /// 1 - 1/d, accurate also near the surface.
    pub one_minus_inv: f64,
    /// tan(alpha/2), cos(alpha) = 1/d: half the angular radius of the visible cap.
    pub tan_half_cap: f64,
    /// 1 - tan(alpha/2), accurate also for distant bodies.
    pub one_minus_tan_half_cap: f64,
    /// The body is inside the sphere or on it.
    pub inside: bool,
}

/// The plane of S and L; see the WGSL twin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneFrame {
    /// Unit vector towards the light.
    pub u: DVec3,
    /// Unit vector perpendicular to `u` in the plane, towards S (0 when S ∥ L).
    pub v: DVec3,
    /// (cos(σ/2), sin(σ/2)), σ the angle between S and L.
    pub half_sigma: DVec2,
}

/// `a*b - c*d` accurate to a few ulp of the result (Kahan's algorithm; Rust's
/// `mul_add` is always fused).
pub fn difference_of_products(a: f64, b: f64, c: f64, d: f64) -> f64 {
    let cd = c * d;
    let err = (-c).mul_add(d, cd);
    let dop = a.mul_add(b, -cd);
    dop + err
}

/// `a × b` with each component from [`difference_of_products`].
pub fn cross_accurate(a: DVec3, b: DVec3) -> DVec3 {
    DVec3::new(
        difference_of_products(a.y, b.z, a.z, b.y),
        difference_of_products(a.z, b.x, a.x, b.z),
        difference_of_products(a.x, b.y, a.y, b.x),
    )
}

fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// `|v|² - 1` without the cancellation of forming `|v|²` first.
pub fn norm2_minus_one(v: DVec3) -> f64 {
    let mut sum = -1.0;
    let mut comp = 0.0;
    for x in v.to_array() {
        let p = x * x;
        let e = x.mul_add(x, -p);
        let (s, c) = two_sum(sum, p);
        sum = s;
        comp += c + e;
    }
    sum + comp
}

fn body_terms_from_inv(inv: f64, one_minus_inv: f64, inside: bool) -> BodyTerms {
    let opi = 1.0 + inv;
    let t = (one_minus_inv.max(0.0) / opi).sqrt();
    let one_minus_t = (2.0 * inv / opi) / (1.0 + t);
    BodyTerms {
        inv,
        one_minus_inv,
        tan_half_cap: t,
        one_minus_tan_half_cap: one_minus_t,
        inside,
    }
}

/// Distance terms of a point at `v` (a receiver or a point light).
pub fn body_terms(v: DVec3) -> BodyTerms {
    let d = v.length();
    if d < 2.0 {
        let d2m1 = norm2_minus_one(v);
        body_terms_from_inv(1.0 / d, (d2m1 / (d + 1.0)) / d, d2m1 <= 0.0)
    } else {
        body_terms_from_inv(1.0 / d, 1.0 - 1.0 / d, false)
    }
}

/// Distance terms of a light (a directional light is at distance ∞).
pub fn light_terms(light: &LocalLight) -> BodyTerms {
    if light.is_directional() {
        body_terms_from_inv(0.0, 1.0, false)
    } else {
        body_terms(light.xyz())
    }
}

/// The plane of `s` and the light direction `l`, with σ/2.
pub fn plane_frame(s: DVec3, l: DVec3) -> PlaneFrame {
    let u = l.normalize();
    let w = cross_accurate(s, l);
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
    // S exactly behind the light: σ = π.
    let half_sigma = if h.length() > 0.0 {
        h / h.length()
    } else {
        DVec2::Y
    };
    PlaneFrame { u, v, half_sigma }
}

/// True when no point of the sphere is seen by both the light and S.
pub fn is_shadowed(frame: &PlaneFrame, light: &BodyTerms, receiver: &BodyTerms) -> bool {
    let one_minus_tt =
        light.one_minus_tan_half_cap + light.tan_half_cap * receiver.one_minus_tan_half_cap;
    let tan_sum = light.tan_half_cap + receiver.tan_half_cap;
    frame.half_sigma.y * one_minus_tt >= frame.half_sigma.x * tan_sum
}

/// The factored reflection residual and its derivative in τ = tan(φ/2).
pub fn reflection_residual(
    tau: f64,
    h: DVec2,
    light: &BodyTerms,
    receiver: &BodyTerms,
) -> (f64, f64) {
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
pub fn visible_bracket(h: DVec2, light: &BodyTerms, receiver: &BodyTerms) -> (f64, f64) {
    let hi = if h.y < light.tan_half_cap * h.x {
        h.y / h.x
    } else {
        light.tan_half_cap
    };
    let ts = receiver.tan_half_cap;
    let lo = ((h.y - h.x * ts) / (h.x + h.y * ts)).max(0.0);
    (lo, hi)
}

/// Roots τ of Eberly's quartic inside the visible bracket with x > 0, y > 0.
///
/// Eberly writes N = xS + yL. With X = x|S|, Y = y|L| (both O(1)), p = 1/|L|,
/// q = 1/|S|, his quartic r(y) divided by |S|²|L|⁰ becomes
/// `4 sin²σ Y⁴ - 4p sin²σ Y³ + (p² + q² + 2pq cos σ - 4) Y² + 2(p - q cos σ) Y + 1 - q²`,
/// and his x equation `X = (1 + pY - 2Y²) / (q + 2Y cos σ)`. The coefficients
/// no longer overflow for distant lights, and p = 0 is a directional light.
pub fn eberly_roots(h: DVec2, light: &BodyTerms, receiver: &BodyTerms) -> Vec<f64> {
    let (p, q) = (light.inv, receiver.inv);
    // cos σ and sin σ from the half angle.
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
    let (lo, hi) = visible_bracket(h, light, receiver);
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

/// Root τ = tan(φ/2) of the residual for a lit receiver: Eberly's root,
/// polished by bracketed Newton in f64.
pub fn solve_in_plane(h: DVec2, light: &BodyTerms, receiver: &BodyTerms) -> f64 {
    let (mut lo, mut hi) = visible_bracket(h, light, receiver);
    let mut tau = eberly_roots(h, light, receiver)
        .first()
        .copied()
        .unwrap_or(0.5 * (lo + hi));
    for _ in 0..MAX_NEWTON_STEPS {
        let (g, dg) = reflection_residual(tau, h, light, receiver);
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

/// N = cos φ u + sin φ v from τ = tan(φ/2), without trigonometry.
pub fn normal_from_tau(frame: &PlaneFrame, tau: f64) -> DVec3 {
    let k2 = 1.0 / (1.0 + tau * tau);
    ((1.0 - tau) * (1.0 + tau) * k2) * frame.u + (2.0 * tau * k2) * frame.v
}

/// Status of a receiver without solving for N.
pub fn receiver_status(s: DVec3, light: &LocalLight) -> Status {
    let receiver = body_terms(s);
    if receiver.inside {
        return Status::Inside;
    }
    if is_shadowed(&plane_frame(s, light.xyz()), &light_terms(light), &receiver) {
        return Status::Shadowed;
    }
    Status::Lit
}

/// Point of reflection on the unit sphere for a receiver at sphere-local `s`.
pub fn reflection_point(s: DVec3, light: &LocalLight) -> Reflection {
    let receiver = body_terms(s);
    if receiver.inside {
        return Reflection::none(Status::Inside);
    }
    let lt = light_terms(light);
    let frame = plane_frame(s, light.xyz());
    if is_shadowed(&frame, &lt, &receiver) {
        return Reflection::none(Status::Shadowed);
    }
    let tau = solve_in_plane(frame.half_sigma, &lt, &receiver);
    Reflection {
        normal: normal_from_tau(&frame, tau),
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

/// [`reflection_point`] for many receivers, on the calling thread only.
pub fn reflection_points_serial(receivers: &[DVec3], light: &LocalLight) -> Vec<Reflection> {
    receivers
        .iter()
        .map(|&s| reflection_point(s, light))
        .collect()
}
