// Point of reflection on the unit sphere: functions only, no bindings.
//
// This file is the single copy of the maths. The crate's entry shader
// (`kernel.wgsl`) is appended to it, and engines can prepend it to their own
// shaders: it is exported as `alhazen::shader::REFLECTION_WGSL`. Its f64
// version, `reflection_f64.wgsl`, is generated from it (src/shader/precision.rs).
// As a naga_oil module it is `alhazen::reflection`
// (`alhazen::shader::REFLECTION_MODULE_WGSL`: this text under
// `#define_import_path`).
//
// Interface (`alhazen::shader::REFLECTION_INTERFACE`): `reflection_point`,
// `reflection_point_prepared`, `prepare_light`, `prepared_light`,
// `receiver_status`, `receiver_status_prepared`, the structs `Reflection`
// and `PreparedLight`, and `STATUS_LIT`, `STATUS_SHADOWED`, `STATUS_INSIDE`.
// Everything else here is internal and may change. Struct members must not
// end in a digit: naga's WGSL writer would rename them, which naga_oil
// refuses in a module.
//
// CPU twins: `src/math/twin.rs` has a function of the same name and the same
// stages for every function here but `split_f32`, `two_sum` and `nan_f32`,
// with the same operations in the same order except in the exact-arithmetic
// region, where `difference_of_products`, `cross_accurate` and
// `norm2_minus_one` are exact by a fused multiply-add instead of 12-bit
// splits. Its header lists every pair. It is written once for f32, f64 and
// lanes of f64 (the fast CPU backend): where a function here branches per
// receiver, the twin computes both values and keeps one with `select`.
//
// Everything is in sphere-local coordinates: the sphere is the unit sphere at
// the origin. The host maps world coordinates with (X - C) / R in f64.
//
// Method. N lies in the plane of S and L. With u = L/|L| and v the unit
// vector in that plane perpendicular to u on the side of S, write
// N = cos(phi) u + sin(phi) v and S at angle sigma from u. Eberly's quartic is
// the reflection law sin(theta_out - theta_in) = 0 written in tau = tan(phi/2)
// and multiplied out. Here it is kept in factored form,
//
//   g(phi) = 4 sin(phi/2) sin((sigma-phi)/2) sin(sigma/2-phi)
//          + (1-p) sin(sigma-phi) - (1-q) sin(phi),      p = 1/|L|, q = 1/|S|,
//
// which has O(1) coefficients for any |L| and |S| (a directional light is
// p = 0), no difference of large terms, and a simple root even at grazing.
// Only +, -, *, /, sqrt, inverseSqrt and exact bit operations are used: the
// accuracy does not rest on transcendental builtins. Whether the compiler fuses
// multiply-adds does not matter: the products meant to be exact are made of
// 12-bit halves. Nor does the accuracy that `alhazen stress` measures
// (relative to each case's conditioning) rest on those exact products: WGSL
// cannot mark arithmetic exact, and lavapipe (Mesa 22.3) was seen to fold
// `two_sum` and the split products back into plain f32 arithmetic. The suite
// passes there. (An earlier revision also passed with plain products and
// every multiply-add fused by hand; that check is not automated.)

const STATUS_LIT: u32 = 0u;
const STATUS_SHADOWED: u32 = 1u;
const STATUS_INSIDE: u32 = 2u;

// #region precision
// Newton steps after the initial guess. The root is bracketed, so a step that
// would leave the bracket bisects instead; convergence to f32 precision takes
// 2-4 steps on the stress suite, 8 is the hard cap.
const MAX_NEWTON_STEPS: i32 = 8;
// Relative step below which Newton has converged (about one f32 ulp).
const NEWTON_TOLERANCE: f32 = 1.2e-7;
// #endregion precision

// Result of `reflection_point`.
struct Reflection {
    // Unit outward normal N at the reflection point (sphere-local = world
    // orientation). NaN unless status is STATUS_LIT.
    normal: vec3<f32>,
    // STATUS_LIT, STATUS_SHADOWED or STATUS_INSIDE.
    status: u32,
}

