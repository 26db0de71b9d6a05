// GENERATED from reflection.wgsl and reflection_f64_regions.wgsl by
// src/shader/precision.rs: do not edit. `cargo test --test shaders` checks
// that it is current; `ALHAZEN_REGENERATE=1 cargo test --test shaders`
// rewrites it.
//
// The f64 version of reflection.wgsl (see its header for the method): every
// name has the suffix _f64, so that it can be prepended to a shader next to
// the f32 file or on its own. Call reflection_point_f64(s, light) with
// sphere-local vec3<f64> s and a homogeneous vec4<f64> light.
// f64 in WGSL is a naga extension (WebGPU has none): it needs wgpu's
// Features::SHADER_F64.


const STATUS_LIT_f64: u32 = 0u;
const STATUS_SHADOWED_f64: u32 = 1u;
const STATUS_INSIDE_f64: u32 = 2u;

// #region precision (f64, written by hand)
// Newton steps after the initial guess: f64 needs one or two more than f32
// from the same guess; 16 is the hard cap.
const MAX_NEWTON_STEPS_f64: i32 = 16;
// Relative step below which Newton has converged (about two f64 ulp).
const NEWTON_TOLERANCE_f64: f64 = 4.4e-16;
// #endregion precision

// Result of `reflection_point_f64`.
struct Reflection_f64 {
    // Unit outward normal N at the reflection point (sphere-local = world
    // orientation). NaN unless status is STATUS_LIT_f64.
    normal: vec3<f64>,
    // STATUS_LIT_f64, STATUS_SHADOWED_f64 or STATUS_INSIDE_f64.
    status: u32,
}

// Distance terms of one body (light or receiver) at distance d from the centre.
struct BodyTerms_f64 {
    // 1/d; 0 for a light at infinity.
    inv: f64,
    // 1 - 1/d, accurate also when d is close to 1.
    one_minus_inv: f64,
    // tan(alpha/2) where cos(alpha) = 1/d: half the angular radius of the cap
    // of the sphere visible from the body.
    tan_half_cap: f64,
    // 1 - tan_half_cap, accurate also for distant bodies.
    one_minus_tan_half_cap: f64,
    // |v|^2 - 1 < 0: the body is inside the sphere.
    inside: bool,
}

// The plane of S and L with everything the 1-D solve needs.
struct PlaneFrame_f64 {
    // u: unit vector towards the light.
    u: vec3<f64>,
    // v: unit vector perpendicular to u, in the plane, towards S.
    v: vec3<f64>,
    // (cos(sigma/2), sin(sigma/2)), sigma = angle between S and L.
    half_sigma: vec2<f64>,
}

// #region exact-arithmetic (f64, written by hand)
// The f64 kernel takes f64 receivers (f64 end to end), so plain f64
// products are not exact here: the same algorithms as the CPU twin
// (src/math/twin.rs), with WGSL's fma in place of Rust's mul_add. Where a
// driver does not fuse fma, they degrade to plain f64 arithmetic. WGSL has
// no bit casts of f64, so there is no 12-bit split.

// A quiet NaN, for "no reflection".
fn nan_f32_f64() -> f64 {
    return f64(bitcast<f32>(0x7fc00000u));
}

// a*b - c*d by Kahan's algorithm: a few ulp of the result however much the
// two products cancel (when fma is fused).
fn difference_of_products_f64(a: f64, b: f64, c: f64, d: f64) -> f64 {
    let cd = c * d;
    let err = fma(-c, d, cd);
    let dop = fma(a, b, -cd);
    return dop + err;
}

fn cross_accurate_f64(a: vec3<f64>, b: vec3<f64>) -> vec3<f64> {
    return vec3<f64>(
        difference_of_products_f64(a.y, b.z, a.z, b.y),
        difference_of_products_f64(a.z, b.x, a.x, b.z),
        difference_of_products_f64(a.x, b.y, a.y, b.x),
    );
}

// |v|^2 - 1: exact squares (by fma) in a compensated sum, as the twin.
fn norm2_minus_one_f64(v: vec3<f64>) -> f64 {
    var sum: f64 = -1.0;
    var comp: f64 = 0.0;
    for (var k = 0; k < 3; k++) {
        let x = v[k];
        let p = x * x;
        let e = fma(x, x, -p);
        let s = sum + p;
        let bb = s - sum;
        let c = (sum - (s - bb)) + (p - bb);
        sum = s;
        comp = comp + (c + e);
    }
    return sum + comp;
}

// No scaling: f64 squares of receivers within 1e30 radii (the range check of
// every receiver) neither overflow nor underflow.
fn pow2_scale_f64(v: vec3<f64>) -> vec2<f64> {
    return vec2<f64>(1.0, 1.0);
}
// #endregion exact-arithmetic

