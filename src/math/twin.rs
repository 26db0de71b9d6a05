//! The CPU twin of `shaders/reflection.wgsl`: the same functions, with the
//! same names, the same stages and the same operations in the same order,
//! written once and evaluated in either precision ([`Real`] is `f32` or
//! `f64`) or in lanes of f64 ([`crate::math::lanes::F64Lanes`]).
//! `twin::<f32>` mirrors the crate's f32 kernel; `twin::<f64>` is the
//! crate's CPU reference ([`crate::math::reference`]) and mirrors
//! `shaders/reflection_f64.wgsl`, the f64 kernel; `twin::<F64Lanes<8>>` is
//! the same f64 twin on eight receivers at once, the fast CPU backend
//! ([`crate::math::reference::reflection_points`]).
//!
//! # Branches
//!
//! Where the WGSL chooses per receiver (an `if` that sets a value), the
//! twin computes both values and keeps one with [`select`], lane by lane;
//! it branches only where every lane goes the same way ([`Mask::any`] and
//! [`Mask::all`] guard the work that no lane needs, such as the exact
//! squares of a far receiver). So a lane does the f64 operations of the
//! branch that the scalar twin takes for that receiver, and the lanes and
//! one receiver give the same bits (checked by `tests/lanes.rs` and the
//! tests of [`crate::math::reference`]). Newton runs until every lane has
//! converged or [`Real::MAX_NEWTON_STEPS`] are done, each lane keeping its
//! τ from the step where it converged; lanes that are not lit solve a
//! trivial problem instead (see [`reflection_point_prepared`]).
//!
//! # Which WGSL functions have a twin here
//!
//! | WGSL | twin | |
//! |---|---|---|
//! | `pow2_scale` | [`pow2_scale`] | the same power of two, read off the exponent bits; `reflection_f64.wgsl` scales by 1 (WGSL has no bit casts of f64, and the squares of the receivers the host sends it, within 1e150 radii (`problem::local_f64`), cannot overflow f64), and scaling by a power of two is exact, so the results are the same |
//! | `length_scaled`, `body_terms_from_inv`, `body_terms`, `light_terms` | same names | |
//! | `PreparedLight`, `prepare_light`, `SigmaFrame`, `sigma_frame` | same names | |
//! | `PlaneFrame`, `plane_frame`, `is_shadowed` | same names | |
//! | `reflection_residual`, `visible_bracket`, `initial_guess`, `solve_in_plane` | same names | |
//! | `normal_from_tau`, `receiver_status_prepared`, `receiver_status` | same names | |
//! | `reflection_point_prepared`, `reflection_point`, `Reflection`, `BodyTerms` | same names | |
//! | `difference_of_products`, `cross_accurate`, `norm2_minus_one` | same names, same contract | exact with a fused multiply-add (Rust's `mul_add` is always fused) instead of 12-bit splits; `reflection_f64.wgsl` (which takes f64 receivers, f64 end to end) uses the same algorithms with WGSL's `fma`, which is exact where the driver fuses it |
//! | `split_f32`, `two_sum` | none | the shader's way to exact products without a guaranteed fma; the twin does not need it |
//! | `nan_f32` | none | [`Real::nan`] |
//! | `prepared_light` | none | a [`PreparedLight`] made on the host ([`crate::math::reference::prepared_f32`]), which the WGSL function only assembles |
//!
//! The other WGSL files: `receiver_position` in `kernel.wgsl` has its f32
//! twin in [`crate::grid::receiver_position`], and the kernel's world outputs
//! (the `needs_world` block) theirs in [`crate::math::optics`]. The
//! report-only root finders of `variants.wgsl` (`solve_in_plane_fixed`,
//! `solve_closed_form`, `cubic_largest_root`, `reflection_point_variant`)
//! have none: they exist to be timed and measured on the GPU against this
//! reference. Eberly's quartic on the CPU is `math::eberly` (with the `eval`
//! feature), an independent solver rather than a twin.
//!
//! Two differences of precision rather than of method: the WGSL builtins
//! `inverseSqrt` and `sqrt` have a few ulp of error where the twin's
//! `1 / sqrt` and `sqrt` are correctly rounded, and a compiler may fuse a
//! multiply-add in the shader that the twin does not. So the f32 twin agrees
//! with the GPU to a few ulp, not bit for bit.
//!
//! ```
//! use alhazen::math::real::{V3, V4};
//! use alhazen::math::twin::reflection_point;
//! use alhazen::Status;
//! // A receiver above the light's axis sees the light reflected at the pole.
//! let r = reflection_point(V3::new(0.0f32, 0.0, 2.0), V4::new(0.0, 0.0, 3.0, 1.0));
//! assert_eq!(r.status, Status::Lit);
//! assert_eq!((r.normal.x, r.normal.y, r.normal.z), (0.0, 0.0, 1.0));
//! ```

