//! Error against run time: every way of solving the problem in this crate
//! gets a row, timed the same way on the same receivers, and a point on one
//! chart. This is what `alhazen report` runs.
//!
//! Timing: every configuration is compiled and warmed up, then
//! the timed runs go round all configurations in turn, at least
//! [`MIN_RUNS`] rounds, and each row gives the median with min and max. GPU
//! kernel time comes from timestamp queries around the compute pass; wall
//! time includes the upload and the readback into host vectors (the
//! solver's buffers are kept from run to run, so they are made in the
//! warm-up); pipeline compile time is reported apart. Receivers generated in the shader (grid) and read from
//! a buffer (points) are separate rows. The store-only kernel writes the
//! same outputs and solves nothing: it is the floor on this adapter, and
//! every GPU row is also given as a ratio to it. The rows with normals
//! packed into 4 bytes (`, packed normals`) take the unpacked floor of the
//! same outputs as theirs, so the packed floor's ratio is the speedup that
//! packing gives the floor; the packed robust kernel has error rows of its
//! own, its normals decoded on the host (the packing's error is also
//! bounded in `tests/textures.rs`).
//!
//! Jobs: the whole solve of world points ([`crate::solve::PointSolve`])
//! on the GPU in f32 and in f64 and on the CPU, at 2048² receivers, against
//! its kernel on the same receivers, in interleaved rounds of their own.
//!
//! Error: every variant against the CPU f64 reference, on the
//! same f32 receivers, for the report scene's grid and (when given) the
//! stress suite.

use glam::Vec3;

use crate::error::Result;
use crate::gpu::GpuSolver;
use crate::problem::LocalLight;
use crate::shader::variant::{Precision, Solver};

mod errors;
mod jobs;
mod output;
mod targets;
mod timing;
mod types;
mod workload;

pub use jobs::device_bytes_per_receiver;
pub use types::*;
pub use workload::Workload;

/// Runs the report: timing rows for every variant and size, error rows for
/// every variant on the error workload and on `stress` (sphere-local f32
/// receivers with their lights, if given). `progress` gets one line per
/// row; `steps` is told of the steps in all (a timing row each, the error
/// grid and each stress workload) and of each one done.
pub fn run_report(
    gpu: &mut GpuSolver,
    options: &ReportOptions,
    stress: &[(Vec<Vec3>, LocalLight)],
    mut progress: impl FnMut(&str),
    steps: &dyn crate::progress::Progress,
) -> Result<Report> {
    let light = Workload::default_scene(2, 1)?.setup.local_light()?;
    let has_f64 = gpu.context.has_f64();
    let mut not_available = Vec::new();
    if !has_f64 {
        not_available.push("gpu f64, gpu f64 end to end: adapter lacks SHADER_F64".to_string());
    }
    let variants: Vec<_> = gpu_variants()
        .into_iter()
        .filter(|(_, s, _, p, _)| has_f64 || (*s != Solver::F64 && *p != Precision::F64))
        .collect();
    let timing_rows: usize = options
        .sizes
        .iter()
        .map(|&size| 2 * variants.len() + timing::cpu_row_count(options, size))
        .sum();
    let job_rows = jobs::job_count(has_f64);
    steps.add_total((timing_rows + job_rows + 1 + stress.len()) as u64);
    let mut progress = |line: &str| {
        progress(line);
        steps.advance(1);
    };
    let mut timing = Vec::new();
    for &size in &options.sizes {
        timing.extend(timing::gpu_rows(
            gpu,
            options,
            &variants,
            size,
            &mut progress,
        )?);
        timing.extend(timing::cpu_rows(options, size, &light, &mut progress)?);
    }
    let jobs = jobs::job_rows(gpu, options, has_f64, &mut |line| progress(line))?;
    let errors = errors::error_rows(gpu, options, &variants, stress, &light, steps)?;
    let targets = targets::targets(&timing);
    Ok(Report {
        date: crate::eval::clock::utc_now(),
        adapter: gpu.context.describe(),
        cpu_threads: rayon::current_num_threads(),
        scene: "the built-in default scene's environment map (square grids), its lamp".into(),
        timing,
        jobs,
        errors,
        targets,
        not_available,
    })
}
