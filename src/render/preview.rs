//! The colour bars of the irradiance and path-length maps, fixed before a
//! map is streamed: from a coarse grid of the same receivers (at most about
//! 96 × 192) solved with the CPU reference.

use rayon::prelude::*;

use crate::grid::Grid;
use crate::math::optics::optics;
use crate::math::reference;
use crate::render::plan::Plan;
use crate::render::scale::Scale;

/// The colour bars of one grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Preview {
    /// Irradiance, per light.
    pub irradiance: Vec<Scale>,
    /// Irradiance summed over the lights.
    pub total: Scale,
    /// Path length, per light.
    pub path_length: Vec<Scale>,
}

/// The colour bars of `grid` for the lights of `plan`.
pub fn preview(plan: &Plan, grid: &Grid) -> Preview {
    let (row_step, col_step) = ((grid.height / 96).max(1), (grid.width / 192).max(1));
    let rows: Vec<u32> = (0..grid.height).step_by(row_step as usize).collect();
    // Per sample: irradiance and path length for each light.
    let samples: Vec<Vec<[f64; 2]>> = rows
        .par_iter()
        .flat_map_iter(|&row| {
            let positions = grid.band(row..row + 1).positions();
            (0..grid.width)
                .step_by(col_step as usize)
                .map(|c| positions[c as usize].as_dvec3())
                .collect::<Vec<_>>()
        })
        .map(|s| {
            plan.lights
                .iter()
                .map(|l| {
                    let reflection = reference::reflection_point(s, &l.light);
                    let o = optics(s, &l.light, &reflection, &l.sphere, l.intensity);
                    [o.irradiance, o.path_length]
                })
                .collect()
        })
        .collect();
    let column = |l: usize, k: usize| samples.iter().map(|s| s[l][k]).collect::<Vec<f64>>();
    let totals: Vec<f64> = samples
        .iter()
        .map(|s| s.iter().map(|x| x[0]).sum())
        .collect();
    let n = plan.lights_len();
    Preview {
        irradiance: (0..n)
            .map(|l| Scale::log_from_samples(&column(l, 0)))
            .collect(),
        total: Scale::log_from_samples(&totals),
        path_length: (0..n)
            .map(|l| Scale::linear_from_samples(&column(l, 1)))
            .collect(),
    }
}