use crate::math::real::{Real, V3, V4};

use crate::math::real::{Mask, clamp, select};

/// Result of [`reflection_point`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reflection<T: Real> {
    /// Unit outward normal N at the reflection point; NaN unless lit.
    pub normal: V3<T>,
    /// What the receiver sees ([`crate::Status`], one per lane for lanes).
    pub status: T::Status,
}

/// Distance terms of one body (light or receiver) at distance d from the centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyTerms<T: Real> {
    /// 1/d; 0 for a light at infinity.
    pub inv: T,
    /// 1 − 1/d, accurate also when d is close to 1.
    pub one_minus_inv: T,
    /// tan(α/2) where cos α = 1/d: half the angular radius of the cap of
    /// the sphere visible from the body.
    pub tan_half_cap: T,
    /// 1 − tan(α/2), accurate also for distant bodies.
    pub one_minus_tan_half_cap: T,
    /// |v|² − 1 ≤ 0: the body is inside the sphere or on it.
    pub inside: T::Mask,
}

impl<T: Real> BodyTerms<T> {
    /// WGSL `select(f, t, cond)` of every term.
    ///
    /// ```
    /// use alhazen::math::real::V3;
    /// use alhazen::math::twin::{body_terms, BodyTerms};
    /// let (near, far) = (body_terms(V3::new(0.0f64, 0.0, 1.5)), body_terms(V3::new(0.0, 0.0, 9.0)));
    /// assert_eq!(BodyTerms::select(near, far, true), far);
    /// ```
    #[inline(always)]
    pub fn select(f: BodyTerms<T>, t: BodyTerms<T>, cond: T::Mask) -> BodyTerms<T> {
        BodyTerms {
            inv: select(f.inv, t.inv, cond),
            one_minus_inv: select(f.one_minus_inv, t.one_minus_inv, cond),
            tan_half_cap: select(f.tan_half_cap, t.tan_half_cap, cond),
            one_minus_tan_half_cap: select(
                f.one_minus_tan_half_cap,
                t.one_minus_tan_half_cap,
                cond,
            ),
            inside: (f.inside & !cond) | (t.inside & cond),
        }
    }
}

/// The plane of S and L with everything the 1-D solve needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneFrame<T> {
    /// Unit vector towards the light.
    pub u: V3<T>,
    /// Unit vector perpendicular to u, in the plane, towards S (0 when S ∥ L).
    pub v: V3<T>,
    /// (cos(σ/2), sin(σ/2)), σ the angle between S and L.
    pub half_sigma: (T, T),
}

/// `a*b - c*d` accurate to a few ulp of the result however much the
/// products cancel (Kahan's algorithm with a fused multiply-add).
#[inline(always)]
pub fn difference_of_products<T: Real>(a: T, b: T, c: T, d: T) -> T {
    let cd = c * d;
    let err = (-c).mul_add(d, cd);
    let dop = a.mul_add(b, -cd);
    dop + err
}

/// `a × b`, each component by [`difference_of_products`].
#[inline(always)]
pub fn cross_accurate<T: Real>(a: V3<T>, b: V3<T>) -> V3<T> {
    V3::new(
        difference_of_products(a.y, b.z, a.z, b.y),
        difference_of_products(a.z, b.x, a.x, b.z),
        difference_of_products(a.x, b.y, a.y, b.x),
    )
}

/// `|v|² − 1` without the cancellation of forming `|v|²` first: exact
/// squares (by fma) in a compensated sum.
#[inline(always)]
pub fn norm2_minus_one<T: Real>(v: V3<T>) -> T {
    let mut sum = -T::ONE;
    let mut comp = T::ZERO;
    for x in [v.x, v.y, v.z] {
        let p = x * x;
        let e = x.mul_add(x, -p);
        let s = sum + p;
        let bb = s - sum;
        let c = (sum - (s - bb)) + (p - bb);
        sum = s;
        comp = comp + (c + e);
    }
    sum + comp
}