// Distance terms of one body (light or receiver) at distance d from the centre.
struct BodyTerms {
    // 1/d; 0 for a light at infinity.
    inv: f32,
    // 1 - 1/d, accurate also when d is close to 1.
    one_minus_inv: f32,
    // tan(alpha/2) where cos(alpha) = 1/d: half the angular radius of the cap
    // of the sphere visible from the body.
    tan_half_cap: f32,
    // 1 - tan_half_cap, accurate also for distant bodies.
    one_minus_tan_half_cap: f32,
    // |v|^2 - 1 < 0: the body is inside the sphere.
    inside: bool,
}

// The plane of S and L with everything the 1-D solve needs.
struct PlaneFrame {
    // u: unit vector towards the light.
    u: vec3<f32>,
    // v: unit vector perpendicular to u, in the plane, towards S.
    v: vec3<f32>,
    // (cos(sigma/2), sin(sigma/2)), sigma = angle between S and L.
    half_sigma: vec2<f32>,
}

// #region exact-arithmetic
// The f64 file replaces this region with the twin's fma algorithms (see
// src/shader/precision.rs); keep every bit trick inside it.

// A quiet NaN, for "no reflection". The bits go through a `var` so that
// the bitcast is not a const-expression: WGSL makes a NaN from constant
// evaluation a shader-creation error, and Tint (Chromium) enforces it.
fn nan_f32() -> f32 {
    var bits = 0x7fc00000u;
    return bitcast<f32>(bits);
}

// Exact split x = hi + lo with at most 12 significant bits in each half, so
// that products of halves are exact in f32 (fused or not).
fn split_f32(x: f32) -> vec2<f32> {
    let hi = bitcast<f32>(bitcast<u32>(x) & 0xfffff000u);
    return vec2<f32>(hi, x - hi);
}

// Error-free sum: s + e == a + b exactly, unless the compiler reassociates
// (see the header).
fn two_sum(a: f32, b: f32) -> vec2<f32> {
    let s = a + b;
    let bb = s - a;
    return vec2<f32>(s, (a - (s - bb)) + (b - bb));
}

// a*b - c*d with the products split into exact partial products, so that the
// result keeps its relative accuracy when the two products nearly cancel.
fn difference_of_products(a: f32, b: f32, c: f32, d: f32) -> f32 {
    let sa = split_f32(a);
    let sb = split_f32(b);
    let sc = split_f32(c);
    let sd = split_f32(d);
    let big = two_sum(sa.x * sb.x, -(sc.x * sd.x));
    let mid = (sa.x * sb.y + sa.y * sb.x) - (sc.x * sd.y + sc.y * sd.x);
    let small = sa.y * sb.y - sc.y * sd.y;
    return big.x + (big.y + (mid + small));
}

// a x b, each component by `difference_of_products`. The plane of S and L is
// set by this vector, which is tiny when S is nearly (anti)parallel to L.
fn cross_accurate(a: vec3<f32>, b: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(
        difference_of_products(a.y, b.z, a.z, b.y),
        difference_of_products(a.z, b.x, a.x, b.z),
        difference_of_products(a.x, b.y, a.y, b.x),
    );
}

// |v|^2 - 1 without the cancellation of forming |v|^2 first: every square is
// split into exact partial products and summed with a compensated sum.
fn norm2_minus_one(v: vec3<f32>) -> f32 {
    let x = split_f32(v.x);
    let y = split_f32(v.y);
    let z = split_f32(v.z);
    var acc = two_sum(x.x * x.x, -1.0);
    var t = two_sum(acc.x, y.x * y.x);
    acc = vec2<f32>(t.x, acc.y + t.y);
    t = two_sum(acc.x, z.x * z.x);
    acc = vec2<f32>(t.x, acc.y + t.y);
    let cross_terms = 2.0 * (x.x * x.y + y.x * y.y + z.x * z.y);
    let low_terms = x.y * x.y + y.y * y.y + z.y * z.y;
    return acc.x + (acc.y + (cross_terms + low_terms));
}

// Power of two k = 2^-e that brings the largest component of v into
// [0.5, 1), so that squares neither overflow nor underflow, and 1/k; the
// scaling is exact. Read off the exponent bits: frexp and ldexp are slow on
// some drivers.
fn pow2_scale(v: vec3<f32>) -> vec2<f32> {
    let m = max(abs(v.x), max(abs(v.y), abs(v.z)));
    // m in [2^(b-127), 2^(b-126)) for biased exponent b: k = 2^(126-b) has
    // biased exponent 253 - b and 1/k has b + 1. Clamped so that both stay
    // normal numbers.
    let b = clamp((bitcast<u32>(m) >> 23u) & 0xffu, 1u, 252u);
    return vec2<f32>(bitcast<f32>((253u - b) << 23u), bitcast<f32>((b + 1u) << 23u));
}

