//! The report's error rows: every variant against the CPU f64 reference on
//! the same f32 receivers, for the default scene's grid and, pooled, the
//! stress suite.

use glam::{DVec3, Vec3};

use super::types::{ErrorRow, GpuVariant, ReportOptions};
use super::workload::Workload;
use crate::error::Result;
use crate::gpu::GpuSolver;
use crate::math::baseline::roots_baseline;
use crate::math::compare::{Comparison, ErrorStats};
use crate::math::eberly;
use crate::math::reference::{self, Reflection};
use crate::problem::{LocalLight, Status};
use crate::shader::variant::{Output, Solver};
use crate::solve::{GpuBands, solve_local};

fn pairs(results: &[Reflection]) -> Vec<(DVec3, Status)> {
    results.iter().map(|r| (r.normal, r.status)).collect()
}

/// Every compared solver on one workload, against the reference.
fn compare_all(
    gpu: &mut GpuSolver,
    variants: &[GpuVariant],
    local: &[DVec3],
    light: &LocalLight,
) -> Result<Vec<(String, Comparison)>> {
    let reference = pairs(&reference::reflection_points(local, light));
    let mut rows = Vec::new();
    for (name, solver, outputs, precision) in variants {
        // The normal + mask rows of each solver; the others are the same
        // solver with other outputs.
        if *solver == Solver::StoreOnly || !outputs.contains(&Output::Normal) || outputs.len() != 2
        {
            continue;
        }
        let mut bands = GpuBands::new(gpu, *solver).with_precision(*precision);
        let result = solve_local(&mut bands, local, light)?;
        rows.push((name.clone(), Comparison::new(&result, &reference)));
    }
    let quartic = pairs(&eberly::reflection_points(local, light));
    rows.push((
        "cpu f64 eberly quartic rayon".into(),
        Comparison::new(&quartic, &reference),
    ));
    if !light.is_directional() {
        let baseline = pairs(&roots_baseline(local, light));
        rows.push((
            "cpu roots baseline rayon".into(),
            Comparison::new(&baseline, &reference),
        ));
    }
    Ok(rows)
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
    for (name, cmp) in compare_all(gpu, variants, &local, light)? {
        errors.push(ErrorRow {
            name,
            workload: workload.clone(),
            error: cmp.error,
            status_mismatches: cmp.status_mismatches,
        });
    }
    steps.advance(1);
    // Pool the stress workloads into one row per solver.
    let mut pooled: Vec<(String, Vec<f64>, usize)> = Vec::new();
    for (pts, l) in stress {
        let local: Vec<DVec3> = pts.iter().map(|p| p.as_dvec3()).collect();
        for (name, cmp) in compare_all(gpu, variants, &local, l)? {
            let lit = cmp.per_receiver.iter().copied().filter(|e| !e.is_nan());
            match pooled.iter_mut().find(|(n, _, _)| *n == name) {
                Some(entry) => {
                    entry.1.extend(lit);
                    entry.2 += cmp.status_mismatches;
                }
                None => pooled.push((name, lit.collect(), cmp.status_mismatches)),
            }
        }
        steps.advance(1);
    }
    for (name, values, mismatches) in pooled {
        errors.push(ErrorRow {
            name,
            workload: "stress suite".into(),
            error: ErrorStats::from_values(&values),
            status_mismatches: mismatches,
        });
    }
    Ok(errors)
}