/// Power of two k that brings the largest component of v into [0.5, 1),
/// and 1/k.
#[inline(always)]
pub fn pow2_scale<T: Real>(v: V3<T>) -> (T, T) {
    T::pow2_scale_of(v.x.abs().max(v.y.abs().max(v.z.abs())))
}

/// |v| without overflow or underflow, for any finite v.
#[inline(always)]
pub fn length_scaled<T: Real>(v: V3<T>) -> T {
    let k = pow2_scale(v);
    let vs = v * k.0;
    vs.dot(vs).sqrt() * k.1
}

/// The terms of a body from 1/d and 1 − 1/d.
#[inline(always)]
pub fn body_terms_from_inv<T: Real>(inv: T, one_minus_inv: T, inside: T::Mask) -> BodyTerms<T> {
    let two = T::lit(2.0);
    let r = T::ONE / (T::ONE + inv);
    let t = (one_minus_inv.max(T::ZERO) * r).sqrt();
    let one_minus_t = two * inv * r / (T::ONE + t);
    BodyTerms {
        inv,
        one_minus_inv,
        tan_half_cap: t,
        one_minus_tan_half_cap: one_minus_t,
        inside,
    }
}

/// Distance terms of a point at v (a receiver, or a point light).
#[inline(always)]
pub fn body_terms<T: Real>(v: V3<T>) -> BodyTerms<T> {
    let k = pow2_scale(v);
    let vs = v * k.0;
    let vs2 = vs.dot(vs);
    let inv_scaled = vs2.inverse_sqrt();
    let inv = inv_scaled * k.0;
    let mut one_minus_inv = T::ONE - inv;
    let mut inside = T::Mask::splat(false);
    // |v| < 2: take |v| − 1 from the accurate |v|² − 1.
    let near = inv.gt(T::lit(0.5));
    if near.any() {
        let d = vs2 * inv_scaled * k.1;
        let d2m1 = norm2_minus_one(v);
        one_minus_inv = select(one_minus_inv, d2m1 * inv / (d + T::ONE), near);
        inside = near & d2m1.le(T::ZERO);
    }
    body_terms_from_inv(inv, one_minus_inv, inside)
}

/// Distance terms of a homogeneous light.
pub fn light_terms<T: Real>(light: V4<T>) -> BodyTerms<T> {
    let at_infinity = light.w.eq(T::ZERO);
    let far = body_terms_from_inv(T::ZERO, T::ONE, T::Mask::splat(false));
    if at_infinity.all() {
        return far;
    }
    BodyTerms::select(body_terms(light.xyz), far, at_infinity)
}

/// Everything that depends on the light alone, computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PreparedLight<T: Real> {
    /// The light's xyz times a power of two, largest component in [0.5, 1).
    pub dir: V3<T>,
    /// Unit vector towards the light.
    pub u: V3<T>,
    /// Distance terms; 1/d = 0 for a directional light.
    pub terms: BodyTerms<T>,
}

impl PreparedLight<f64> {
    /// The same light in every lane of `U` (rounded to `U`'s precision), as
    /// a uniform reaches every invocation of a kernel.
    ///
    /// ```
    /// use alhazen::math::lanes::F64Lanes;
    /// use alhazen::math::real::V4;
    /// use alhazen::math::twin::prepare_light;
    /// let light = prepare_light(V4::new(0.0, 0.0, 3.0, 1.0));
    /// assert_eq!(light.splat::<F64Lanes<4>>().u.z, F64Lanes([1.0; 4]));
    /// ```
    pub fn splat<U: Real>(&self) -> PreparedLight<U> {
        let v3 = |v: V3<f64>| V3::new(U::lit(v.x), U::lit(v.y), U::lit(v.z));
        let t = self.terms;
        PreparedLight {
            dir: v3(self.dir),
            u: v3(self.u),
            terms: BodyTerms {
                inv: U::lit(t.inv),
                one_minus_inv: U::lit(t.one_minus_inv),
                tan_half_cap: U::lit(t.tan_half_cap),
                one_minus_tan_half_cap: U::lit(t.one_minus_tan_half_cap),
                inside: U::Mask::splat(t.inside),
            },
        }
    }
}