// #endregion exact-arithmetic

// |v| without overflow or underflow, for any finite v.
fn length_scaled(v: vec3<f32>) -> f32 {
    let k = pow2_scale(v);
    return length(v * k.x) * k.y;
}

fn body_terms_from_inv(inv: f32, one_minus_inv: f32, inside: bool) -> BodyTerms {
    // tan(alpha/2) = sqrt((1 - 1/d) / (1 + 1/d)); 1 - tan(alpha/2) from
    // (1 - t^2) / (1 + t) so that it stays accurate as d grows.
    let r = 1.0 / (1.0 + inv);
    let t = sqrt(max(one_minus_inv, 0.0) * r);
    let one_minus_t = 2.0 * inv * r / (1.0 + t);
    return BodyTerms(inv, one_minus_inv, t, one_minus_t, inside);
}

// Distance terms of a point at v (a receiver, or a point light).
fn body_terms(v: vec3<f32>) -> BodyTerms {
    let k = pow2_scale(v);
    let vs = v * k.x;
    let vs2 = dot(vs, vs);
    // 1/|v| = k / |v k|, from one inverse square root.
    let inv_scaled = inverseSqrt(vs2);
    let inv = inv_scaled * k.x;
    if inv > 0.5 {
        // |v| < 2. Near the surface |v| - 1 cancels; take it from the
        // accurate |v|^2 - 1 instead.
        let d = vs2 * inv_scaled * k.y;
        let d2m1 = norm2_minus_one(v);
        return body_terms_from_inv(inv, d2m1 * inv / (d + 1.0), d2m1 <= 0.0);
    }
    return body_terms_from_inv(inv, 1.0 - inv, false);
}

// Distance terms of a light given in homogeneous form: w = 1 for a point
// light at xyz, w = 0 for a directional light towards xyz.
fn light_terms(light: vec4<f32>) -> BodyTerms {
    if light.w == 0.0 {
        return body_terms_from_inv(0.0, 1.0, false);
    }
    return body_terms(light.xyz);
}

// Everything that depends on the light alone, computed once rather than
// per receiver: by `prepare_light`, or by the host (in f64) for the crate's
// kernel (src/gpu/kernel.rs, from `prepare_light` of the f64 twin).
struct PreparedLight {
    // The light's xyz times a power of two, largest component in [0.5, 1).
    dir: vec3<f32>,
    // Unit vector towards the light.
    u: vec3<f32>,
    // Distance terms; 1/d = 0 for a directional light.
    terms: BodyTerms,
}

// A homogeneous light (w = 1 point, w = 0 directional) prepared for
// `reflection_point_prepared` and `receiver_status_prepared`.
fn prepare_light(light: vec4<f32>) -> PreparedLight {
    let dir = light.xyz * pow2_scale(light.xyz).x;
    return PreparedLight(dir, normalize(dir), light_terms(light));
}

// A light prepared on the host, as the crate's kernel receives it: `dir`
// and `u` as above and the distance terms (1/d, 1 - 1/d, tan(alpha/2),
// 1 - tan(alpha/2)). For the f32 kernel the host prepares them in f64 and
// rounds them (`alhazen::math::reference::prepared_light_uniform`), which
// keeps the accuracy for a light just above the surface that
// `prepare_light` in f32 loses.
fn prepared_light(dir: vec3<f32>, u: vec3<f32>, terms: vec4<f32>) -> PreparedLight {
    return PreparedLight(dir, u, BodyTerms(terms.x, terms.y, terms.z, terms.w, false));
}

// The angle sigma between S and the light as h = |S'| |L'| (1 + cos(sigma),
// sin(sigma)) for the scaled S' and L': proportional to (cos(sigma/2),
// sin(sigma/2)), which is all the shadow test needs (it is homogeneous in
// h), with the plane's normal for `plane_frame`. The mask-only and the full
// pipelines classify with this same h, so they agree bit for bit.
struct SigmaFrame {
    // S' x L', exact when S is nearly (anti)parallel to L.
    w: vec3<f32>,
    // |w|^2 (no final digit in a member's name: see the header).
    w_dot_w: f32,
    // Unnormalised half-angle vector; 0 only for sigma = pi exactly.
    h: vec2<f32>,
}

