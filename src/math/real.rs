//! The scalar and vector types the twin is written in: [`Real`] is `f32`,
//! `f64` or lanes of f64 ([`crate::math::lanes::F64Lanes`]), with the WGSL
//! builtins the twin needs; [`V3`] and [`V4`] are its `vec3` and `vec4`.
//!
//! The twin is written as a GPU runs a workgroup: a comparison gives a
//! [`Mask`] (one `bool` per lane; a plain `bool` for `f32` and `f64`), a
//! per-receiver choice is a [`select`] and a branch is taken only when it
//! is uniform ([`Mask::any`], [`Mask::all`]). So the same source runs one
//! receiver in `f32` or `f64` and several at once in [`F64Lanes`], where
//! the compiler can vectorise it.
//!
//! [`F64Lanes`]: crate::math::lanes::F64Lanes
//!
//! ```
//! use alhazen::math::real::{Real, select};
//! // WGSL `select(f, t, cond)`: t where cond holds, else f.
//! assert_eq!(select(1.0f64, 2.0, 3.0f64.gt(0.0)), 2.0);
//! ```

use std::fmt::Debug;
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

use crate::problem::Status;

/// The result of comparing [`Real`]s: a `bool` for one receiver, one per
/// lane for several.
///
/// ```
/// use alhazen::math::real::Mask;
/// assert!(<bool as Mask>::splat(true).all());
/// assert!(!false.any());
/// ```
pub trait Mask:
    Copy
    + Debug
    + PartialEq
    + Send
    + Sync
    + 'static
    + BitAnd<Output = Self>
    + BitOr<Output = Self>
    + Not<Output = Self>
{
    /// `b` in every lane.
    fn splat(b: bool) -> Self;
    /// True in every lane: the branch it guards is uniform.
    fn all(self) -> bool;
    /// True in some lane.
    fn any(self) -> bool;
}

impl Mask for bool {
    fn splat(b: bool) -> bool {
        b
    }
    fn all(self) -> bool {
        self
    }
    fn any(self) -> bool {
        self
    }
}

/// The arithmetic the twin is written in: `f32`, `f64` or lanes of `f64`.
pub trait Real:
    Copy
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
    /// What a comparison gives.
    type Mask: Mask;
    /// A receiver's [`Status`], or one per lane.
    type Status: Copy + Debug + PartialEq + Send + Sync;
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
    /// float literal to f32 or f64), in every lane.
    fn lit(x: f64) -> Self;
    /// `self < o`, per lane.
    fn lt(self, o: Self) -> Self::Mask;
    /// `self <= o`, per lane.
    fn le(self, o: Self) -> Self::Mask;
    /// `self > o`, per lane.
    fn gt(self, o: Self) -> Self::Mask;
    /// `self >= o`, per lane.
    fn ge(self, o: Self) -> Self::Mask;
    /// `self == o`, per lane.
    fn eq(self, o: Self) -> Self::Mask;
    /// WGSL `select(f, t, cond)`, per lane.
    fn select(f: Self, t: Self, cond: Self::Mask) -> Self;
    /// The status of each lane: inside where `inside`, else shadowed where
    /// `shadowed`, else lit.
    fn status(inside: Self::Mask, shadowed: Self::Mask) -> Self::Status;
    /// WGSL `sqrt`.
    fn sqrt(self) -> Self;
    /// WGSL `inverseSqrt`.
    #[inline(always)]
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
        #[inline(always)]
        fn lit(x: f64) -> $t {
            x as $t
        }
        #[inline(always)]
        fn lt(self, o: $t) -> bool {
            self < o
        }
        #[inline(always)]
        fn le(self, o: $t) -> bool {
            self <= o
        }
        #[inline(always)]
        fn gt(self, o: $t) -> bool {
            self > o
        }
        #[inline(always)]
        fn ge(self, o: $t) -> bool {
            self >= o
        }
        #[inline(always)]
        fn eq(self, o: $t) -> bool {
            self == o
        }
        #[inline(always)]
        fn select(f: $t, t: $t, cond: bool) -> $t {
            if cond { t } else { f }
        }
        #[inline(always)]
        fn status(inside: bool, shadowed: bool) -> Status {
            Status::of(inside, shadowed)
        }
        #[inline(always)]
        fn sqrt(self) -> $t {
            <$t>::sqrt(self)
        }
        #[inline(always)]
        fn abs(self) -> $t {
            <$t>::abs(self)
        }
        #[inline(always)]
        fn max(self, other: $t) -> $t {
            <$t>::max(self, other)
        }
        #[inline(always)]
        fn min(self, other: $t) -> $t {
            <$t>::min(self, other)
        }
        #[inline(always)]
        fn mul_add(self, a: $t, b: $t) -> $t {
            <$t>::mul_add(self, a, b)
        }
        #[inline(always)]
        fn nan() -> $t {
            <$t>::NAN
        }
    };
}