/// A homogeneous light prepared for [`reflection_point_prepared`].
pub fn prepare_light<T: Real>(light: V4<T>) -> PreparedLight<T> {
    let dir = light.xyz * pow2_scale(light.xyz).0;
    PreparedLight {
        dir,
        u: dir.normalize(),
        terms: light_terms(light),
    }
}

/// The angle σ between S and the light as an unnormalised half-angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SigmaFrame<T> {
    /// S' × L' of the scaled S' and L', exact when S is nearly (anti)parallel to L.
    pub w: V3<T>,
    /// |w|² (`w_dot_w` in the WGSL too).
    pub w_dot_w: T,
    /// |S'||L'| (1 + cos σ, sin σ); 0 only for σ = π exactly.
    pub h: (T, T),
}

/// See the WGSL `sigma_frame`.
#[inline(always)]
pub fn sigma_frame<T: Real>(s: V3<T>, light: &PreparedLight<T>) -> SigmaFrame<T> {
    let ss = s * pow2_scale(s).0;
    let ls = light.dir;
    let norms2 = ss.dot(ss) * ls.dot(ls);
    let mut w = ss.cross(ls);
    let mut w2 = w.dot(w);
    let near_axis = w2.lt(T::lit(0.01) * norms2);
    if near_axis.any() {
        let accurate = cross_accurate(ss, ls);
        w = V3::select(w, accurate, near_axis);
        w2 = select(w2, accurate.dot(accurate), near_axis);
    }
    let norms = norms2.sqrt();
    let c = ss.dot(ls);
    let hx = select(norms + c, w2 / (norms - c), c.lt(T::ZERO));
    SigmaFrame {
        w,
        w_dot_w: w2,
        h: (hx, w2.sqrt()),
    }
}

/// The plane of S and the light, with the half angle of σ.
#[inline(always)]
pub fn plane_frame<T: Real>(sigma: &SigmaFrame<T>, light: &PreparedLight<T>) -> PlaneFrame<T> {
    // Re-orthogonalised against u and normalised by its own length (see the
    // WGSL for why), after a power-of-two scaling.
    let mut v = light.u.cross(sigma.w);
    v = v - light.u * v.dot(light.u);
    let vs = v * pow2_scale(v).0;
    let v2 = vs.dot(vs);
    v = V3::select(V3::ZERO, vs * v2.inverse_sqrt(), v2.gt(T::ZERO));
    let (hx, hy) = sigma.h;
    let h2 = hx * hx + hy * hy;
    let k = h2.inverse_sqrt();
    let some = h2.gt(T::ZERO);
    PlaneFrame {
        u: light.u,
        v,
        half_sigma: (select(T::ZERO, hx * k, some), select(T::ONE, hy * k, some)),
    }
}

/// True where S sees no point of the sphere that the light also sees.
#[inline(always)]
pub fn is_shadowed<T: Real>(h: (T, T), light: &BodyTerms<T>, receiver: &BodyTerms<T>) -> T::Mask {
    let one_minus_tt =
        light.one_minus_tan_half_cap + light.tan_half_cap * receiver.one_minus_tan_half_cap;
    let tan_sum = light.tan_half_cap + receiver.tan_half_cap;
    (h.1 * one_minus_tt).ge(h.0 * tan_sum)
}

/// The division-free reflection residual and its derivative in τ = tan(φ/2).
#[inline(always)]
pub fn reflection_residual<T: Real>(
    tau: T,
    h: (T, T),
    light: &BodyTerms<T>,
    receiver: &BodyTerms<T>,
) -> (T, T) {
    let (hx, hy) = h;
    let two = T::lit(2.0);
    let a = hy - hx * tau;
    let b = hy * (T::ONE - tau * tau) - two * hx * tau;
    let c = hx + hy * tau;
    let opt = T::ONE + tau * tau;
    let m = light.one_minus_inv * a * c - receiver.one_minus_inv * tau;
    let g = two * tau * a * b + opt * m;
    let dm = light.one_minus_inv * (a * hy - hx * c) - receiver.one_minus_inv;
    let dab = -hx * b - two * a * (hy * tau + hx);
    let dg = two * (a * b + tau * dab) + two * tau * m + opt * dm;
    (g, dg)
}