fn sigma_frame(s: vec3<f32>, light: PreparedLight) -> SigmaFrame {
    let ss = s * pow2_scale(s).x;
    let ls = light.dir;
    let norms2 = dot(ss, ss) * dot(ls, ls);
    // The plane is set by S x L. Its naive f32 form tilts the plane by about
    // 1 ulp / sin(sigma); below sin(sigma) = 0.1 that could reach the 1e-6
    // rad accuracy floor, so there the exact cross product is used instead.
    var w = cross(ss, ls);
    var w2 = dot(w, w);
    if w2 < 0.01 * norms2 {
        w = cross_accurate(ss, ls);
        w2 = dot(w, w);
    }
    let norms = sqrt(norms2);
    let c = dot(ss, ls);
    // norms + c cancels near sigma = pi; use sin^2 / (1 - cos) there.
    var hx = norms + c;
    if c < 0.0 {
        hx = w2 / (norms - c);
    }
    return SigmaFrame(w, w2, vec2<f32>(hx, sqrt(w2)));
}

// The plane of S and the light, with the half angle of sigma. When S is
// parallel to the light the plane is arbitrary and v is 0.
//
// v = u x w is re-orthogonalised against u and normalised by its own
// length, not by |w|: near sigma = 0 or pi, w is mostly rounding (and on a
// driver that folds `cross_accurate` back into plain products, all of it),
// so it is not perpendicular to u, and u x w/|w| is then far from unit
// length. Scaled by a power of two first, so that |v|^2 cannot underflow.
fn plane_frame(sigma: SigmaFrame, light: PreparedLight) -> PlaneFrame {
    var v = cross(light.u, sigma.w);
    v = v - dot(v, light.u) * light.u;
    let vs = v * pow2_scale(v).x;
    let v2 = dot(vs, vs);
    v = vec3<f32>(0.0);
    if v2 > 0.0 {
        v = vs * inverseSqrt(v2);
    }
    let h2 = dot(sigma.h, sigma.h);
    // h is 0 only for S exactly behind the light: sigma = pi.
    var half_sigma = vec2<f32>(0.0, 1.0);
    if h2 > 0.0 {
        half_sigma = sigma.h * inverseSqrt(h2);
    }
    return PlaneFrame(light.u, v, half_sigma);
}

// True when S sees no point of the sphere that the light also sees: the
// shadow cone of Eberly's figure 1.1. In half angles: sigma >= alpha_l +
// alpha_s, i.e. tan(sigma/2) (1 - t_l t_s) >= t_l + t_s. `h` is any
// positive multiple of (cos(sigma/2), sin(sigma/2)).
fn is_shadowed(h: vec2<f32>, light: BodyTerms, receiver: BodyTerms) -> bool {
    let one_minus_tt = light.one_minus_tan_half_cap
        + light.tan_half_cap * receiver.one_minus_tan_half_cap;
    let tan_sum = light.tan_half_cap + receiver.tan_half_cap;
    return h.y * one_minus_tt >= h.x * tan_sum;
}

// g(tau) (1 + tau^2) / (2 cos^2(phi/2)) and its derivative in tau =
// tan(phi/2): the reflection law with the same roots and sign as g (see the
// header), free of divisions, every term a product of accurate factors.
fn reflection_residual(tau: f32, h: vec2<f32>, light: BodyTerms, receiver: BodyTerms) -> vec2<f32> {
    let a = h.y - h.x * tau;                          // sin((sigma-phi)/2) / cos(phi/2)
    let b = h.y * (1.0 - tau * tau) - 2.0 * h.x * tau; // sin(sigma/2-phi) / cos^2(phi/2)
    let c = h.x + h.y * tau;                          // cos((sigma-phi)/2) / cos(phi/2)
    let opt = 1.0 + tau * tau;
    let m = light.one_minus_inv * a * c - receiver.one_minus_inv * tau;
    let g = 2.0 * tau * a * b + opt * m;
    let dm = light.one_minus_inv * (a * h.y - h.x * c) - receiver.one_minus_inv;
    let dab = -h.x * b - 2.0 * a * (h.y * tau + h.x);
    let dg = 2.0 * (a * b + tau * dab) + 2.0 * tau * m + opt * dm;
    return vec2<f32>(g, dg);
}

