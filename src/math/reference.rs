//! The CPU f64 reference: the kernel's method in f64 ([`crate::math::twin`]
//! evaluated in `f64`), with glam types, for one receiver or many. Every GPU
//! result in the crate is compared with it; the stress suite measures it in
//! turn against the double-double ground truth (`math::truth`, with the `eval` feature).
//!
//! Many receivers ([`reflection_points`], what `--backend cpu` runs) are
//! solved [`LANES`] at a time in [`F64Lanes`] on all cores. On x86-64 a CPU
//! with AVX2 and FMA runs a copy compiled for them (chosen at run time), in
//! which the exact squares' `mul_add` is one instruction rather than a call
//! to libm's `fma`; other CPUs run the portable copy. Every copy gives the
//! bits of [`reflection_point`] for each receiver: each lane does the same
//! f64 operations as the scalar twin, which `tests/lanes.rs` and this
//! module's tests check on both copies.
//!
//! ```
//! use alhazen::math::reference::reflection_point;
//! use alhazen::{LocalLight, Status};
//! use glam::{DVec3, DVec4};
//! let r = reflection_point(DVec3::new(2.0, 0.0, 2.0), &LocalLight(DVec4::new(0.0, 0.0, 3.0, 1.0)));
//! assert_eq!(r.status, Status::Lit);
//! assert!((r.normal.length() - 1.0).abs() < 1e-15);
//! ```

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use crate::math::lanes::F64Lanes;
use crate::math::real::{V3, V4};
use crate::math::twin::{self, PreparedLight};
use crate::problem::{LocalLight, Status};

/// Receivers that the batch solves ([`reflection_points`],
/// [`reflection_points_serial`]) take at once, in [`F64Lanes`]: two AVX2
/// registers per value. With 4 lanes LLVM left part of the code scalar.
pub const LANES: usize = 8;

/// Lane groups per task of [`reflection_points`], at least.
const GROUPS_PER_TASK: usize = 256;

type Lanes = F64Lanes<LANES>;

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

/// [`reflection_point`] for many receivers, on all cores (rayon), in
/// [`LANES`] lanes at a time: the crate's fast CPU backend. Each result is
/// bit for bit that of [`reflection_point`].
///
/// ```
/// use alhazen::math::reference::{reflection_point, reflection_points};
/// use alhazen::LocalLight;
/// use glam::{DVec3, DVec4};
/// let light = LocalLight(DVec4::new(0.0, 0.0, 3.0, 1.0));
/// let receivers: Vec<DVec3> = (0..9).map(|i| DVec3::new(i as f64 - 4.0, 0.0, 2.0)).collect();
/// let batch = reflection_points(&receivers, &light);
/// for (s, r) in receivers.iter().zip(&batch) {
///     let one = reflection_point(*s, &light);
///     assert_eq!(r.status, one.status);
///     assert_eq!(r.normal.to_array().map(f64::to_bits), one.normal.to_array().map(f64::to_bits));
/// }
/// ```
pub fn reflection_points(receivers: &[DVec3], light: &LocalLight) -> Vec<Reflection> {
    let light = prepared(light).splat::<Lanes>();
    let groups = receivers
        .par_chunks(LANES)
        .with_min_len(GROUPS_PER_TASK)
        .map(|group| solve_group(group, &light))
        .collect();
    ungrouped(groups, receivers.len())
}

/// [`reflection_points`] on the calling thread only.
pub fn reflection_points_serial(receivers: &[DVec3], light: &LocalLight) -> Vec<Reflection> {
    let light = prepared(light).splat::<Lanes>();
    let groups = receivers
        .chunks(LANES)
        .map(|group| solve_group(group, &light))
        .collect();
    ungrouped(groups, receivers.len())
}

