//! Ground truth for the point of reflection, sharing nothing with the solvers.
//!
//! The solvers under test (the WGSL kernel, its CPU twin [`crate::math::reference`]
//! and Eberly's quartic in [`crate::math::eberly`]) all start from the same
//! factored residual. A ground truth that reused it would hide their common
//! mistakes, so this one is built from scratch, in double-double arithmetic
//! ([`twofloat`], about 32 significant digits):
//!
//! * The plane of S and L is set up from dot and cross products of the inputs
//!   themselves. The inputs are f64 (in the stress suite: f32 values widened,
//!   hence exact), every product of two f64 is exact in double-double, and
//!   the in-plane unit vector comes from (L × S) × L, whose components do not
//!   cancel even when S is nearly parallel to L.
//! * The status is decided by signs of algebraic expressions (no angles): S
//!   is inside when |S|² − 1 ≤ 0 and lit when the caps of the sphere seen by
//!   the light and by S overlap, σ < α_l + α_s, which squares out to
//!   `S·L − 1 + sqrt((|L|² − 1)(|S|² − 1)) > 0`.
//! * The root is bracketed by the arc that both see, in τ = tan(φ/2), where
//!   the reflection residual changes sign: sin(θ_L + θ_S) with θ_L, θ_S the
//!   signed angles of L − N and S − N from N, written as
//!   `(N × A)(N · B) + (N · A)(N × B)` with A ∝ L − N and B ∝ S − N and N a
//!   polynomial in τ, so that no trigonometric function is evaluated.
//! * A bisection in f64 narrows the bracket, then a bracketed secant step in
//!   double-double and a sign check on each side of it certify a bracket of
//!   relative width 2⁻⁹⁸. The certificate is returned ([`Truth::bracket`]).

use std::ops::{Add, Mul, Sub};

use glam::{DVec2, DVec3};
use twofloat::TwoFloat;

use crate::error::{Error, Result};
use crate::problem::{LocalLight, Status};

/// Relative width of the τ bracket that the truth certifies.
pub const CERTIFIED_RELATIVE_WIDTH: f64 = 3.155_443_620_884_047e-30; // 2^-98

/// Secant (or bisection) steps in double-double before giving up on a
/// certificate: from the f64 bracket one secant step is enough; the rest is
/// for the fallback from the whole arc, where secant and bisection alternate.
const MAX_SECANT_STEPS: usize = 200;

/// Times the double-double bracket around the f64 root is widened (16× each)
/// before falling back to the whole arc.
const MAX_WIDENINGS: usize = 16;

/// Bisection steps in f64: enough to reach adjacent f64 values from any
/// bracket inside [0, 1].
const MAX_BISECTION_STEPS: usize = 1100;

type Dd = TwoFloat;

/// The ground truth for one receiver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Truth {
    /// What the receiver sees.
    pub status: Status,
    /// Unit normal N at the reflection point, rounded to f64; NaN unless lit.
    pub normal: DVec3,
    /// τ = tan(φ/2), φ the angle of N from the light direction; NaN unless lit.
    pub tau: f64,
    /// Relative width of the bracket of τ whose ends were checked to give
    /// residuals of opposite signs; 0 when N is exact (S on the light's
    /// axis), NaN unless lit.
    pub bracket: f64,
}

impl Truth {
    fn none(status: Status) -> Truth {
        Truth {
            status,
            normal: DVec3::NAN,
            tau: f64::NAN,
            bracket: f64::NAN,
        }
    }
}

/// Arithmetic that the residual is written in: f64 for the bisection,
/// double-double for the certificate.
trait Real: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> {
    fn of(x: f64) -> Self;
}

impl Real for f64 {
    fn of(x: f64) -> f64 {
        x
    }
}

impl Real for Dd {
    fn of(x: f64) -> Dd {
        Dd::from(x)
    }
}

#[derive(Debug, Clone, Copy)]
struct Dd3 {
    x: Dd,
    y: Dd,
    z: Dd,
}

impl Dd3 {
    fn to_dvec3(self) -> DVec3 {
        DVec3::new(self.x.hi(), self.y.hi(), self.z.hi())
    }

    fn norm2(self) -> Dd {
        self.x * self.x + self.y * self.y + self.z * self.z
    }
}

/// a · b: exact products, double-double sum.
fn dot(a: DVec3, b: DVec3) -> Dd {
    Dd::new_mul(a.x, b.x) + Dd::new_mul(a.y, b.y) + Dd::new_mul(a.z, b.z)
}

/// a × b: each component the double-double difference of two exact products,
/// accurate to a few units of 2⁻¹⁰⁶ of itself however much they cancel.
fn cross(a: DVec3, b: DVec3) -> Dd3 {
    Dd3 {
        x: Dd::new_mul(a.y, b.z) - Dd::new_mul(a.z, b.y),
        y: Dd::new_mul(a.z, b.x) - Dd::new_mul(a.x, b.z),
        z: Dd::new_mul(a.x, b.y) - Dd::new_mul(a.y, b.x),
    }
}