/// The arc that both the light and S see, as a τ bracket (lo, hi).
#[inline(always)]
pub fn visible_bracket<T: Real>(
    h: (T, T),
    light: &BodyTerms<T>,
    receiver: &BodyTerms<T>,
) -> (T, T) {
    let (hx, hy) = h;
    let hi = select(light.tan_half_cap, hy / hx, hy.lt(light.tan_half_cap * hx));
    let ts = receiver.tan_half_cap;
    let lo = T::ZERO.max((hy - hx * ts) / (hx + hy * ts));
    (lo, hi)
}

/// The flat-mirror split of the angle, clamped to the bracket.
#[inline(always)]
pub fn initial_guess<T: Real>(
    h: (T, T),
    light: &BodyTerms<T>,
    receiver: &BodyTerms<T>,
    bracket: (T, T),
) -> T {
    let wl = light.one_minus_inv;
    let ws = receiver.one_minus_inv;
    clamp(wl * h.1 / (ws + wl * h.0), bracket.0, bracket.1)
}

/// Root τ of the residual for a lit receiver: bracketed Newton from
/// [`initial_guess`], at most [`Real::MAX_NEWTON_STEPS`] steps. Each lane
/// stops where it converges (it keeps its τ while the others go on), and
/// the loop ends when every lane has.
#[inline(always)]
pub fn solve_in_plane<T: Real>(h: (T, T), light: &BodyTerms<T>, receiver: &BodyTerms<T>) -> T {
    let bracket = visible_bracket(h, light, receiver);
    let (mut lo, mut hi) = bracket;
    let mut tau = initial_guess(h, light, receiver, bracket);
    let mut previous = T::ZERO;
    let mut done = T::Mask::splat(false);
    for _ in 0..T::MAX_NEWTON_STEPS {
        let r = reflection_residual(tau, h, light, receiver);
        done = done | r.0.eq(T::ZERO);
        if done.all() {
            break;
        }
        let above = r.0.gt(T::ZERO);
        lo = select(lo, tau, above);
        hi = select(tau, hi, above);
        let mut next = tau - r.0 / r.1;
        let newton = next.ge(lo) & next.le(hi);
        next = select(T::lit(0.5) * (lo + hi), next, newton);
        let step = select(next - tau, T::ZERO, done);
        tau = select(next, tau, done);
        let tolerance = T::NEWTON_TOLERANCE * tau;
        done = done
            | step.abs().le(tolerance)
            | (step.abs() * step * step).le(tolerance * previous * previous);
        if done.all() {
            break;
        }
        previous = select(T::ZERO, step, newton);
    }
    tau
}

/// N = cos φ u + sin φ v from τ = tan(φ/2), without trigonometry.
#[inline(always)]
pub fn normal_from_tau<T: Real>(frame: &PlaneFrame<T>, tau: T) -> V3<T> {
    let k2 = T::ONE / (T::ONE + tau * tau);
    frame.u * ((T::ONE - tau) * (T::ONE + tau) * k2) + frame.v * (T::lit(2.0) * tau * k2)
}

/// Status of a receiver without solving for N.
pub fn receiver_status_prepared<T: Real>(s: V3<T>, light: &PreparedLight<T>) -> T::Status {
    let receiver = body_terms(s);
    if receiver.inside.all() {
        return T::status(receiver.inside, receiver.inside);
    }
    let shadowed = is_shadowed(sigma_frame(s, light).h, &light.terms, &receiver);
    T::status(receiver.inside, shadowed)
}

/// [`receiver_status_prepared`] for a homogeneous light.
pub fn receiver_status<T: Real>(s: V3<T>, light: V4<T>) -> T::Status {
    receiver_status_prepared(s, &prepare_light(light))
}

