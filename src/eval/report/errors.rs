//! The report's error rows: every variant against the CPU f64 reference on
//! the same f32 receivers, for the default scene's grid and, pooled, the
//! stress suite.

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use super::types::{ErrorRow, GpuVariant, ReportOptions};
use super::workload::Workload;
use crate::error::Result;
use crate::eval::stress::{Candidate, condition};
use crate::gpu::GpuSolver;
use crate::math::baseline::roots_baseline;
use crate::math::compare::{Comparison, ErrorStats};
use crate::math::eberly;
use crate::math::reference::{self, Reflection};
use crate::problem::{LocalLight, Status};
use crate::shader::variant::{Output, Precision, Solver};
use crate::solve::{GpuBands, solve_local};

fn pairs(results: &[Reflection]) -> Vec<(DVec3, Status)> {
    results.iter().map(|r| (r.normal, r.status)).collect()
}

/// Every compared solver on one workload, against the reference, with the
/// stress suite's tolerance it is judged by: none for packed normals, whose
/// packing error (bounded in `tests/textures.rs`) does not scale with κ.
fn compare_all(
    gpu: &mut GpuSolver,
    variants: &[GpuVariant],
    local: &[DVec3],
    light: &LocalLight,
) -> Result<Vec<(String, Comparison, Option<Candidate>)>> {
    let reference = pairs(&reference::reflection_points(local, light));
    let mut rows = Vec::new();
    for (name, solver, outputs, precision, packed) in variants {
        // The normal + mask rows of each solver, packed or not; the others
        // are the same solver with other outputs (which the timing rows show).
        if *solver == Solver::StoreOnly || !outputs.contains(&Output::Normal) || outputs.len() != 2
        {
            continue;
        }
        let mut bands = GpuBands::new(gpu, *solver).with_precision(*precision);
        if *packed {
            bands = bands.with_packed_normals();
        }
        let result = solve_local(&mut bands, local, light)?;
        let candidate = match (precision, packed) {
            (_, true) => None,
            (Precision::F64, false) => Some(Candidate::GpuF64),
            (Precision::F32, false) => Some(Candidate::Gpu),
        };
        rows.push((
            name.clone(),
            Comparison::new(&result, &reference),
            candidate,
        ));
    }
    let quartic = pairs(&eberly::reflection_points(local, light));
    rows.push((
        "cpu f64 eberly quartic rayon".into(),
        Comparison::new(&quartic, &reference),
        Some(Candidate::Reference),
    ));
    if !light.is_directional() {
        let baseline = pairs(&roots_baseline(local, light));
        rows.push((
            "cpu roots baseline rayon".into(),
            Comparison::new(&baseline, &reference),
            Some(Candidate::Reference),
        ));
    }
    Ok(rows)
}

/// One solver's errors over the stress workloads.
struct Pooled {
    name: String,
    /// Errors at the receivers both call lit, radians.
    errors: Vec<f64>,
    /// The largest error ÷ its tolerance at the receiver's κ (none for a
    /// solver without a κ tolerance).
    worst_over_tolerance: Option<f64>,
    mismatches: usize,
}

/// The error rows: one per solver on the default scene's grid at
/// `options.error_size`², and one per solver over all of `stress`.
pub(super) fn error_rows(
    gpu: &mut GpuSolver,
    options: &ReportOptions,
    variants: &[GpuVariant],
    stress: &[(Vec<Vec3>, LocalLight)],
    light: &LocalLight,
    steps: &dyn crate::progress::Progress,
) -> Result<Vec<ErrorRow>> {
    let mut errors = Vec::new();
    let grid = Workload::default_scene(options.error_size, options.error_size)?.points;
    let local: Vec<DVec3> = grid.iter().map(|p| p.as_dvec3()).collect();
    let workload = format!("default scene grid {}²", options.error_size);
    for (name, cmp, _) in compare_all(gpu, variants, &local, light)? {
        errors.push(ErrorRow {
            name,
            workload: workload.clone(),
            error: cmp.error,
            worst_over_tolerance: None,
            status_mismatches: cmp.status_mismatches,
        });
    }
    steps.advance(1);
    // Pool the stress workloads into one row per solver, each error also
    // over the tolerance the stress suite allows at that receiver's κ.
    let mut pooled: Vec<Pooled> = Vec::new();
    for (pts, l) in stress {
        let local: Vec<DVec3> = pts.iter().map(|p| p.as_dvec3()).collect();
        let kappas: Vec<f64> = local
            .par_iter()
            .map(|&s| condition(s, l).map(|c| c.kappa))
            .collect::<Result<_>>()?;
        for (name, cmp, candidate) in compare_all(gpu, variants, &local, l)? {
            let entry = match pooled.iter_mut().position(|p| p.name == name) {
                Some(i) => &mut pooled[i],
                None => {
                    pooled.push(Pooled {
                        name,
                        errors: Vec::new(),
                        worst_over_tolerance: candidate.map(|_| 0.0),
                        mismatches: 0,
                    });
                    let last = pooled.len() - 1;
                    &mut pooled[last]
                }
            };
            for (&e, &k) in cmp.per_receiver.iter().zip(&kappas) {
                if e.is_nan() {
                    continue;
                }
                entry.errors.push(e);
                if let (Some(c), Some(worst)) = (candidate, &mut entry.worst_over_tolerance)
                    && k.is_finite()
                {
                    *worst = worst.max(e / c.tolerance(k));
                }
            }
            entry.mismatches += cmp.status_mismatches;
        }
        steps.advance(1);
    }
    for p in pooled {
        errors.push(ErrorRow {
            name: p.name,
            workload: "stress suite".into(),
            error: ErrorStats::from_values(&p.errors),
            worst_over_tolerance: p.worst_over_tolerance,
            status_mismatches: p.mismatches,
        });
    }
    Ok(errors)
}
