// The regions of reflection.wgsl that its f64 version writes by hand; the
// rest of reflection_f64.wgsl is generated from reflection.wgsl (see
// src/shader/precision.rs). Each region must define, with the suffix _f64,
// every name of the f32 region that the rest of the file uses.

// #region precision
// Newton steps after the initial guess: f64 needs one or two more than f32
// from the same guess; 16 is the hard cap.
const MAX_NEWTON_STEPS_f64: i32 = 16;
// Relative step below which Newton has converged (about two f64 ulp).
const NEWTON_TOLERANCE_f64: f64 = 4.4e-16;
// #endregion precision

// #region exact-arithmetic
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