/// [`reflection_points`] written into the caller's slices, for receivers
/// given one at a time by `receiver` (index 0 to `normals.len()`): no
/// vector of receivers or of results is made. Each normal is stored as
/// `[x, y, z]` and each status as its code ([`Status::code`]); the bits are
/// those of [`reflection_point`], as in [`reflection_points`].
///
/// ```
/// use alhazen::math::reference::{reflection_point, reflection_points_into};
/// use alhazen::LocalLight;
/// use glam::{DVec3, DVec4};
/// let light = LocalLight(DVec4::new(0.0, 0.0, 3.0, 1.0));
/// let rows = [[2.0f32, 0.0, 2.0], [0.0, 0.0, -4.0]];
/// let (mut normals, mut status) = ([[0.0; 3]; 2], [9; 2]);
/// reflection_points_into(|i| DVec3::from_array(rows[i].map(f64::from)), &light, &mut normals, &mut status);
/// assert_eq!(status, [0, 1]);
/// assert_eq!(normals[0], reflection_point(DVec3::new(2.0, 0.0, 2.0), &light).normal.to_array());
/// ```
///
/// # Panics
///
/// If `normals` and `status` differ in length.
pub fn reflection_points_into(
    receiver: impl Fn(usize) -> DVec3 + Sync,
    light: &LocalLight,
    normals: &mut [[f64; 3]],
    status: &mut [u8],
) {
    assert_eq!(normals.len(), status.len(), "one status per normal");
    let light = prepared(light).splat::<Lanes>();
    normals
        .par_chunks_mut(LANES)
        .zip(status.par_chunks_mut(LANES))
        .enumerate()
        .with_min_len(GROUPS_PER_TASK)
        .for_each(|(g, (normals, status))| {
            let first = g * LANES;
            let len = normals.len();
            let group = solve_group_of(&|i| receiver(first + i), len, &light);
            for ((n, s), r) in normals.iter_mut().zip(status.iter_mut()).zip(&group) {
                *n = r.normal.to_array();
                *s = r.status.code();
            }
        });
}

/// The results of `n` receivers from their groups, in place: the spare
/// lanes of the last group dropped.
fn ungrouped(groups: Vec<[Reflection; LANES]>, n: usize) -> Vec<Reflection> {
    let mut out = groups.into_flattened();
    out.truncate(n);
    out
}

/// Solves a group of at most [`LANES`] receivers, with the vector
/// instructions that this CPU has; a short group repeats its last receiver
/// in the spare lanes.
fn solve_group(group: &[DVec3], light: &PreparedLight<Lanes>) -> [Reflection; LANES] {
    solve_group_of(&|i| group[i], group.len(), light)
}

/// [`solve_group`] of the `len` receivers `receiver(0..len)`.
fn solve_group_of(
    receiver: &dyn Fn(usize) -> DVec3,
    len: usize,
    light: &PreparedLight<Lanes>,
) -> [Reflection; LANES] {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
        // SAFETY: this CPU has both features that the function is compiled for.
        return unsafe { solve_group_avx2_fma(receiver, len, light) };
    }
    solve_lanes(receiver, len, light)
}

/// [`solve_lanes`] compiled for AVX2 with fused multiply-adds: 4 lanes of
/// f64 to a register, and `mul_add` one instruction instead of a call.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn solve_group_avx2_fma(
    receiver: &dyn Fn(usize) -> DVec3,
    len: usize,
    light: &PreparedLight<Lanes>,
) -> [Reflection; LANES] {
    solve_lanes(receiver, len, light)
}

/// The twin on one group of `len` receivers, `receiver(0..len)`.
#[inline(always)]
fn solve_lanes(
    receiver: &dyn Fn(usize) -> DVec3,
    len: usize,
    light: &PreparedLight<Lanes>,
) -> [Reflection; LANES] {
    debug_assert!(len > 0 && len <= LANES);
    let group: [DVec3; LANES] = std::array::from_fn(|i| receiver(i.min(len - 1)));
    let lane = |i: usize| group[i];
    let s = V3::new(
        Lanes::from_fn(|i| lane(i).x),
        Lanes::from_fn(|i| lane(i).y),
        Lanes::from_fn(|i| lane(i).z),
    );
    let r = twin::reflection_point_prepared(s, light);
    std::array::from_fn(|i| Reflection {
        normal: DVec3::new(r.normal.x.0[i], r.normal.y.0[i], r.normal.z.0[i]),
        status: r.status[i],
    })
}