/// w × b for a double-double w orthogonal to b: no component cancels below
/// |w||b|, so double-double products are enough.
fn cross_dd(w: Dd3, b: DVec3) -> Dd3 {
    Dd3 {
        x: w.y * b.z - w.z * b.y,
        y: w.z * b.x - w.x * b.z,
        z: w.x * b.y - w.y * b.x,
    }
}

/// |v|² − 1, the sign of which says whether v is outside the unit sphere.
fn norm2_minus_one(v: DVec3) -> Dd {
    // Largest square first, so that the −1 meets it before the small ones.
    let mut sq = [
        Dd::new_mul(v.x, v.x),
        Dd::new_mul(v.y, v.y),
        Dd::new_mul(v.z, v.z),
    ];
    sq.sort_by(|a, b| b.hi().total_cmp(&a.hi()));
    ((sq[0] - 1.0) + sq[1]) + sq[2]
}

/// a / b to double-double accuracy: long division with exact remainders.
///
/// twofloat 0.8's own division forms 1 − b·(1/b) in plain f64, which loses
/// the low word, so its quotients are only good to about 1e-16.
fn div(a: Dd, b: Dd) -> Dd {
    let q1 = a.hi() / b.hi();
    let r = a - b * q1;
    let q2 = r.hi() / b.hi();
    let r = r - b * q2;
    let q3 = r.hi() / b.hi();
    Dd::new_add(q1, q2) + q3
}

fn sqrt(x: Dd) -> Dd {
    if x.hi() <= 0.0 {
        Dd::from(0.0)
    } else {
        x.sqrt()
    }
}

/// The plane of S and the light, in double-double.
struct Plane {
    /// 1/|L|; 0 for a directional light.
    p: Dd,
    /// 1/|S|.
    q: Dd,
    cos_sigma: Dd,
    sin_sigma: Dd,
    /// The τ interval of the arc seen by both the light and S.
    lo: Dd,
    hi: Dd,
    /// Unit vector towards the light.
    u: Dd3,
    /// Unit vector in the plane, perpendicular to u, towards S; None when S
    /// is on the light's axis.
    v: Option<Dd3>,
}

/// The validated inputs and the quantities that decide the status.
struct Inputs {
    s: DVec3,
    l: DVec3,
    directional: bool,
    s2m1: Dd,
    l2m1: Dd,
    s_dot_l: Dd,
}

impl Inputs {
    fn new(s: DVec3, light: &LocalLight) -> Result<Inputs> {
        let l = light.xyz();
        if !s.is_finite() {
            return Err(Error::InvalidInput(format!("receiver {s} is not finite")));
        }
        if !light.0.is_finite() || l == DVec3::ZERO {
            return Err(Error::InvalidInput(format!(
                "light {} is not finite or has zero direction",
                light.0
            )));
        }
        let directional = light.is_directional();
        let l2m1 = norm2_minus_one(l);
        if !directional && l2m1.hi() <= 0.0 {
            return Err(Error::LightInsideSphere {
                distance: l.length(),
            });
        }
        Ok(Inputs {
            s,
            l,
            directional,
            s2m1: norm2_minus_one(s),
            l2m1,
            s_dot_l: dot(s, l),
        })
    }

    fn status(&self) -> Status {
        if self.s2m1.hi() <= 0.0 {
            return Status::Inside;
        }
        // Lit when cos σ > cos(α_l + α_s), multiplied by |S||L| > 0.
        let margin = if self.directional {
            self.s_dot_l + sqrt(dot(self.l, self.l)) * sqrt(self.s2m1)
        } else {
            self.s_dot_l - 1.0 + sqrt(self.l2m1 * self.s2m1)
        };
        if margin.hi() > 0.0 {
            Status::Lit
        } else {
            Status::Shadowed
        }
    }