// The arc of the plane that both the light and S see, as a tau bracket:
// upper end min(sigma, alpha_l), lower end max(0, sigma - alpha_s).
fn visible_bracket(h: vec2<f32>, light: BodyTerms, receiver: BodyTerms) -> vec2<f32> {
    var hi = light.tan_half_cap;
    if h.y < light.tan_half_cap * h.x {
        hi = h.y / h.x;
    }
    let ts = receiver.tan_half_cap;
    let lo = max(0.0, (h.y - h.x * ts) / (h.x + h.y * ts));
    return vec2<f32>(lo, hi);
}

// Initial guess: phi = w sigma with the flat-mirror split of the angle,
// w = (1-p) / ((1-p) + (1-q)), interpolated along the chord of the
// half-angle circle (exact for w = 1/2, which is the root when |L| = |S|).
fn initial_guess(h: vec2<f32>, light: BodyTerms, receiver: BodyTerms, bracket: vec2<f32>) -> f32 {
    let wl = light.one_minus_inv;
    let ws = receiver.one_minus_inv;
    return clamp(wl * h.y / (ws + wl * h.x), bracket.x, bracket.y);
}

// Root of the residual for a lit receiver, as tau = tan(phi/2).
// The root is bracketed by the arc that both the light and S can see.
fn solve_in_plane(h: vec2<f32>, light: BodyTerms, receiver: BodyTerms) -> f32 {
    let bracket = visible_bracket(h, light, receiver);
    var lo = bracket.x;
    var hi = bracket.y;
    var tau = initial_guess(h, light, receiver, bracket);
    // The last Newton step; 0 after a bisection, when it predicts nothing.
    var previous: f32 = 0.0;
    for (var i = 0; i < MAX_NEWTON_STEPS; i++) {
        let r = reflection_residual(tau, h, light, receiver);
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
        let tolerance = NEWTON_TOLERANCE * tau;
        if abs(step) <= tolerance || abs(step) * step * step <= tolerance * previous * previous {
            break;
        }
        previous = select(0.0, step, newton);
    }
    return tau;
}

// N = cos(phi) u + sin(phi) v from tau = tan(phi/2), without trigonometry.
fn normal_from_tau(frame: PlaneFrame, tau: f32) -> vec3<f32> {
    let k2 = 1.0 / (1.0 + tau * tau);
    return ((1.0 - tau) * (1.0 + tau) * k2) * frame.u + (2.0 * tau * k2) * frame.v;
}

// Status of a receiver without solving for N: what a mask-only pipeline runs.
fn receiver_status_prepared(s: vec3<f32>, light: PreparedLight) -> u32 {
    let receiver = body_terms(s);
    if receiver.inside {
        return STATUS_INSIDE;
    }
    if is_shadowed(sigma_frame(s, light).h, light.terms, receiver) {
        return STATUS_SHADOWED;
    }
    return STATUS_LIT;
}

// `receiver_status_prepared` for a homogeneous light.
fn receiver_status(s: vec3<f32>, light: vec4<f32>) -> u32 {
    return receiver_status_prepared(s, prepare_light(light));
}

// Point of reflection on the unit sphere for a receiver at `s` (sphere-
// local) and a prepared light: N, or why there is none.
fn reflection_point_prepared(s: vec3<f32>, light: PreparedLight) -> Reflection {
    let none = vec3<f32>(nan_f32());
    let receiver = body_terms(s);
    if receiver.inside {
        return Reflection(none, STATUS_INSIDE);
    }
    let sigma = sigma_frame(s, light);
    if is_shadowed(sigma.h, light.terms, receiver) {
        return Reflection(none, STATUS_SHADOWED);
    }
    let frame = plane_frame(sigma, light);
    let tau = solve_in_plane(frame.half_sigma, light.terms, receiver);
    return Reflection(normal_from_tau(frame, tau), STATUS_LIT);
}

