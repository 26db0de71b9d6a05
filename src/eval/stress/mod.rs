//! The stress suite: both solvers against the ground truth on stiff and
//! extreme cases, each point judged relative to its own conditioning.
//!
//! # The measure
//!
//! For a receiver that the truth calls lit, the error of a solver is the
//! angle between its N and the truth's. What a solver can be asked for
//! depends on how much N moves when the inputs move by one rounding unit, so
//! each lit point gets a conditioning κ: the largest angle by which the
//! truth's N moves when S or L moves by 2⁻²⁴ of its own length, radially or
//! along either tangent, either sign (12 perturbed truth solves; a
//! directional light is turned by 2⁻²⁴ rad along either tangent instead).
//! The tolerances are
//!
//! * `max(1e-6 rad, 8κ)` for the f32 GPU kernel, and
//! * `max(1e-12 rad, 8κ·2⁻²⁹)` for the f64 reference, where 2⁻²⁹ rescales κ
//!   from f32 to f64 rounding.
//!
//! A solver may call a receiver something other than the truth only in the
//! boundary band: where the truth's own status changes under the same
//! perturbations scaled up to 64 rounding units (anywhere along them, see
//! [`condition`]).
//!
//! The inputs of every case are rounded to f32 first and those rounded
//! values are the exact inputs of the truth, of the kernel and (widened) of
//! the reference, so that input rounding is not counted as error.
//!
//! # The suite
//!
//! [`suite`] builds [`Category::ALL`]: far lights up to 1e36 radii, lights
//! and receivers hugging the surface, receivers nearly (anti)parallel to the
//! light, receivers at the terminator, far receivers, spheres far from the
//! world origin with radii 1e-3 … 1e3, directional lights and random scenes;
//! each with points over the whole lit range and on both sides of its
//! boundaries. [`run`] measures it; [`run_scenes`] measures any other scenes
//! with the same rules.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Instant, SystemTime};

use glam::DVec3;
use rayon::prelude::*;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::gpu::GpuSolver;
use crate::io::{LiveFiles, write_atomic};
use crate::math::reference;
use crate::problem::{LocalLight, Status};
use crate::shader::variant::{Precision, Solver};
use crate::solve::{GpuBands, solve_local};

mod condition;
mod suite;
mod table;
mod types;

pub use condition::{condition, judge, terminator_margin};
pub use suite::suite;
pub use types::*;

use table::rows;

/// The default kernel on the GPU for sphere-local receivers: the same
/// variant and packing as `alhazen solve`.
pub fn gpu_solve(
    gpu: &mut GpuSolver,
    local: &[DVec3],
    light: &LocalLight,
) -> Result<Vec<(DVec3, Status)>> {
    gpu_solve_with(gpu, local, light, Solver::Robust)
}

/// [`gpu_solve`] with another solver variant: [`solve_local`] on
/// [`GpuBands`].
pub fn gpu_solve_with(
    gpu: &mut GpuSolver,
    local: &[DVec3],
    light: &LocalLight,
    solver: Solver,
) -> Result<Vec<(DVec3, Status)>> {
    solve_local(&mut GpuBands::new(gpu, solver), local, light)
}

/// Every scene on the GPU's default kernel in `precision`.
fn gpu_run(
    gpu: &mut GpuSolver,
    scenes: &[Case],
    precision: Precision,
) -> Result<Vec<(DVec3, Status)>> {
    let mut bands = GpuBands::new(gpu, Solver::Robust).with_precision(precision);
    let mut all = Vec::new();
    for scene in scenes {
        all.extend(solve_local(&mut bands, &scene.receivers, &scene.light)?);
    }
    Ok(all)
}

/// Measures `scenes` with the suite's rules: the truth and κ on all cores,
/// the f64 reference, and the GPU kernel when `gpu` is given.
pub fn run_scenes(scenes: &[Case], gpu: Option<&mut GpuSolver>) -> Result<StressReport> {
    run_scenes_with(scenes, gpu, &crate::progress::NoProgress)
}

