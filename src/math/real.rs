//! The scalar and vector types the twin is written in: [`Real`] is `f32`
//! or `f64`, with the WGSL builtins the twin needs; [`V3`] and [`V4`] are
//! its `vec3` and `vec4`.

use std::fmt::Debug;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// The arithmetic the twin is written in: `f32` or `f64`.
pub trait Real:
    Copy
    + PartialOrd
    + Debug
    + Send
    + Sync
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// `NEWTON_TOLERANCE` of the WGSL of this precision: a relative step of
    /// about one ulp, below which Newton has converged.
    const NEWTON_TOLERANCE: Self;
    /// `MAX_NEWTON_STEPS` of the WGSL of this precision.
    const MAX_NEWTON_STEPS: usize;
    /// A WGSL literal in this precision (rounded as WGSL rounds an abstract
    /// float literal to f32 or f64).
    fn lit(x: f64) -> Self;
    /// Widened (or kept) to f64.
    fn to_f64(self) -> f64;
    /// WGSL `sqrt`.
    fn sqrt(self) -> Self;
    /// WGSL `inverseSqrt`.
    fn inverse_sqrt(self) -> Self {
        Self::ONE / self.sqrt()
    }
    /// WGSL `abs`.
    fn abs(self) -> Self;
    /// WGSL `max`.
    fn max(self, other: Self) -> Self;
    /// WGSL `min`.
    fn min(self, other: Self) -> Self;
    /// `self * a + b`, fused (one rounding).
    fn mul_add(self, a: Self, b: Self) -> Self;
    /// A quiet NaN: "no reflection".
    fn nan() -> Self;
    /// `(k, 1/k)` for the power of two k that brings `m` (> 0, the largest
    /// component's magnitude) into [0.5, 1), clamped so that both stay
    /// normal numbers: the WGSL `pow2_scale`, from the exponent bits.
    fn pow2_scale_of(m: Self) -> (Self, Self);
}

/// The methods that are the same builtin in both precisions.
macro_rules! real_builtins {
    ($t:ty) => {
        fn lit(x: f64) -> $t {
            x as $t
        }
        fn to_f64(self) -> f64 {
            self as f64
        }
        fn sqrt(self) -> $t {
            <$t>::sqrt(self)
        }
        fn abs(self) -> $t {
            <$t>::abs(self)
        }
        fn max(self, other: $t) -> $t {
            <$t>::max(self, other)
        }
        fn min(self, other: $t) -> $t {
            <$t>::min(self, other)
        }
        fn mul_add(self, a: $t, b: $t) -> $t {
            <$t>::mul_add(self, a, b)
        }
        fn nan() -> $t {
            <$t>::NAN
        }
    };
}

impl Real for f32 {
    const ZERO: f32 = 0.0;
    const ONE: f32 = 1.0;
    const NEWTON_TOLERANCE: f32 = 1.2e-7;
    const MAX_NEWTON_STEPS: usize = 8;
    real_builtins!(f32);
    fn pow2_scale_of(m: f32) -> (f32, f32) {
        // m in [2^(b-127), 2^(b-126)) for biased exponent b: k = 2^(126-b)
        // has biased exponent 253 - b and 1/k has b + 1.
        let b = ((m.to_bits() >> 23) & 0xff).clamp(1, 252);
        (
            f32::from_bits((253 - b) << 23),
            f32::from_bits((b + 1) << 23),
        )
    }
}

impl Real for f64 {
    const ZERO: f64 = 0.0;
    const ONE: f64 = 1.0;
    const NEWTON_TOLERANCE: f64 = 4.4e-16;
    const MAX_NEWTON_STEPS: usize = 16;
    real_builtins!(f64);
    fn pow2_scale_of(m: f64) -> (f64, f64) {
        // m in [2^(b-1023), 2^(b-1022)): k = 2^(1022-b) has biased exponent
        // 2045 - b and 1/k has b + 1.
        let b = ((m.to_bits() >> 52) & 0x7ff).clamp(1, 2044);
        (
            f64::from_bits((2045 - b) << 52),
            f64::from_bits((b + 1) << 52),
        )
    }
}

/// WGSL `clamp(x, lo, hi)`: `min(max(x, lo), hi)`.
pub fn clamp<T: Real>(x: T, lo: T, hi: T) -> T {
    x.max(lo).min(hi)
}

/// A `vec3` of the twin's precision.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct V3<T> {
    /// x.
    pub x: T,
    /// y.
    pub y: T,
    /// z.
    pub z: T,
}

impl<T: Real> V3<T> {
    /// The vector (x, y, z).
    pub const fn new(x: T, y: T, z: T) -> V3<T> {
        V3 { x, y, z }
    }

    /// The zero vector.
    pub const ZERO: V3<T> = V3::new(T::ZERO, T::ZERO, T::ZERO);

    /// Every component `v`.
    pub fn splat(v: T) -> V3<T> {
        V3::new(v, v, v)
    }

    /// WGSL `dot`, summed left to right.
    pub fn dot(self, o: V3<T>) -> T {
        self.x * o.x + self.y * o.y + self.z * o.z
    }

    /// WGSL `cross`.
    pub fn cross(self, o: V3<T>) -> V3<T> {
        V3::new(
            self.y * o.z - self.z * o.y,
            self.z * o.x - self.x * o.z,
            self.x * o.y - self.y * o.x,
        )
    }

    /// WGSL `normalize`, as v · (1 / length(v)): the f64 host preparation of
    /// the crate's kernel has always normalised this way (the WGSL spec
    /// writes v / length(v); the two differ by at most an ulp).
    pub fn normalize(self) -> V3<T> {
        self * (T::ONE / self.dot(self).sqrt())
    }
}

impl<T: Real> Add for V3<T> {
    type Output = V3<T>;
    fn add(self, o: V3<T>) -> V3<T> {
        V3::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}

impl<T: Real> Sub for V3<T> {
    type Output = V3<T>;
    fn sub(self, o: V3<T>) -> V3<T> {
        V3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}

impl<T: Real> Mul<T> for V3<T> {
    type Output = V3<T>;
    fn mul(self, k: T) -> V3<T> {
        V3::new(self.x * k, self.y * k, self.z * k)
    }
}

impl From<glam::DVec3> for V3<f64> {
    fn from(v: glam::DVec3) -> V3<f64> {
        V3::new(v.x, v.y, v.z)
    }
}

impl From<V3<f64>> for glam::DVec3 {
    fn from(v: V3<f64>) -> glam::DVec3 {
        glam::DVec3::new(v.x, v.y, v.z)
    }
}

impl From<glam::Vec3> for V3<f32> {
    fn from(v: glam::Vec3) -> V3<f32> {
        V3::new(v.x, v.y, v.z)
    }
}

impl From<V3<f32>> for glam::Vec3 {
    fn from(v: V3<f32>) -> glam::Vec3 {
        glam::Vec3::new(v.x, v.y, v.z)
    }
}

/// A homogeneous light, `vec4`: w = 1 for a point light at xyz, w = 0 for a
/// directional light towards xyz.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct V4<T> {
    /// Position or direction.
    pub xyz: V3<T>,
    /// 1 or 0.
    pub w: T,
}

impl<T: Real> V4<T> {
    /// The light (x, y, z, w).
    pub const fn new(x: T, y: T, z: T, w: T) -> V4<T> {
        V4 {
            xyz: V3::new(x, y, z),
            w,
        }
    }
}