// Point of reflection on the unit sphere for a receiver at `s` and a light
// in homogeneous form (w = 1: point light at xyz; w = 0: directional light
// towards xyz). Both in sphere-local coordinates. When many receivers share
// a light, `prepare_light` once and call `reflection_point_prepared`.
fn reflection_point(s: vec3<f32>, light: vec4<f32>) -> Reflection {
    return reflection_point_prepared(s, prepare_light(light));
}

// Entry point of the crate's compute kernel: one invocation per receiver.
//
// This file is appended to `reflection.wgsl` (the maths) and specialised by
// the host before it is compiled: lines between `//#if FEATURE` and
// `//#endif` (with an optional `//#else`) are kept only when the variant has
// that feature, so a pipeline contains exactly the bindings, receiver
// generator and outputs that its scene uses. See src/shader/assemble.rs; an
// unknown feature name is an error there.
//
// Features: receivers_points | receivers_plane | receivers_env (exactly one),
// out_normal, out_mask, out_point, out_path_length, out_incidence,
// out_irradiance (any subset), needs_solve and needs_world (set by the host
// from the outputs), and one solver: solver_robust (default), solver_fixed,
// solver_closed_form, solver_f64, or store_only (the timing floor: writes
// the same outputs, solves nothing), and precision_f64: f64 end to end
// (f64 receivers, light, grid and grid table in, f64 outputs; every receiver kind,
// the robust solve of reflection_f64.wgsl; needs SHADER_F64). The storage of
// the maps: textures (grids: the normal, irradiance and mask maps into 2-D
// storage textures, texel (col, row) = grid receiver (col, row); with
// textures_rgba16float the float maps are rgba16float, else rgba32float) and
// packed_normal (each normal in one u32: octahedral, 2 x 16-bit snorm).
//
// The bindings below are the one copy of the binding numbers: the host reads
// the bind-group layout of each variant from its naga module by these names
// (src/shader/bindings.rs).

// The scalar of receivers and outputs: f32, or f64 end to end.
alias real = f32;