    fn plane(&self) -> Plane {
        let (s, l) = (self.s, self.l);
        let s_len = sqrt(dot(s, s));
        let l_len = sqrt(dot(l, l));
        let w = cross(l, s);
        let w_len = sqrt(w.norm2());
        let norms = s_len * l_len;
        let c = self.s_dot_l;
        // tan(σ/2) = sin σ / (1 + cos σ); past π/2 use (1 − cos σ) / sin σ,
        // which does not cancel.
        let tan_half_sigma = if c.hi() >= 0.0 {
            div(w_len, norms + c)
        } else {
            div(norms - c, w_len)
        };
        let tan_half_cap = |d2m1: Dd, len: Dd| div(sqrt(d2m1), len + 1.0);
        let t_l = if self.directional {
            Dd::from(1.0)
        } else {
            tan_half_cap(self.l2m1, l_len)
        };
        let t_s = tan_half_cap(self.s2m1, s_len);
        let hi = if tan_half_sigma < t_l {
            tan_half_sigma
        } else {
            t_l
        };
        // tan((σ − α_s)/2).
        let lo = div(tan_half_sigma - t_s, tan_half_sigma * t_s + 1.0);
        let lo = if lo.hi() > 0.0 { lo } else { Dd::from(0.0) };
        let u = Dd3 {
            x: div(Dd::from(l.x), l_len),
            y: div(Dd::from(l.y), l_len),
            z: div(Dd::from(l.z), l_len),
        };
        let v = (w_len.hi() > 0.0).then(|| {
            let t = cross_dd(w, l);
            let k = w_len * l_len;
            Dd3 {
                x: div(t.x, k),
                y: div(t.y, k),
                z: div(t.z, k),
            }
        });
        Plane {
            p: if self.directional {
                Dd::from(0.0)
            } else {
                div(Dd::from(1.0), l_len)
            },
            q: div(Dd::from(1.0), s_len),
            cos_sigma: div(c, norms),
            sin_sigma: div(w_len, norms),
            lo,
            hi,
            u,
            v,
        }
    }
}

/// Coefficients of the residual in the arithmetic `T`.
#[derive(Debug, Clone, Copy)]
struct Coefficients<T> {
    p: T,
    q: T,
    cos_sigma: T,
    sin_sigma: T,
}

fn cross2<T: Real>(a: (T, T), b: (T, T)) -> T {
    a.0 * b.1 - a.1 * b.0
}

fn dot2<T: Real>(a: (T, T), b: (T, T)) -> T {
    a.0 * b.0 + a.1 * b.1
}

/// sin(θ_L + θ_S) times a positive factor, at N(τ) in the (u, v) plane.
///
/// With n = (1 − τ², 2τ) and m = |n| = 1 + τ², N = n/m. A = m(û − pN)
/// points along L − N, B = m(ŝ − qN) along S − N. The angles of A and B from
/// N are opposite at the reflection point, so the sine of their sum,
/// `((n × A)(n · B) + (n · A)(n × B)) / (m² |A| |B|)`, vanishes there; it is
/// positive at φ = 0 and negative at φ = σ.
fn residual<T: Real>(tau: T, k: &Coefficients<T>) -> T {
    let one = T::of(1.0);
    let tt = tau * tau;
    let n = (one - tt, T::of(2.0) * tau);
    let m = one + tt;
    let a = (m - k.p * n.0, T::of(0.0) - k.p * n.1);
    let b = (m * k.cos_sigma - k.q * n.0, m * k.sin_sigma - k.q * n.1);
    cross2(n, a) * dot2(n, b) + dot2(n, a) * cross2(n, b)
}

/// Root of the residual in [lo, hi] (residual > 0 at lo, < 0 at hi), as a
/// double-double τ and the relative width of its certified bracket.
fn solve_tau(plane: &Plane) -> (Dd, f64) {
    let dd = Coefficients {
        p: plane.p,
        q: plane.q,
        cos_sigma: plane.cos_sigma,
        sin_sigma: plane.sin_sigma,
    };
    if plane.hi <= plane.lo {
        // Lit by a margin below double-double resolution: the arc is a point.
        return (plane.hi, 0.0);
    }
    let (a, b) = bisect_f64(plane, &dd);
    let (lo, hi) = dd_bracket(plane, &dd, a, b);
    certify(&dd, lo, hi)
}

/// Bisection in f64 to adjacent values (or to f64 noise).
fn bisect_f64(plane: &Plane, dd: &Coefficients<Dd>) -> (f64, f64) {
    let f64c = Coefficients {
        p: dd.p.hi(),
        q: dd.q.hi(),
        cos_sigma: dd.cos_sigma.hi(),
        sin_sigma: dd.sin_sigma.hi(),
    };
    let (mut a, mut b) = (plane.lo.hi(), plane.hi.hi());
    for _ in 0..MAX_BISECTION_STEPS {
        let mid = 0.5 * (a + b);
        if mid <= a || mid >= b {
            break;
        }
        if residual(mid, &f64c) > 0.0 {
            a = mid;
        } else {
            b = mid;
        }
    }
    (a, b)
}