impl Real for f32 {
    type Mask = bool;
    type Status = Status;
    const ZERO: f32 = 0.0;
    const ONE: f32 = 1.0;
    const NEWTON_TOLERANCE: f32 = 1.2e-7;
    const MAX_NEWTON_STEPS: usize = 8;
    real_builtins!(f32);
    #[inline(always)]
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
    type Mask = bool;
    type Status = Status;
    const ZERO: f64 = 0.0;
    const ONE: f64 = 1.0;
    const NEWTON_TOLERANCE: f64 = 4.4e-16;
    const MAX_NEWTON_STEPS: usize = 16;
    real_builtins!(f64);
    #[inline(always)]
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
#[inline(always)]
pub fn clamp<T: Real>(x: T, lo: T, hi: T) -> T {
    x.max(lo).min(hi)
}

/// WGSL `select(f, t, cond)`: `t` in the lanes where `cond` holds, else `f`.
#[inline(always)]
pub fn select<T: Real>(f: T, t: T, cond: T::Mask) -> T {
    T::select(f, t, cond)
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
    #[inline(always)]
    pub const fn new(x: T, y: T, z: T) -> V3<T> {
        V3 { x, y, z }
    }

    /// The zero vector.
    pub const ZERO: V3<T> = V3::new(T::ZERO, T::ZERO, T::ZERO);

    /// Every component `v`.
    #[inline(always)]
    pub fn splat(v: T) -> V3<T> {
        V3::new(v, v, v)
    }

    /// WGSL `dot`, summed left to right.
    #[inline(always)]
    pub fn dot(self, o: V3<T>) -> T {
        self.x * o.x + self.y * o.y + self.z * o.z
    }

    /// WGSL `select(f, t, cond)` of each component.
    #[inline(always)]
    pub fn select(f: V3<T>, t: V3<T>, cond: T::Mask) -> V3<T> {
        V3::new(
            select(f.x, t.x, cond),
            select(f.y, t.y, cond),
            select(f.z, t.z, cond),
        )
    }

    /// WGSL `cross`.
    #[inline(always)]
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
    #[inline(always)]
    pub fn normalize(self) -> V3<T> {
        self * (T::ONE / self.dot(self).sqrt())
    }
}

impl<T: Real> Add for V3<T> {
    type Output = V3<T>;
    #[inline(always)]
    fn add(self, o: V3<T>) -> V3<T> {
        V3::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}

impl<T: Real> Sub for V3<T> {
    type Output = V3<T>;
    #[inline(always)]
    fn sub(self, o: V3<T>) -> V3<T> {
        V3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}

impl<T: Real> Mul<T> for V3<T> {
    type Output = V3<T>;
    #[inline(always)]
    fn mul(self, k: T) -> V3<T> {
        V3::new(self.x * k, self.y * k, self.z * k)
    }
}

impl From<glam::DVec3> for V3<f64> {
    #[inline(always)]
    fn from(v: glam::DVec3) -> V3<f64> {
        V3::new(v.x, v.y, v.z)
    }
}

impl From<V3<f64>> for glam::DVec3 {
    #[inline(always)]
    fn from(v: V3<f64>) -> glam::DVec3 {
        glam::DVec3::new(v.x, v.y, v.z)
    }
}

impl From<glam::Vec3> for V3<f32> {
    #[inline(always)]
    fn from(v: glam::Vec3) -> V3<f32> {
        V3::new(v.x, v.y, v.z)
    }
}

impl From<V3<f32>> for glam::Vec3 {
    #[inline(always)]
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
