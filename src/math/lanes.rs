//! Lanes of f64: the [`Real`] in which the twin ([`crate::math::twin`])
//! solves several receivers at once, as a GPU subgroup does. Every
//! operation is the f64 one, lane by lane, on a plain array, so that the
//! compiler can turn each into one vector instruction; a lane's result is
//! bit for bit the scalar twin's (see [`crate::math::twin`] on masks).
//!
//! ```
//! use alhazen::math::lanes::F64Lanes;
//! use alhazen::math::real::{Mask, Real, select};
//! let x = F64Lanes([1.0, -2.0, 3.0, -4.0]);
//! let positive = x.gt(F64Lanes::lit(0.0));
//! assert_eq!(select(-x, x, positive), F64Lanes([1.0, 2.0, 3.0, 4.0]));
//! assert!(positive.any() && !positive.all());
//! ```

use std::array;
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

use crate::math::real::{Mask, Real};
use crate::problem::Status;

/// `N` f64 lanes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct F64Lanes<const N: usize>(pub [f64; N]);

/// One truth value per lane: what comparing [`F64Lanes`] gives. A lane
/// is all ones or all zeros, as a vector comparison leaves it, so that a
/// select is a bitwise blend.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LaneMask<const N: usize>([u64; N]);

impl<const N: usize> LaneMask<N> {
    /// Lane `i` is `f(i)`.
    ///
    /// ```
    /// use alhazen::math::lanes::LaneMask;
    /// let odd = LaneMask::<4>::from_fn(|i| i % 2 == 1);
    /// assert!(!odd.lane(0) && odd.lane(1));
    /// ```
    #[inline(always)]
    pub fn from_fn(mut f: impl FnMut(usize) -> bool) -> LaneMask<N> {
        LaneMask(array::from_fn(|i| if f(i) { u64::MAX } else { 0 }))
    }

    /// Lane `i` (see [`LaneMask::from_fn`]).
    #[inline(always)]
    pub fn lane(self, i: usize) -> bool {
        self.0[i] != 0
    }
}

impl<const N: usize> F64Lanes<N> {
    /// Lane `i` is `f(i)`.
    ///
    /// ```
    /// use alhazen::math::lanes::F64Lanes;
    /// assert_eq!(F64Lanes::<3>::from_fn(|i| i as f64), F64Lanes([0.0, 1.0, 2.0]));
    /// ```
    #[inline(always)]
    pub fn from_fn(f: impl FnMut(usize) -> f64) -> F64Lanes<N> {
        F64Lanes(array::from_fn(f))
    }

    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> F64Lanes<N> {
        F64Lanes(self.0.map(f))
    }

    #[inline(always)]
    fn zip(self, o: F64Lanes<N>, f: impl Fn(f64, f64) -> f64) -> F64Lanes<N> {
        F64Lanes(array::from_fn(|i| f(self.0[i], o.0[i])))
    }

    #[inline(always)]
    fn compare(self, o: F64Lanes<N>, f: impl Fn(f64, f64) -> bool) -> LaneMask<N> {
        LaneMask::from_fn(|i| f(self.0[i], o.0[i]))
    }
}

macro_rules! lane_op {
    ($trait:ident, $method:ident, $op:tt) => {
        impl<const N: usize> $trait for F64Lanes<N> {
            type Output = F64Lanes<N>;
            #[inline(always)]
            fn $method(self, o: F64Lanes<N>) -> F64Lanes<N> {
                self.zip(o, |a, b| a $op b)
            }
        }
    };
}

lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

impl<const N: usize> Neg for F64Lanes<N> {
    type Output = F64Lanes<N>;
    #[inline(always)]
    fn neg(self) -> F64Lanes<N> {
        self.map(|a| -a)
    }
}

macro_rules! mask_op {
    ($trait:ident, $method:ident, $op:tt) => {
        impl<const N: usize> $trait for LaneMask<N> {
            type Output = LaneMask<N>;
            #[inline(always)]
            fn $method(self, o: LaneMask<N>) -> LaneMask<N> {
                LaneMask(array::from_fn(|i| self.0[i] $op o.0[i]))
            }
        }
    };
}

mask_op!(BitAnd, bitand, &);
mask_op!(BitOr, bitor, |);

impl<const N: usize> Not for LaneMask<N> {
    type Output = LaneMask<N>;
    #[inline(always)]
    fn not(self) -> LaneMask<N> {
        LaneMask(self.0.map(|b| !b))
    }
}

impl<const N: usize> Mask for LaneMask<N> {
    #[inline(always)]
    fn splat(b: bool) -> LaneMask<N> {
        LaneMask::from_fn(|_| b)
    }
    #[inline(always)]
    fn all(self) -> bool {
        self.0.iter().fold(u64::MAX, |a, &b| a & b) != 0
    }
    #[inline(always)]
    fn any(self) -> bool {
        self.0.iter().fold(0, |a, &b| a | b) != 0
    }
}

impl<const N: usize> Real for F64Lanes<N> {
    type Mask = LaneMask<N>;
    type Status = [Status; N];
    const ZERO: F64Lanes<N> = F64Lanes([0.0; N]);
    const ONE: F64Lanes<N> = F64Lanes([1.0; N]);
    const NEWTON_TOLERANCE: F64Lanes<N> = F64Lanes([f64::NEWTON_TOLERANCE; N]);
    const MAX_NEWTON_STEPS: usize = f64::MAX_NEWTON_STEPS;