// |v| without overflow or underflow, for any finite v.
fn length_scaled_f64(v: vec3<f64>) -> f64 {
    let k = pow2_scale_f64(v);
    return length(v * k.x) * k.y;
}

fn body_terms_from_inv_f64(inv: f64, one_minus_inv: f64, inside: bool) -> BodyTerms_f64 {
    // tan(alpha/2) = sqrt((1 - 1/d) / (1 + 1/d)); 1 - tan(alpha/2) from
    // (1 - t^2) / (1 + t) so that it stays accurate as d grows.
    let r = 1.0 / (1.0 + inv);
    let t = sqrt(max(one_minus_inv, 0.0) * r);
    let one_minus_t = 2.0 * inv * r / (1.0 + t);
    return BodyTerms_f64(inv, one_minus_inv, t, one_minus_t, inside);
}

// Distance terms of a point at v (a receiver, or a point light).
fn body_terms_f64(v: vec3<f64>) -> BodyTerms_f64 {
    let k = pow2_scale_f64(v);
    let vs = v * k.x;
    let vs2 = dot(vs, vs);
    // 1/|v| = k / |v k|, from one inverse square root.
    let inv_scaled = inverseSqrt(vs2);
    let inv = inv_scaled * k.x;
    if inv > 0.5 {
        // |v| < 2. Near the surface |v| - 1 cancels; take it from the
        // accurate |v|^2 - 1 instead.
        let d = vs2 * inv_scaled * k.y;
        let d2m1 = norm2_minus_one_f64(v);
        return body_terms_from_inv_f64(inv, d2m1 * inv / (d + 1.0), d2m1 <= 0.0);
    }
    return body_terms_from_inv_f64(inv, 1.0 - inv, false);
}

// Distance terms of a light given in homogeneous form: w = 1 for a point
// light at xyz, w = 0 for a directional light towards xyz.
fn light_terms_f64(light: vec4<f64>) -> BodyTerms_f64 {
    if light.w == 0.0 {
        return body_terms_from_inv_f64(0.0, 1.0, false);
    }
    return body_terms_f64(light.xyz);
}

// Everything that depends on the light alone, computed once rather than
// per receiver: by `prepare_light_f64`, or by the host (in f64) for the crate's
// kernel (src/gpu/kernel.rs, from `prepare_light_f64` of the f64 twin).
struct PreparedLight_f64 {
    // The light's xyz times a power of two, largest component in [0.5, 1).
    dir: vec3<f64>,
    // Unit vector towards the light.
    u: vec3<f64>,
    // Distance terms; 1/d = 0 for a directional light.
    terms: BodyTerms_f64,
}

// A homogeneous light (w = 1 point, w = 0 directional) prepared for
// `reflection_point_prepared_f64` and `receiver_status_prepared_f64`.
fn prepare_light_f64(light: vec4<f64>) -> PreparedLight_f64 {
    let dir = light.xyz * pow2_scale_f64(light.xyz).x;
    return PreparedLight_f64(dir, normalize(dir), light_terms_f64(light));
}

// A light prepared on the host, as the crate's kernel receives it: `dir`
// and `u` as above and the distance terms (1/d, 1 - 1/d, tan(alpha/2),
// 1 - tan(alpha/2)). For the f64 kernel the host prepares them in f64 and
// rounds them (`alhazen::math::reference::prepared_light_uniform`), which
// keeps the accuracy for a light just above the surface that
// `prepare_light_f64` in f64 loses.
fn prepared_light_f64(dir: vec3<f64>, u: vec3<f64>, terms: vec4<f64>) -> PreparedLight_f64 {
    return PreparedLight_f64(dir, u, BodyTerms_f64(terms.x, terms.y, terms.z, terms.w, false));
}

// The angle sigma between S and the light as h = |S'| |L'| (1 + cos(sigma),
// sin(sigma)) for the scaled S' and L': proportional to (cos(sigma/2),
// sin(sigma/2)), which is all the shadow test needs (it is homogeneous in
// h), with the plane's normal for `plane_frame_f64`. The mask-only and the full
// pipelines classify with this same h, so they agree bit for bit.
struct SigmaFrame_f64 {
    // S' x L', exact when S is nearly (anti)parallel to L.
    w: vec3<f64>,
    // |w|^2 (no final digit in a member's name: see the header).
    w_dot_w: f64,
    // Unnormalised half-angle vector; 0 only for sigma = pi exactly.
    h: vec2<f64>,
}