/// [`run_scenes`], telling `progress` of each receiver whose ground truth
/// and conditioning are done (the long stage; the solvers follow).
pub fn run_scenes_with(
    scenes: &[Case],
    gpu: Option<&mut GpuSolver>,
    progress: &dyn crate::progress::Progress,
) -> Result<StressReport> {
    let mut times = StageTimes::default();
    let flat: Vec<(usize, DVec3)> = scenes
        .iter()
        .enumerate()
        .flat_map(|(i, sc)| sc.receivers.iter().map(move |&s| (i, s)))
        .collect();

    let start = Instant::now();
    progress.add_total(flat.len() as u64);
    let conditioned: Vec<Conditioned> = flat
        .par_iter()
        .map(|&(i, s)| {
            let c = condition(s, &scenes[i].light);
            progress.advance(1);
            c
        })
        .collect::<Result<_>>()?;
    times.truth = start.elapsed();

    let start = Instant::now();
    let references = cpu_run(scenes);
    times.reference = start.elapsed();

    let start = Instant::now();
    let mut gpu_results: Option<Vec<(DVec3, Status)>> = None;
    let mut gpu_f64_results: Option<Vec<(DVec3, Status)>> = None;
    let adapter = gpu.as_ref().map(|g| g.context.describe());
    if let Some(gpu) = gpu {
        gpu_results = Some(gpu_run(gpu, scenes, Precision::F32)?);
        if gpu.context.has_f64() {
            gpu_f64_results = Some(gpu_run(gpu, scenes, Precision::F64)?);
        }
    }
    times.gpu = start.elapsed();

    let points: Vec<PointResult> = flat
        .iter()
        .enumerate()
        .map(|(j, &(i, s))| {
            let c = &conditioned[j];
            let light = &scenes[i].light;
            let r = &references[j];
            PointResult {
                category: scenes[i].category,
                scene: i,
                s,
                light: light.0,
                status: c.truth.status,
                terminator_margin: terminator_margin(s, light),
                kappa: c.kappa,
                truth_bracket: c.truth.bracket,
                in_status_band: c.in_status_band,
                gpu: gpu_results
                    .as_ref()
                    .map(|g| judge(Candidate::Gpu, c, g[j].1, g[j].0)),
                gpu_f64: gpu_f64_results
                    .as_ref()
                    .map(|g| judge(Candidate::GpuF64, c, g[j].1, g[j].0)),
                reference: judge(Candidate::Reference, c, r.status, r.normal),
            }
        })
        .collect();

    Ok(StressReport {
        adapter,
        date: crate::eval::clock::utc_date(SystemTime::now()),
        rows: rows(&points),
        points,
        times,
    })
}

/// The fast CPU backend itself on every scene: each scene's receivers in
/// lanes, as `--backend cpu` solves them, scene after scene.
fn cpu_run(scenes: &[Case]) -> Vec<reference::Reflection> {
    scenes
        .par_iter()
        .map(|sc| reference::reflection_points_serial(&sc.receivers, &sc.light))
        .collect::<Vec<_>>()
        .concat()
}

/// What `alhazen stress` writes besides the table.
#[derive(Debug, Serialize)]
struct JsonReport<'a> {
    date: &'a str,
    adapter: Option<&'a str>,
    passed: bool,
    rows: &'a [CategoryRow],
    times: StageTimes,
    failures: Vec<&'a PointResult>,
}

/// File name of the error-against-κ chart in the output directory.
pub const CHART_FILE: &str = "stress_error_vs_kappa.png";

/// File name of the JSON summary (rows, times, failing points).
pub const JSON_FILE: &str = "stress.json";

impl StressReport {
    /// Writes the chart ([`CHART_FILE`]) and the JSON summary
    /// ([`JSON_FILE`]) into `dir`, creating it, each atomically (its
    /// temporary file listed in `live`); returns their paths.
    pub fn write_outputs(&self, dir: &Path, live: &Arc<LiveFiles>) -> Result<Vec<PathBuf>> {
        std::fs::create_dir_all(dir).map_err(|source| Error::Write {
            path: dir.to_path_buf(),
            error: source,
        })?;
        let chart = dir.join(CHART_FILE);
        self.chart().save_png(&chart, live, 1000, 640)?;
        let json = dir.join(JSON_FILE);
        let summary = JsonReport {
            date: &self.date,
            adapter: self.adapter.as_deref(),
            passed: self.passed(),
            rows: &self.rows,
            times: self.times,
            failures: self.failures(),
        };
        write_atomic(&json, live, |w| {
            serde_json::to_writer_pretty(&mut *w, &summary).map_err(std::io::Error::other)?;
            w.write_all(b"\n")
        })?;
        Ok(vec![chart, json])
    }
}

/// Builds and measures the whole suite ([`suite`], then [`run_scenes`]).
pub fn run(gpu: Option<&mut GpuSolver>) -> Result<StressReport> {
    run_scenes(&suite()?, gpu)
}

/// [`run`], telling `progress` how far it is (see [`run_scenes_with`]).
pub fn run_with(
    gpu: Option<&mut GpuSolver>,
    progress: &dyn crate::progress::Progress,
) -> Result<StressReport> {
    run_scenes_with(&suite()?, gpu, progress)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tolerances_have_their_floors_and_slopes() {
        assert_eq!(Candidate::Gpu.tolerance(0.0), GPU_TOLERANCE_FLOOR_RAD);
        assert_eq!(Candidate::Gpu.tolerance(1e-3), 8e-3);
        assert_eq!(
            Candidate::Reference.tolerance(0.0),
            REFERENCE_TOLERANCE_FLOOR_RAD
        );
        let k = 1.0;
        assert_eq!(Candidate::Reference.tolerance(k), 8.0 * 2f64.powi(-29));
        assert_eq!(F32_ROUNDING_UNIT, 2f64.powi(-24));
        assert_eq!(F64_PER_F32_ROUNDING, 2f64.powi(-29));
    }
}