/// A double-double bracket around the f64 one [a, b], widened until the
/// signs are right: f64 noise can put the f64 bracket off by more than its
/// width. The whole arc when no widening does.
fn dd_bracket(plane: &Plane, dd: &Coefficients<Dd>, a: f64, b: f64) -> (Dd, Dd) {
    let centre = Dd::from(0.5 * (a + b));
    let mut half = (b - a).max(f64::EPSILON * b);
    for _ in 0..MAX_WIDENINGS {
        let l = clamp_dd(centre - half, plane.lo, plane.hi);
        let h = clamp_dd(centre + half, plane.lo, plane.hi);
        let ok_lo = l == plane.lo || residual(l, dd).hi() > 0.0;
        let ok_hi = h == plane.hi || residual(h, dd).hi() < 0.0;
        if ok_lo && ok_hi {
            return (l, h);
        }
        half *= 16.0;
    }
    (plane.lo, plane.hi)
}

/// Narrows [lo, hi] in double-double until its relative width is
/// [`CERTIFIED_RELATIVE_WIDTH`], checking the residual's sign on each side.
fn certify(dd: &Coefficients<Dd>, mut lo: Dd, mut hi: Dd) -> (Dd, f64) {
    let mut f_lo = residual(lo, dd);
    let mut f_hi = residual(hi, dd);
    let mut bisect = false;
    for _ in 0..MAX_SECANT_STEPS {
        let width = hi - lo;
        if width.hi() <= CERTIFIED_RELATIVE_WIDTH * hi.hi() {
            break;
        }
        // Secant through the bracket ends (its quotient only steers, so
        // twofloat's division is good enough), kept strictly inside; after a
        // step that failed to certify, bisect once so that a lopsided
        // bracket cannot stall the secant.
        let mut x = lo + width * (f_lo / (f_lo - f_hi));
        if bisect || !(x > lo && x < hi) {
            x = lo + width * 0.5;
        }
        let eps = Dd::from(0.5 * CERTIFIED_RELATIVE_WIDTH * x.hi());
        let (xl, xr) = (x - eps, x + eps);
        let (fl, fr) = (residual(xl, dd), residual(xr, dd));
        if xl > lo && fl.hi() > 0.0 {
            lo = xl;
            f_lo = fl;
        }
        if xr < hi && fr.hi() < 0.0 {
            hi = xr;
            f_hi = fr;
        }
        bisect = !(fl.hi() > 0.0 && fr.hi() < 0.0);
        if bisect {
            // The root is more than eps from x: x itself narrows the bracket.
            let fx = residual(x, dd);
            if fx.hi() > 0.0 {
                lo = x;
                f_lo = fx;
            } else if fx.hi() < 0.0 {
                hi = x;
                f_hi = fx;
            } else {
                return (x, 0.0);
            }
        }
    }
    let tau = lo + (hi - lo) * 0.5;
    (tau, (hi - lo).hi() / tau.hi())
}

fn clamp_dd(x: Dd, lo: Dd, hi: Dd) -> Dd {
    if x < lo {
        lo
    } else if x > hi {
        hi
    } else {
        x
    }
}

/// Status of a receiver at sphere-local `s`: the signs of algebraic
/// expressions of the inputs, evaluated in double-double (see the module
/// docs).
pub fn status(s: DVec3, light: &LocalLight) -> Result<Status> {
    Ok(Inputs::new(s, light)?.status())
}

/// The ground truth for a receiver at sphere-local `s`, taking `s` and
/// `light` as exact.
pub fn solve(s: DVec3, light: &LocalLight) -> Result<Truth> {
    let inputs = Inputs::new(s, light)?;
    let status = inputs.status();
    if status != Status::Lit {
        return Ok(Truth::none(status));
    }
    let plane = inputs.plane();
    let Some(v) = plane.v else {
        // S on the light's side of its axis: N points at the light.
        return Ok(Truth {
            status,
            normal: plane.u.to_dvec3(),
            tau: 0.0,
            bracket: 0.0,
        });
    };
    let (tau, bracket) = solve_tau(&plane);
    let tt = tau * tau;
    let m = tt + 1.0;
    let (nu, nv) = (div(1.0 - tt, m), div(tau * 2.0, m));
    let u = plane.u;
    let normal = Dd3 {
        x: nu * u.x + nv * v.x,
        y: nu * u.y + nv * v.y,
        z: nu * u.z + nv * v.z,
    };
    Ok(Truth {
        status,
        normal: normal.to_dvec3(),
        tau: tau.hi(),
        bracket,
    })
}

/// The in-plane residual of the truth, in f64, at angle `phi` of N from the
/// light direction, for a receiver at angle `sigma` from it: for tests that
/// check it against the law of reflection written with angles.
pub fn residual_at(phi: f64, sigma: f64, inv_light: f64, inv_receiver: f64) -> f64 {
    let tau = (0.5 * phi).tan();
    let k = Coefficients {
        p: inv_light,
        q: inv_receiver,
        cos_sigma: sigma.cos(),
        sin_sigma: sigma.sin(),
    };
    let n = DVec2::new(1.0 - tau * tau, 2.0 * tau);
    residual(tau, &k) / n.length_squared().powi(2)
}
