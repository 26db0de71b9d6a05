//! The report's job rows: the whole solve of world points, as a library
//! user or the Python package runs it ([`PointSolve::solve_into`]: world
//! rows in, normals and statuses out, every conversion, upload and
//! readback included), against the kernel alone on the same receivers.

use std::time::{Duration, Instant};

use glam::DVec3;

use super::types::{JobRow, MIN_JOB_RUNS, ReportOptions, Spread};
use super::workload::Workload;
use crate::error::Result;
use crate::gpu::GpuSolver;
use crate::math::reference;
use crate::shader::variant::{Precision, Solver};
use crate::solve::types::Backend;
use crate::solve::{NormalsMut, PointSolve, Receivers};

/// One job: where it runs, in what precision, and what its rows are.
struct Job {
    name: &'static str,
    backend: Backend,
    precision: Precision,
}

const JOBS: [Job; 3] = [
    Job {
        name: "job gpu f32",
        backend: Backend::Gpu,
        precision: Precision::F32,
    },
    Job {
        name: "job gpu f64 end to end",
        backend: Backend::Gpu,
        precision: Precision::F64,
    },
    Job {
        name: "job cpu f64 fast rayon",
        backend: Backend::Cpu,
        precision: Precision::F64,
    },
];

/// The jobs an adapter runs: all, or those but the f64 kernel's.
fn jobs(has_f64: bool) -> Vec<&'static Job> {
    JOBS.iter()
        .filter(|j| has_f64 || j.precision == Precision::F32 || j.backend == Backend::Cpu)
        .collect()
}

/// The number of job rows.
pub(super) fn job_count(has_f64: bool) -> usize {
    jobs(has_f64).len()
}

/// The job's inputs and outputs, allocated once.
struct Buffers {
    world_f32: Vec<[f32; 3]>,
    world_f64: Vec<[f64; 3]>,
    local: Vec<DVec3>,
    normals_f32: Vec<[f32; 3]>,
    normals_f64: Vec<[f64; 3]>,
    status: Vec<u8>,
}

/// Bytes that cross between host and device per receiver of a GPU job:
/// the `vec4` receiver up, the `vec4` normal and the `u32` status down.
pub fn device_bytes_per_receiver(precision: Precision) -> u64 {
    2 * 4 * precision.bytes() + 4
}

/// Runs one job once: its wall time and, on the GPU, its kernel time.
fn run_job(
    job: &Job,
    gpu: &mut GpuSolver,
    setup: &crate::problem::Setup,
    b: &mut Buffers,
) -> Result<(Duration, Option<Duration>)> {
    let start = Instant::now();
    let gpu = (job.backend == Backend::Gpu).then_some(gpu);
    let mut solve = PointSolve::new_in(setup, job.backend, gpu, Solver::default(), job.precision)?;
    let (receivers, normals) = match (job.backend, job.precision) {
        (Backend::Gpu, Precision::F32) => (
            Receivers::F32(&b.world_f32),
            NormalsMut::F32(&mut b.normals_f32),
        ),
        (Backend::Gpu, _) => (
            Receivers::F64(&b.world_f64),
            NormalsMut::F64(&mut b.normals_f64),
        ),
        _ => (
            Receivers::F32(&b.world_f32),
            NormalsMut::F64(&mut b.normals_f64),
        ),
    };
    solve.solve_into(receivers, normals, &mut b.status)?;
    Ok((start.elapsed(), solve.kernel_time()))
}

/// The job rows at `options.job_side`² receivers: every job and the CPU
/// kernel alone, warmed up, then in interleaved rounds.
pub(super) fn job_rows(
    gpu: &mut GpuSolver,
    options: &ReportOptions,
    has_f64: bool,
    progress: &mut dyn FnMut(&str),
) -> Result<Vec<JobRow>> {
    let w = Workload::default_scene(options.job_side, options.job_side)?;
    let sphere = w.setup.sphere;
    let world: Vec<DVec3> = w
        .points
        .iter()
        .map(|p| sphere.to_world(p.as_dvec3()))
        .collect();
    let n = world.len();
    let mut b = Buffers {
        world_f32: world.iter().map(|p| p.as_vec3().to_array()).collect(),
        world_f64: world.iter().map(|p| p.to_array()).collect(),
        local: w.points.iter().map(|p| p.as_dvec3()).collect(),
        normals_f32: vec![[0.0; 3]; n],
        normals_f64: vec![[0.0; 3]; n],
        status: vec![0; n],
    };
    let jobs = jobs(has_f64);
    let light = w.setup.local_light()?;
    // The fast CPU backend alone: sphere-local f64 receivers into
    // allocated outputs.
    let (mut kernel_normals, mut kernel_status) = (vec![[0.0; 3]; n], vec![0; n]);
    let mut cpu_kernel = |b: &Buffers| {
        let start = Instant::now();
        reference::reflection_points_into(
            |i| b.local[i],
            &light,
            &mut kernel_normals,
            &mut kernel_status,
        );
        std::hint::black_box(&kernel_status);
        start.elapsed()
    };
    for job in &jobs {
        run_job(job, gpu, &w.setup, &mut b)?;
    }
    cpu_kernel(&b);
    let runs = options.job_runs.max(MIN_JOB_RUNS);
    let mut walls = vec![Vec::new(); jobs.len()];
    let mut kernels = vec![Vec::new(); jobs.len()];
    for _ in 0..runs {
        for (i, job) in jobs.iter().enumerate() {
            let (wall, kernel) = run_job(job, gpu, &w.setup, &mut b)?;
            walls[i].push(wall);
            match job.backend {
                Backend::Cpu => kernels[i].push(cpu_kernel(&b)),
                _ => kernels[i].extend(kernel),
            }
        }
    }
    let rows = jobs
        .iter()
        .zip(&walls)
        .zip(&kernels)
        .map(|((job, walls), kernels)| row(job, n, walls, kernels))
        .collect::<Vec<_>>();
    for row in &rows {
        progress(&format!(
            "{:<26} points {:>5}²  {:>9.3} ms  {:>7.2} ns/receiver, {} × the kernel",
            row.name,
            options.job_side,
            row.wall.median_ms,
            row.ns_per_receiver,
            row.wall_over_kernel
                .map_or("–".to_string(), |r| format!("{r:.2}"))
        ));
    }
    Ok(rows)
}

/// The row of `job` on `n` receivers from its timed runs.
fn row(job: &Job, n: usize, walls: &[Duration], kernels: &[Duration]) -> JobRow {
    let wall = Spread::from(walls);
    let kernel = (!kernels.is_empty()).then(|| Spread::from(kernels));
    JobRow {
        name: job.name.into(),
        count: n,
        wall,
        kernel,
        ns_per_receiver: wall.median_ms * 1e6 / n as f64,
        kernel_ns_per_receiver: kernel.map(|k| k.median_ms * 1e6 / n as f64),
        wall_over_kernel: kernel.map(|k| wall.median_ms / k.median_ms),
        device_bytes_per_receiver: (job.backend == Backend::Gpu)
            .then(|| device_bytes_per_receiver(job.precision)),
    }
}
