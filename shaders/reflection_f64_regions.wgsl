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
// f64 has ample precision for plain products of f32 inputs here, and WGSL
// has no bit casts of f64.

// A quiet NaN, for "no reflection".
fn nan_f32_f64() -> f64 {
    return f64(bitcast<f32>(0x7fc00000u));
}

fn cross_accurate_f64(a: vec3<f64>, b: vec3<f64>) -> vec3<f64> {
    return cross(a, b);
}

fn norm2_minus_one_f64(v: vec3<f64>) -> f64 {
    return dot(v, v) - 1.0;
}

// f64 squares cannot overflow or underflow for f32 inputs: no scaling.
fn pow2_scale_f64(v: vec3<f64>) -> vec2<f64> {
    return vec2<f64>(1.0, 1.0);
}
// #endregion exact-arithmetic