/// The light as the crate's f32 kernel receives it: rounded to f32, then
/// prepared on the host in f64 ([`prepared`]) and rounded to f32 again, so
/// that a light just above the surface costs no accuracy.
pub fn prepared_f32(light: &LocalLight) -> PreparedLight<f32> {
    prepared(&light.rounded_to_f32()).splat::<f32>()
}

/// [`prepared_f32`] as three `vec4<f32>` for a shader's uniform: `dir` and
/// `u` in xyz (w = 0), then the distance terms (1/d, 1 − 1/d, tan(α/2),
/// 1 − tan(α/2)). The WGSL module's `prepared_light(dir.xyz, u.xyz, terms)`
/// turns them back into a `PreparedLight`, the light as the crate's kernel
/// gets it (see `alhazen::shader::REFLECTION_INTERFACE`).
///
/// ```
/// use alhazen::LocalLight;
/// use glam::DVec4;
/// let [dir, u, terms] = alhazen::math::reference::prepared_light_uniform(&LocalLight(DVec4::new(0.0, 0.0, 3.0, 1.0)));
/// assert_eq!((dir, u), ([0.0, 0.0, 0.75, 0.0], [0.0, 0.0, 1.0, 0.0]));
/// assert_eq!(terms[0], 1.0 / 3.0);
/// ```
pub fn prepared_light_uniform(light: &LocalLight) -> [[f32; 4]; 3] {
    let p = prepared_f32(light);
    let t = p.terms;
    [
        [p.dir.x, p.dir.y, p.dir.z, 0.0],
        [p.u.x, p.u.y, p.u.z, 0.0],
        [
            t.inv,
            t.one_minus_inv,
            t.tan_half_cap,
            t.one_minus_tan_half_cap,
        ],
    ]
}

/// The f32 twin of the crate's kernel for one receiver: what the GPU
/// computes from the same f32 inputs, up to the few ulp of `inverseSqrt`
/// and fused multiply-adds (see [`crate::math::twin`]).
pub fn reflection_point_f32(s: Vec3, light: &LocalLight) -> (Vec3, Status) {
    let r = twin::reflection_point_prepared(V3::from(s), &prepared_f32(light));
    (r.normal.into(), r.status)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::rng::SplitMix64;

    fn bits(r: &Reflection) -> ([u64; 3], Status) {
        (r.normal.to_array().map(f64::to_bits), r.status)
    }

    /// Both compiled forms of the lanes, the portable one ([`solve_lanes`]
    /// as compiled for the crate's target) and the one this CPU runs
    /// ([`solve_group`], AVX2 where it has it), give the scalar twin's bits
    /// on groups that mix lit, shadowed and inside receivers, σ ≈ π, the
    /// surface and the centre, of every length.
    #[test]
    fn both_compiled_forms_of_the_lanes_give_the_scalar_twins_bits() {
        let mut rng = SplitMix64(3);
        let mut statuses = [0; 3];
        for i in 0..400 {
            let l = rng.direction() * rng.log_range(1.001, 1e6);
            let light = LocalLight((l, (i % 2) as f64).into());
            let lanes = prepared(&light).splat::<Lanes>();
            let group: Vec<DVec3> = (0..1 + i % LANES)
                .map(|k| match (i + k) % 5 {
                    0 => {
                        (l.any_orthonormal_vector() * 10f64.powi(-(k as i32) - 3) - l.normalize())
                            * 3.0
                    }
                    1 if k == 0 => DVec3::ZERO,
                    1 => rng.direction(),
                    _ => rng.direction() * rng.log_range(0.9, 1e3),
                })
                .collect();
            let portable = solve_lanes(&|k| group[k], group.len(), &lanes);
            let dispatched = solve_group(&group, &lanes);
            for (k, s) in group.iter().enumerate() {
                let one = reflection_point(*s, &light);
                statuses[one.status.code() as usize] += 1;
                assert_eq!(bits(&portable[k]), bits(&one), "portable, {s:?}");
                assert_eq!(bits(&dispatched[k]), bits(&one), "dispatched, {s:?}");
            }
        }
        assert!(statuses.iter().all(|&n| n > 50), "{statuses:?}");
    }
}
