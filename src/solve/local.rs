//! Sphere-local solves: the reference at the kernel's own inputs, a list of
//! local receivers on any backend, and the world-to-local map with the f32
//! range check.

use glam::DVec3;

use crate::error::Result;
use crate::grid::Band;
use crate::math::reference::{self, Reflection};
#[cfg(feature = "render")]
use crate::problem::{BeyondF32, local_f32};
use crate::problem::{LocalLight, Sphere, Status};
use crate::shader::variant::Precision;
use crate::solve::types::{BandLight, BandSolver, Wanted};

/// The f64 reference at exactly the receivers and the light the kernel
/// solved (for [`Precision::F32`] both rounded to f32; for
/// [`Precision::F64`] the f64 receivers and light), so that a difference
/// from the kernel is the solver's alone: what the error map compares with.
pub fn reference_at_kernel_inputs(
    band: &Band,
    light: &LocalLight,
    precision: Precision,
) -> Vec<Reflection> {
    if precision == Precision::F64 {
        return reference::reflection_points(&band.positions_f64(), light);
    }
    let local: Vec<DVec3> = band.positions().iter().map(|p| p.as_dvec3()).collect();
    reference::reflection_points(&local, &light.rounded_to_f32())
}

/// Normals and statuses of sphere-local receivers for a sphere-local light
/// on any backend: what the stress suite, the report and the tests run.
pub fn solve_local(
    solver: &mut dyn BandSolver,
    local: &[DVec3],
    light: &LocalLight,
) -> Result<Vec<(DVec3, Status)>> {
    let band = Band::points(local.to_vec(), 0);
    let light = BandLight {
        light: *light,
        sphere: Sphere::UNIT,
        intensity: 1.0,
    };
    let wanted = Wanted {
        normal: true,
        ..Default::default()
    };
    let r = solver.solve_band(&band, &light, wanted)?;
    Ok(r.normal.into_iter().zip(r.status).collect())
}

/// World receivers in sphere-local f64, each checked for the f32 kernel's
/// range ([`local_f32`]); the error gives the first row out of range. Both
/// passes run on all cores. The maps' points receivers go through it (a
/// points solve checks each row as it packs it, in `solve::stream`).
#[cfg(feature = "render")]
pub(crate) fn local_points(
    sphere: &Sphere,
    points: &[DVec3],
) -> std::result::Result<Vec<DVec3>, (usize, BeyondF32)> {
    use rayon::prelude::*;
    let local: Vec<DVec3> = points.par_iter().map(|&p| sphere.to_local(p)).collect();
    let beyond = local
        .par_iter()
        .enumerate()
        .find_map_first(|(row, &l)| local_f32(l).err().map(|e| (row, e)));
    match beyond {
        Some(first) => Err(first),
        None => Ok(local),
    }
}