/// Point of reflection on the unit sphere for a receiver at sphere-local
/// `s` and a prepared light: N, or why there is none.
///
/// The lanes that are not lit solve σ = 0 instead (h = (1, 0)), whose
/// bracket is the single point τ = 0, so that they end Newton at its first
/// step; their N is then NaN.
#[inline(always)]
pub fn reflection_point_prepared<T: Real>(s: V3<T>, light: &PreparedLight<T>) -> Reflection<T> {
    let nan = V3::splat(T::nan());
    let receiver = body_terms(s);
    if receiver.inside.all() {
        return Reflection {
            normal: nan,
            status: T::status(receiver.inside, receiver.inside),
        };
    }
    let sigma = sigma_frame(s, light);
    let shadowed = is_shadowed(sigma.h, &light.terms, &receiver);
    let status = T::status(receiver.inside, shadowed);
    let lit = !(receiver.inside | shadowed);
    if !lit.any() {
        return Reflection {
            normal: nan,
            status,
        };
    }
    let frame = plane_frame(&sigma, light);
    let (hx, hy) = frame.half_sigma;
    let h = (select(T::ONE, hx, lit), select(T::ZERO, hy, lit));
    let tau = solve_in_plane(h, &light.terms, &receiver);
    Reflection {
        normal: V3::select(nan, normal_from_tau(&frame, tau), lit),
        status,
    }
}

/// Point of reflection for a receiver at `s` and a homogeneous light, both
/// sphere-local.
pub fn reflection_point<T: Real>(s: V3<T>, light: V4<T>) -> Reflection<T> {
    reflection_point_prepared(s, &prepare_light(light))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::Status;

    /// What [`reflection_point_prepared`] relies on for the lanes that are
    /// not lit: with h = (1, 0) the bracket is τ = 0 alone and Newton ends
    /// at its first step with τ = 0, whatever the receiver's terms (even
    /// NaN ones, as at the centre).
    #[test]
    fn sigma_zero_ends_newton_at_tau_zero_whatever_the_terms() {
        let light = light_terms(V4::new(0.0f64, 0.0, 3.0, 1.0));
        for s in [V3::ZERO, V3::new(0.5, 0.0, 0.0), V3::new(0.0, -7.0, 1.0)] {
            let receiver = body_terms(s);
            assert_eq!(solve_in_plane((1.0, 0.0), &light, &receiver), 0.0, "{s:?}");
        }
        let nan = body_terms_from_inv(f64::NAN, f64::NAN, false);
        assert_eq!(solve_in_plane((1.0, 0.0), &light, &nan), 0.0);
    }

    /// A light per lane, point and directional mixed, is prepared as each
    /// would be alone (the light's select in `light_terms`).
    #[test]
    fn lights_prepared_in_lanes_are_those_prepared_alone() {
        use crate::math::lanes::F64Lanes;
        let lights = [
            [0.0, 0.0, 3.0, 1.0],
            [1.0, 2.0, 0.5, 0.0],
            [0.3, 0.1, 1.000_000_1, 1.0],
            [5e7, 1.0, 0.0, 1.0],
        ];
        let lane = |c: usize| F64Lanes::<4>::from_fn(|i| lights[i][c]);
        let p = prepare_light(V4 {
            xyz: V3::new(lane(0), lane(1), lane(2)),
            w: lane(3),
        });
        for (i, l) in lights.iter().enumerate() {
            let one = prepare_light(V4::new(l[0], l[1], l[2], l[3]));
            let t = &p.terms;
            let got = [
                p.dir.x,
                p.dir.y,
                p.dir.z,
                p.u.x,
                p.u.y,
                p.u.z,
                t.inv,
                t.one_minus_inv,
                t.tan_half_cap,
                t.one_minus_tan_half_cap,
            ]
            .map(|x| x.0[i].to_bits());
            let o = &one.terms;
            let want = [
                one.dir.x,
                one.dir.y,
                one.dir.z,
                one.u.x,
                one.u.y,
                one.u.z,
                o.inv,
                o.one_minus_inv,
                o.tan_half_cap,
                o.one_minus_tan_half_cap,
            ]
            .map(f64::to_bits);
            assert_eq!(got, want, "light {i}");
            assert_eq!(t.inside.lane(i), o.inside);
        }
    }

    #[test]
    fn inside_takes_precedence_over_shadowed() {
        let light = prepare_light(V4::new(0.0f64, 0.0, 3.0, 1.0));
        assert_eq!(
            receiver_status_prepared(V3::new(0.0, 0.0, -0.5), &light),
            Status::Inside
        );
        assert_eq!(
            receiver_status_prepared(V3::new(0.0, 0.0, -2.0), &light),
            Status::Shadowed
        );
    }
}
