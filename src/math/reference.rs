//! The CPU f64 reference: the kernel's method in f64 ([`crate::math::twin`]
//! evaluated in `f64`), with glam types, for one receiver or many. Every GPU
//! result in the crate is compared with it; the stress suite measures it in
//! turn against the double-double ground truth ([`crate::math::truth`]).
//!
//! ```
//! use alhazen::reference::reflection_point;
//! use alhazen::{LocalLight, Status};
//! use glam::{DVec3, DVec4};
//! let r = reflection_point(DVec3::new(2.0, 0.0, 2.0), &LocalLight(DVec4::new(0.0, 0.0, 3.0, 1.0)));
//! assert_eq!(r.status, Status::Lit);
//! assert!((r.normal.length() - 1.0).abs() < 1e-15);
//! ```

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use crate::math::twin::{self, BodyTerms, PreparedLight, V3, V4};
use crate::problem::{LocalLight, Status};

/// Result of [`reflection_point`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reflection {
    /// Unit outward normal N (sphere-local = world orientation); NaN unless lit.
    pub normal: DVec3,
    /// What the receiver sees.
    pub status: Status,
}

impl Reflection {
    /// No reflection: NaN normal.
    pub fn none(status: Status) -> Reflection {
        Reflection {
            normal: DVec3::NAN,
            status,
        }
    }
}

/// The light as the twin takes it.
pub fn homogeneous(light: &LocalLight) -> V4<f64> {
    let l = light.0;
    V4::new(l.x, l.y, l.z, l.w)
}

/// The light prepared once for many receivers, in f64.
pub fn prepared(light: &LocalLight) -> PreparedLight<f64> {
    twin::prepare_light(homogeneous(light))
}

fn reflection_of(s: DVec3, light: &PreparedLight<f64>) -> Reflection {
    let r = twin::reflection_point_prepared(V3::from(s), light);
    Reflection {
        normal: r.normal.into(),
        status: r.status,
    }
}

/// Point of reflection on the unit sphere for a receiver at sphere-local `s`.
pub fn reflection_point(s: DVec3, light: &LocalLight) -> Reflection {
    reflection_of(s, &prepared(light))
}

/// Status of a receiver without solving for N.
pub fn receiver_status(s: DVec3, light: &LocalLight) -> Status {
    twin::receiver_status_prepared(V3::from(s), &prepared(light))
}

/// [`reflection_point`] for many receivers, on all cores (rayon).
pub fn reflection_points(receivers: &[DVec3], light: &LocalLight) -> Vec<Reflection> {
    let light = prepared(light);
    receivers
        .par_iter()
        .map(|&s| reflection_of(s, &light))
        .collect()
}

/// [`reflection_point`] for many receivers, on the calling thread only.
pub fn reflection_points_serial(receivers: &[DVec3], light: &LocalLight) -> Vec<Reflection> {
    let light = prepared(light);
    receivers
        .iter()
        .map(|&s| reflection_of(s, &light))
        .collect()
}

/// The light as the crate's f32 kernel receives it: rounded to f32, then
/// prepared on the host in f64 ([`prepared`]) and rounded to f32 again, so
/// that a light just above the surface costs no accuracy.
pub fn prepared_f32(light: &LocalLight) -> PreparedLight<f32> {
    let p = prepared(&light.rounded_to_f32());
    let v3 = |v: V3<f64>| V3::new(v.x as f32, v.y as f32, v.z as f32);
    let t = p.terms;
    PreparedLight {
        dir: v3(p.dir),
        u: v3(p.u),
        terms: BodyTerms {
            inv: t.inv as f32,
            one_minus_inv: t.one_minus_inv as f32,
            tan_half_cap: t.tan_half_cap as f32,
            one_minus_tan_half_cap: t.one_minus_tan_half_cap as f32,
            inside: false,
        },
    }
}

/// The f32 twin of the crate's kernel for one receiver: what the GPU
/// computes from the same f32 inputs, up to the few ulp of `inverseSqrt`
/// and fused multiply-adds (see [`crate::math::twin`]).
pub fn reflection_point_f32(s: Vec3, light: &LocalLight) -> (Vec3, Status) {
    let r = twin::reflection_point_prepared(V3::from(s), &prepared_f32(light));
    (r.normal.into(), r.status)
}