// The dispatch's parameters, in the precision's layout: 160 bytes for the
// f32 kernels, 320 for f64 end to end. The host's twins are `UniformF32` and
// `UniformF64` in src/gpu/params.rs (same fields, same layout, sizes
// asserted there), written from `KernelParams`.
struct Params {
    // Light in sphere-local homogeneous form: w = 1 point, w = 0 directional.
    light: vec4<f32>,
    // The light prepared by the host in f64 (see `PreparedLight`): the
    // scaled direction, the unit direction, and the distance terms
    // (1/d, 1 - 1/d, tan(alpha/2), 1 - tan(alpha/2)).
    light_dir: vec4<f32>,
    light_u: vec4<f32>,
    light_terms: vec4<f32>,
    // Grid origin, sphere-local (plane: corner of the first cell; env: map centre).
    origin: vec4<f32>,
    // Plane: step between columns. Env: map x axis times its radius.
    axis_u: vec4<f32>,
    // Plane: step between rows. Env: map y axis times its radius.
    axis_v: vec4<f32>,
    // Env: map z (up) axis times its radius. Unused by the plane grid.
    axis_w: vec4<f32>,
    // World sphere centre (xyz) and radius (w), for world-space outputs.
    sphere: vec4<f32>,
    // Receivers in this dispatch.
    count: u32,
    // Grids: the grid row of this dispatch's first receiver (dispatches
    // cover whole rows). Points: unused.
    first: u32,
    // Grid columns.
    width: u32,
    // Light intensity (point) or beam irradiance (directional).
    intensity: f32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> grid_table: array<vec2<real>>;
@group(0) @binding(2) var<storage, read_write> out_normal: array<vec4<real>>;
@group(0) @binding(3) var<storage, read_write> out_mask: array<u32>;
@group(0) @binding(7) var<storage, read_write> out_irradiance: array<real>;

const WORKGROUP_SIZE: u32 = 64u;

// The light's homogeneous w, fixed per pipeline (an override, set by the
// host from the variant's light kind) rather than read from params, so that
// the compiler drops the other light's code.
override LIGHT_W: f32;

// The scalar helpers and grid parameters of each precision.
fn length_real(v: vec3<f32>) -> f32 {
    return length_scaled(v);
}
fn nan_real() -> f32 {
    return nan_f32();
}
fn grid_plane(col: u32, row: u32) -> vec3<f32> {
    let fc = f32(col) + 0.5;
    let fr = f32(row) + 0.5;
    return params.origin.xyz + fc * params.axis_u.xyz + fr * params.axis_v.xyz;
}
fn grid_origin() -> vec3<f32> {
    return params.origin.xyz;
}
fn grid_axes() -> mat3x3<f32> {
    return mat3x3<f32>(params.axis_u.xyz, params.axis_v.xyz, params.axis_w.xyz);
}


// Sphere-local position of receiver `i` of this dispatch, at grid column
// `col` and grid row `row` (grids only).
// Its f32 twin is `receiver_position` in src/grid.rs (same operations).
fn receiver_position(i: u32, col: u32, row: u32) -> vec3<real> {
    // Per-column (cos, sin) of longitude, then per-row (cos, sin) of latitude.
    let lon = grid_table[col];
    let lat = grid_table[params.width + row];
    let axes = grid_axes();
    let horizontal = lon.x * axes[0] + lon.y * axes[1];
    return grid_origin() + lat.x * horizontal + lat.y * axes[2];
}

@compute @workgroup_size(64)
fn main(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) li: u32,
) {
    // Grids: x runs along a row, y over rows, so no integer division is needed.
    let col = wg.x * WORKGROUP_SIZE + li;
    if col >= params.width {
        return;
    }
    let i = wg.y * params.width + col;
    let row = params.first + wg.y;
    let s = receiver_position(i, col, row);
    let light = vec4<f32>(params.light.xyz, LIGHT_W);
    let prepared = prepared_light(params.light_dir.xyz, params.light_u.xyz, params.light_terms);
    let light_u = params.light_u.xyz;
    let sphere_centre = params.sphere.xyz;
    let sphere_radius = params.sphere.w;
    let intensity = params.intensity;
    let r = reflection_point_prepared(s, prepared);
    let status = r.status;
    let n = r.normal;
    out_mask[i] = status;
    out_normal[i] = vec4<real>(n, 0.0);
    // Its f64 twin is `optics` in src/math/optics.rs.
    let nan = nan_real();
    let lit = status == STATUS_LIT;
    // Lengths in sphere-local units (radii).
    let to_receiver = s - n;
    let d2 = length_real(to_receiver);
    var d1: real;
    var cos_raw: real;
    if LIGHT_W == 0.0 {
        cos_raw = dot(n, light_u);
        // A light at infinity: the first leg runs from the wavefront that
        // touches the sphere (the plane normal to the beam through C + R u)
        // to P, 1 - cos(theta) radii, >= 0 and 0 at the sub-light point.
        d1 = 1.0 - clamp(cos_raw, 0.0, 1.0);
    } else {
        let to_light = light.xyz - n;
        d1 = length_real(to_light);
        cos_raw = dot(n, to_light) / d1;
    }
    // cos(theta) in [0, 1]: exactly 0 at grazing, and never the negative
    // value rounding can give a lit point within an ulp of grazing.
    let cos_incidence = clamp(cos_raw, 0.0, 1.0);
    // Coddington: 1/rho_t = 1/d1 + 2/cos, 1/rho_s = 1/d1 + 2 cos (radius 1);
    // E = E0 / ((1 + d2/rho_t) (1 + d2/rho_s)), E0 the irradiance arriving at
    // the sphere, normal to the ray. The tangential factor is multiplied by
    // cos so that nothing divides by cos: E = E0 cos / (cos (1 + d2/d1) +
    // 2 d2) / (1 + d2 (1/d1 + 2 cos)). Both denominators are > 0 for a lit
    // receiver (d2 > 0), so E >= 0 always, and E = 0 exactly at grazing
    // (cos = 0: the reflected beam is spread over an infinite angle).
    // Its f64 twin is `spreading` in src/math/optics.rs.
    var e0 = intensity;
    var inv_d1: real = 0.0;
    if LIGHT_W != 0.0 {
        inv_d1 = 1.0 / d1;
        e0 = intensity * inv_d1 * inv_d1 / (sphere_radius * sphere_radius);
    }
    let tangential = cos_incidence * (1.0 + d2 * inv_d1) + 2.0 * d2;
    let sagittal = 1.0 + d2 * (inv_d1 + 2.0 * cos_incidence);
    let e = select(0.0, e0 * cos_incidence / tangential / sagittal, lit);
    out_irradiance[i] = e;
}