    #[inline(always)]
    fn lit(x: f64) -> F64Lanes<N> {
        F64Lanes([x; N])
    }
    #[inline(always)]
    fn lt(self, o: F64Lanes<N>) -> LaneMask<N> {
        self.compare(o, |a, b| a < b)
    }
    #[inline(always)]
    fn le(self, o: F64Lanes<N>) -> LaneMask<N> {
        self.compare(o, |a, b| a <= b)
    }
    #[inline(always)]
    fn gt(self, o: F64Lanes<N>) -> LaneMask<N> {
        self.compare(o, |a, b| a > b)
    }
    #[inline(always)]
    fn ge(self, o: F64Lanes<N>) -> LaneMask<N> {
        self.compare(o, |a, b| a >= b)
    }
    #[inline(always)]
    fn eq(self, o: F64Lanes<N>) -> LaneMask<N> {
        self.compare(o, |a, b| a == b)
    }
    #[inline(always)]
    fn select(f: F64Lanes<N>, t: F64Lanes<N>, cond: LaneMask<N>) -> F64Lanes<N> {
        F64Lanes::from_fn(|i| {
            f64::from_bits((t.0[i].to_bits() & cond.0[i]) | (f.0[i].to_bits() & !cond.0[i]))
        })
    }
    #[inline(always)]
    fn status(inside: LaneMask<N>, shadowed: LaneMask<N>) -> [Status; N] {
        array::from_fn(|i| Status::of(inside.lane(i), shadowed.lane(i)))
    }
    #[inline(always)]
    fn sqrt(self) -> F64Lanes<N> {
        self.map(f64::sqrt)
    }
    #[inline(always)]
    fn abs(self) -> F64Lanes<N> {
        self.map(f64::abs)
    }
    #[inline(always)]
    fn max(self, o: F64Lanes<N>) -> F64Lanes<N> {
        self.zip(o, f64::max)
    }
    #[inline(always)]
    fn min(self, o: F64Lanes<N>) -> F64Lanes<N> {
        self.zip(o, f64::min)
    }
    #[inline(always)]
    fn mul_add(self, a: F64Lanes<N>, b: F64Lanes<N>) -> F64Lanes<N> {
        F64Lanes::from_fn(|i| self.0[i].mul_add(a.0[i], b.0[i]))
    }
    #[inline(always)]
    fn nan() -> F64Lanes<N> {
        F64Lanes([f64::NAN; N])
    }
    #[inline(always)]
    fn pow2_scale_of(m: F64Lanes<N>) -> (F64Lanes<N>, F64Lanes<N>) {
        let k = m.0.map(f64::pow2_scale_of);
        (F64Lanes::from_fn(|i| k[i].0), F64Lanes::from_fn(|i| k[i].1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::real::select;

    const X: F64Lanes<4> = F64Lanes([-0.0, 1e-310, f64::INFINITY, f64::NAN]);

    #[test]
    fn comparisons_are_those_of_f64_lane_by_lane_nan_included() {
        let zero = F64Lanes::lit(0.0);
        type Comparison = fn(f64, f64) -> bool;
        let cases: [(LaneMask<4>, Comparison); 5] = [
            (X.lt(zero), |a, b| a < b),
            (X.le(zero), |a, b| a <= b),
            (X.gt(zero), |a, b| a > b),
            (X.ge(zero), |a, b| a >= b),
            (X.eq(zero), |a, b| a == b),
        ];
        for (mask, f) in cases {
            for i in 0..4 {
                assert_eq!(mask.lane(i), f(X.0[i], 0.0), "lane {i}");
            }
        }
    }

    #[test]
    fn select_keeps_every_bit_of_the_chosen_lane() {
        let other = F64Lanes::lit(7.0);
        let cond = LaneMask::from_fn(|i| i % 2 == 1);
        let s = select(other, X, cond);
        for i in 0..4 {
            let want = if i % 2 == 1 { X.0[i] } else { 7.0 };
            assert_eq!(s.0[i].to_bits(), want.to_bits());
        }
    }

    #[test]
    fn masks_reduce_and_combine() {
        let some = LaneMask::<4>::from_fn(|i| i == 2);
        assert!(some.any() && !some.all());
        assert!(!LaneMask::<4>::splat(false).any());
        assert!(LaneMask::<4>::splat(true).all());
        assert_eq!(!some & LaneMask::splat(true), LaneMask::from_fn(|i| i != 2));
        assert_eq!(some | !some, LaneMask::splat(true));
    }

    #[test]
    fn builtins_and_scales_are_those_of_f64_lane_by_lane() {
        let a = F64Lanes([3.0, 1e-300, 2.5e300, 5e-324]);
        let b = F64Lanes([-2.0, 4.0, 1e-10, 1.0]);
        let (k, inv) = F64Lanes::pow2_scale_of(a);
        for i in 0..4 {
            let (x, y) = (a.0[i], b.0[i]);
            assert_eq!(k.0[i], f64::pow2_scale_of(x).0);
            assert_eq!(inv.0[i], f64::pow2_scale_of(x).1);
            assert_eq!(a.mul_add(b, a).0[i], x.mul_add(y, x));
            assert_eq!(a.sqrt().0[i], x.sqrt());
            assert_eq!(a.inverse_sqrt().0[i], 1.0 / x.sqrt());
            assert_eq!((a / b).0[i], x / y);
            assert_eq!(a.max(b).0[i], x.max(y));
            assert_eq!(a.min(b).0[i], x.min(y));
            assert_eq!((-b).abs().0[i], y.abs());
        }
    }

    #[test]
    fn status_gives_inside_precedence_in_each_lane() {
        let inside = LaneMask::<4>::from_fn(|i| i < 2);
        let shadowed = LaneMask::<4>::from_fn(|i| i % 2 == 0);
        assert_eq!(
            F64Lanes::<4>::status(inside, shadowed),
            [
                Status::Inside,
                Status::Inside,
                Status::Shadowed,
                Status::Lit
            ]
        );
    }
}