fn sigma_frame_f64(s: vec3<f64>, light: PreparedLight_f64) -> SigmaFrame_f64 {
    let ss = s * pow2_scale_f64(s).x;
    let ls = light.dir;
    let norms2 = dot(ss, ss) * dot(ls, ls);
    // The plane is set by S x L. Its naive f64 form tilts the plane by about
    // 1 ulp / sin(sigma); below sin(sigma) = 0.1 that could reach the 1e-6
    // rad accuracy floor, so there the exact cross product is used instead.
    var w = cross(ss, ls);
    var w2 = dot(w, w);
    if w2 < 0.01 * norms2 {
        w = cross_accurate_f64(ss, ls);
        w2 = dot(w, w);
    }
    let norms = sqrt(norms2);
    let c = dot(ss, ls);
    // norms + c cancels near sigma = pi; use sin^2 / (1 - cos) there.
    var hx = norms + c;
    if c < 0.0 {
        hx = w2 / (norms - c);
    }
    return SigmaFrame_f64(w, w2, vec2<f64>(hx, sqrt(w2)));
}

// The plane of S and the light, with the half angle of sigma. When S is
// parallel to the light the plane is arbitrary and v is 0.
//
// v = u x w is re-orthogonalised against u and normalised by its own
// length, not by |w|: near sigma = 0 or pi, w is mostly rounding (and on a
// driver that folds `cross_accurate_f64` back into plain products, all of it),
// so it is not perpendicular to u, and u x w/|w| is then far from unit
// length. Scaled by a power of two first, so that |v|^2 cannot underflow.
fn plane_frame_f64(sigma: SigmaFrame_f64, light: PreparedLight_f64) -> PlaneFrame_f64 {
    var v = cross(light.u, sigma.w);
    v = v - dot(v, light.u) * light.u;
    let vs = v * pow2_scale_f64(v).x;
    let v2 = dot(vs, vs);
    v = vec3<f64>(0.0);
    if v2 > 0.0 {
        v = vs * inverseSqrt(v2);
    }
    let h2 = dot(sigma.h, sigma.h);
    // h is 0 only for S exactly behind the light: sigma = pi.
    var half_sigma = vec2<f64>(0.0, 1.0);
    if h2 > 0.0 {
        half_sigma = sigma.h * inverseSqrt(h2);
    }
    return PlaneFrame_f64(light.u, v, half_sigma);
}

// True when S sees no point of the sphere that the light also sees: the
// shadow cone of Eberly's figure 1.1. In half angles: sigma >= alpha_l +
// alpha_s, i.e. tan(sigma/2) (1 - t_l t_s) >= t_l + t_s. `h` is any
// positive multiple of (cos(sigma/2), sin(sigma/2)).
fn is_shadowed_f64(h: vec2<f64>, light: BodyTerms_f64, receiver: BodyTerms_f64) -> bool {
    let one_minus_tt = light.one_minus_tan_half_cap
        + light.tan_half_cap * receiver.one_minus_tan_half_cap;
    let tan_sum = light.tan_half_cap + receiver.tan_half_cap;
    return h.y * one_minus_tt >= h.x * tan_sum;
}

// g(tau) (1 + tau^2) / (2 cos^2(phi/2)) and its derivative in tau =
// tan(phi/2): the reflection law with the same roots and sign as g (see the
// header), free of divisions, every term a product of accurate factors.
fn reflection_residual_f64(tau: f64, h: vec2<f64>, light: BodyTerms_f64, receiver: BodyTerms_f64) -> vec2<f64> {
    let a = h.y - h.x * tau;                          // sin((sigma-phi)/2) / cos(phi/2)
    let b = h.y * (1.0 - tau * tau) - 2.0 * h.x * tau; // sin(sigma/2-phi) / cos^2(phi/2)
    let c = h.x + h.y * tau;                          // cos((sigma-phi)/2) / cos(phi/2)
    let opt = 1.0 + tau * tau;
    let m = light.one_minus_inv * a * c - receiver.one_minus_inv * tau;
    let g = 2.0 * tau * a * b + opt * m;
    let dm = light.one_minus_inv * (a * h.y - h.x * c) - receiver.one_minus_inv;
    let dab = -h.x * b - 2.0 * a * (h.y * tau + h.x);
    let dg = 2.0 * (a * b + tau * dab) + 2.0 * tau * m + opt * dm;
    return vec2<f64>(g, dg);
}

// The arc of the plane that both the light and S see, as a tau bracket:
// upper end min(sigma, alpha_l), lower end max(0, sigma - alpha_s).
fn visible_bracket_f64(h: vec2<f64>, light: BodyTerms_f64, receiver: BodyTerms_f64) -> vec2<f64> {
    var hi = light.tan_half_cap;
    if h.y < light.tan_half_cap * h.x {
        hi = h.y / h.x;
    }
    let ts = receiver.tan_half_cap;
    let lo = max(0.0, (h.y - h.x * ts) / (h.x + h.y * ts));
    return vec2<f64>(lo, hi);
}

