//! The baseline a Rust user would write instead: per receiver, Eberly's
//! quartic as printed (unscaled coefficients in a = S·S, b = S·L, c = L·L)
//! solved with the `roots` crate's quartic solver in f64, on all cores.
//!
//! It is here to be measured against, in speed and accuracy, by the report.
//! It follows the note directly: N = xS + yL from the root with x > 0,
//! y > 0, checked for visibility from both S and L, and N = L/|L| when S ∥ L.

use glam::DVec3;
use rayon::prelude::*;

use crate::math::reference::Reflection;
use crate::problem::{LocalLight, Status};

/// One receiver with Eberly's unscaled quartic and `roots::find_roots_quartic`.
pub fn roots_baseline_point(s: DVec3, light: &LocalLight) -> Reflection {
    let none = |status| Reflection {
        normal: DVec3::NAN,
        status,
    };
    if s.length_squared() <= 1.0 {
        return none(Status::Inside);
    }
    let l = light.xyz();
    let (a, b, c) = (s.dot(s), s.dot(l), l.dot(l));
    let visible = |n: DVec3| (s - n).dot(n) > 0.0 && (l - n).dot(n) > 0.0;
    let ac_b2 = a * c - b * b;
    if ac_b2 <= 0.0 {
        let n = l.normalize();
        return if b > 0.0 && visible(n) {
            Reflection {
                normal: n,
                status: Status::Lit,
            }
        } else {
            none(Status::Shadowed)
        };
    }
    let roots = roots::find_roots_quartic(
        4.0 * c * ac_b2,
        -4.0 * ac_b2,
        a + 2.0 * b + c - 4.0 * a * c,
        2.0 * (a - b),
        a - 1.0,
    );
    for &y in roots.as_ref() {
        let x = (-2.0 * c * y * y + y + 1.0) / (2.0 * b * y + 1.0);
        if x > 0.0 && y > 0.0 {
            let n = (x * s + y * l).normalize();
            if visible(n) {
                return Reflection {
                    normal: n,
                    status: Status::Lit,
                };
            }
        }
    }
    none(Status::Shadowed)
}

/// [`roots_baseline_point`] over many receivers on all cores (point lights only).
pub fn roots_baseline(receivers: &[DVec3], light: &LocalLight) -> Vec<Reflection> {
    receivers
        .par_iter()
        .map(|&s| roots_baseline_point(s, light))
        .collect()
}
