//! One band for every light: the backend's results through [`BandSolver`],
//! and for the error map the CPU reference at the same receivers with the
//! angle between the two.

use std::time::{Duration, Instant};

use crate::error::Result;
use crate::grid::Band;
use crate::math::compare::pair_error;
use crate::progress::Progress;
use crate::render::paint::LightResults;
use crate::render::plan::Plan;
use crate::solve::{BandSolver, reference_at_kernel_inputs};

/// Solves bands on a backend, timing the reference of the error map apart.
pub struct Bands<'a> {
    /// The backend.
    pub solver: Box<dyn BandSolver + 'a>,
    /// Time spent on the CPU reference for the error map.
    pub reference_time: Duration,
}

impl Bands<'_> {
    /// The results of every light for one band.
    pub fn solve(
        &mut self,
        plan: &Plan,
        band: &Band,
        progress: &dyn Progress,
    ) -> Result<Vec<LightResults>> {
        let mut all = Vec::with_capacity(plan.lights_len());
        for light in &plan.lights {
            let solved = self.solver.solve_band(band, light, plan.wanted)?;
            let mut r = LightResults {
                band: solved,
                ..Default::default()
            };
            if plan.error {
                let start = Instant::now();
                r.reference = reference_at_kernel_inputs(band, &light.light, plan.precision);
                r.error = r
                    .band
                    .status
                    .iter()
                    .zip(&r.band.normal)
                    .zip(&r.reference)
                    .map(|((&s, &n), re)| pair_error((n, s), (re.normal, re.status)))
                    .collect();
                self.reference_time += start.elapsed();
            }
            progress.advance(band.len() as u64);
            all.push(r);
        }
        Ok(all)
    }
}