// Initial guess: phi = w sigma with the flat-mirror split of the angle,
// w = (1-p) / ((1-p) + (1-q)), interpolated along the chord of the
// half-angle circle (exact for w = 1/2, which is the root when |L| = |S|).
fn initial_guess_f64(h: vec2<f64>, light: BodyTerms_f64, receiver: BodyTerms_f64, bracket: vec2<f64>) -> f64 {
    let wl = light.one_minus_inv;
    let ws = receiver.one_minus_inv;
    return clamp(wl * h.y / (ws + wl * h.x), bracket.x, bracket.y);
}

// Root of the residual for a lit receiver, as tau = tan(phi/2).
// The root is bracketed by the arc that both the light and S can see.
fn solve_in_plane_f64(h: vec2<f64>, light: BodyTerms_f64, receiver: BodyTerms_f64) -> f64 {
    let bracket = visible_bracket_f64(h, light, receiver);
    var lo = bracket.x;
    var hi = bracket.y;
    var tau = initial_guess_f64(h, light, receiver, bracket);
    // The last Newton step; 0 after a bisection, when it predicts nothing.
    var previous: f64 = 0.0;
    for (var i = 0; i < MAX_NEWTON_STEPS_f64; i++) {
        let r = reflection_residual_f64(tau, h, light, receiver);
        if r.x == 0.0 {
            break;
        }
        if r.x > 0.0 {
            lo = tau;
        } else {
            hi = tau;
        }
        var next = tau - r.x / r.y;
        let newton = next >= lo && next <= hi;
        if !newton {
            next = 0.5 * (lo + hi);
        }
        let step = next - tau;
        tau = next;
        // Done when the step is below an ulp, or when quadratic convergence
        // (error_next ~ step^3 / previous^2) predicts that the next one is.
        let tolerance = NEWTON_TOLERANCE_f64 * tau;
        if abs(step) <= tolerance || abs(step) * step * step <= tolerance * previous * previous {
            break;
        }
        previous = select(0.0, step, newton);
    }
    return tau;
}

// N = cos(phi) u + sin(phi) v from tau = tan(phi/2), without trigonometry.
fn normal_from_tau_f64(frame: PlaneFrame_f64, tau: f64) -> vec3<f64> {
    let k2 = 1.0 / (1.0 + tau * tau);
    return ((1.0 - tau) * (1.0 + tau) * k2) * frame.u + (2.0 * tau * k2) * frame.v;
}

// Status of a receiver without solving for N: what a mask-only pipeline runs.
fn receiver_status_prepared_f64(s: vec3<f64>, light: PreparedLight_f64) -> u32 {
    let receiver = body_terms_f64(s);
    if receiver.inside {
        return STATUS_INSIDE_f64;
    }
    if is_shadowed_f64(sigma_frame_f64(s, light).h, light.terms, receiver) {
        return STATUS_SHADOWED_f64;
    }
    return STATUS_LIT_f64;
}

// `receiver_status_prepared_f64` for a homogeneous light.
fn receiver_status_f64(s: vec3<f64>, light: vec4<f64>) -> u32 {
    return receiver_status_prepared_f64(s, prepare_light_f64(light));
}

// Point of reflection on the unit sphere for a receiver at `s` (sphere-
// local) and a prepared light: N, or why there is none.
fn reflection_point_prepared_f64(s: vec3<f64>, light: PreparedLight_f64) -> Reflection_f64 {
    let none = vec3<f64>(nan_f32_f64());
    let receiver = body_terms_f64(s);
    if receiver.inside {
        return Reflection_f64(none, STATUS_INSIDE_f64);
    }
    let sigma = sigma_frame_f64(s, light);
    if is_shadowed_f64(sigma.h, light.terms, receiver) {
        return Reflection_f64(none, STATUS_SHADOWED_f64);
    }
    let frame = plane_frame_f64(sigma, light);
    let tau = solve_in_plane_f64(frame.half_sigma, light.terms, receiver);
    return Reflection_f64(normal_from_tau_f64(frame, tau), STATUS_LIT_f64);
}

// Point of reflection on the unit sphere for a receiver at `s` and a light
// in homogeneous form (w = 1: point light at xyz; w = 0: directional light
// towards xyz). Both in sphere-local coordinates. When many receivers share
// a light, `prepare_light_f64` once and call `reflection_point_prepared_f64`.
fn reflection_point_f64(s: vec3<f64>, light: vec4<f64>) -> Reflection_f64 {
    return reflection_point_prepared_f64(s, prepare_light_f64(light));
}
