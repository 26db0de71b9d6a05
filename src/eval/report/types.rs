//! The report's options and rows.

use std::time::Duration;

use serde::Serialize;

use crate::math::compare::ErrorStats;
use crate::shader::variant::{Output, Precision, Solver};

/// Timed runs per row, after one warm-up run.
pub const MIN_RUNS: usize = 5;

/// Timed runs per job row, after one warm-up run.
pub const MIN_JOB_RUNS: usize = 3;

/// Options of a report run.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportOptions {
    /// Grid sides to time (side × side receivers).
    pub sizes: Vec<u32>,
    /// Timed runs per row (at least [`MIN_RUNS`]).
    pub runs: usize,
    /// Grid side of the error workload.
    pub error_size: u32,
    /// Time the single-threaded CPU reference only up to this many receivers.
    pub max_serial_receivers: usize,
    /// Grid side of the job rows (side × side world points; 2048 is 4 Mi).
    pub job_side: u32,
    /// Timed runs per job row (at least [`MIN_JOB_RUNS`]).
    pub job_runs: usize,
}

impl ReportOptions {
    /// The full report: sizes 64² … 4096².
    pub fn full() -> ReportOptions {
        ReportOptions {
            sizes: vec![64, 256, 1024, 4096],
            runs: 7,
            error_size: 1024,
            max_serial_receivers: usize::MAX,
            job_side: 2048,
            job_runs: 7,
        }
    }

    /// `--quick`: under a minute on lavapipe.
    pub fn quick() -> ReportOptions {
        ReportOptions {
            sizes: vec![64, 256, 512],
            runs: MIN_RUNS,
            error_size: 256,
            max_serial_receivers: 1 << 18,
            job_side: 2048,
            job_runs: MIN_JOB_RUNS,
        }
    }
}

/// Median, min and max of repeated measurements, in milliseconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    /// Median.
    pub median_ms: f64,
    /// Fastest run.
    pub min_ms: f64,
    /// Slowest run.
    pub max_ms: f64,
}

impl Spread {
    /// The spread of `durations`; NaN for none.
    pub fn from(durations: &[Duration]) -> Spread {
        let mut ms: Vec<f64> = durations.iter().map(|d| d.as_secs_f64() * 1e3).collect();
        ms.sort_by(f64::total_cmp);
        Spread {
            median_ms: ms.get(ms.len() / 2).copied().unwrap_or(f64::NAN),
            min_ms: ms.first().copied().unwrap_or(f64::NAN),
            max_ms: ms.last().copied().unwrap_or(f64::NAN),
        }
    }
}

/// One timed configuration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TimingRow {
    /// Variant name, e.g. `gpu robust` or `cpu f64 rayon`.
    pub name: String,
    /// `grid` (generated in the shader) or `points` (read from a buffer).
    pub receivers: String,
    /// Outputs written.
    pub outputs: String,
    /// Grid side.
    pub size: u32,
    /// Number of receivers.
    pub count: usize,
    /// Pipeline compile time (GPU rows, first use).
    pub compile_ms: Option<f64>,
    /// GPU time between the pass's timestamps.
    pub kernel: Option<Spread>,
    /// Wall time of the whole run.
    pub wall: Spread,
    /// Median time per receiver in ns: kernel time for GPU rows, wall for CPU.
    pub ns_per_receiver: f64,
    /// Store-only time for the same outputs and receivers / this row's
    /// time (GPU rows; 1 = as fast as the floor).
    pub throughput_vs_floor: Option<f64>,
}

/// The whole solve of world points on one backend against its kernel:
/// [`PointSolve::solve_into`](crate::solve::PointSolve::solve_into) from
/// world rows (float32, or float64 for the f64 kernel) into the caller's
/// normals and statuses, with the device and pipelines warm.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JobRow {
    /// Job name, e.g. `job gpu f32`.
    pub name: String,
    /// Number of receivers.
    pub count: usize,
    /// Wall time of the whole solve.
    pub wall: Spread,
    /// The kernel on the same receivers: the GPU's timestamps in the same
    /// runs, or the fast CPU backend alone on sphere-local f64 points into
    /// allocated outputs (`reflection_points_into`) in the same rounds.
    pub kernel: Option<Spread>,
    /// Median wall time per receiver, ns.
    pub ns_per_receiver: f64,
    /// Median kernel time per receiver, ns.
    pub kernel_ns_per_receiver: Option<f64>,
    /// Median wall ÷ median kernel time.
    pub wall_over_kernel: Option<f64>,
    /// GPU jobs: bytes between host and device per receiver (receiver up,
    /// normal and status down).
    pub device_bytes_per_receiver: Option<u64>,
}

/// Accuracy of one variant on one workload, against the CPU f64 reference.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ErrorRow {
    /// Variant name.
    pub name: String,
    /// Workload name.
    pub workload: String,
    /// Angular error statistics over receivers both call lit, radians.
    pub error: ErrorStats,
    /// The stress suite only: the largest error ÷ the tolerance the stress
    /// suite allows at that receiver's conditioning κ (its
    /// `Candidate::tolerance`); under 1 is within tolerance everywhere. The
    /// max error alone is set by a few boundary or σ ≈ π receivers, where
    /// the inputs do not determine the answer.
    pub worst_over_tolerance: Option<f64>,
    /// Receivers whose status differs from the reference.
    pub status_mismatches: usize,
}

/// A performance target and whether it was met.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Target {
    /// What is compared.
    pub description: String,
    /// Measured ratio.
    pub measured: f64,
    /// Required ratio.
    pub required: f64,
    /// measured ≥ required.
    pub met: bool,
}

/// Everything `alhazen report` measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// UTC date and time of the run.
    pub date: String,
    /// GPU adapter.
    pub adapter: String,
    /// CPU threads used by the rayon rows.
    pub cpu_threads: usize,
    /// The scene every row uses.
    pub scene: String,
    /// Timing rows.
    pub timing: Vec<TimingRow>,
    /// Job rows: the whole solve against its kernel.
    pub jobs: Vec<JobRow>,
    /// Error rows.
    pub errors: Vec<ErrorRow>,
    /// Targets at the largest size.
    pub targets: Vec<Target>,
    /// Variants the adapter cannot run.
    pub not_available: Vec<String>,
}

/// A GPU row of the report: display name, solver, outputs, precision, and
/// whether the normals are packed into 4 bytes
/// ([`Variant::with_packed_normals`](crate::Variant::with_packed_normals)).
pub type GpuVariant = (String, Solver, Vec<Output>, Precision, bool);

/// The GPU variants of the report, with their display names.
pub fn gpu_variants() -> Vec<GpuVariant> {
    let nm = vec![Output::Normal, Output::Mask];
    let mut v = vec![(
        "gpu store-only floor".to_string(),
        Solver::StoreOnly,
        nm.clone(),
    )];
    v.push(("gpu robust (default)".into(), Solver::Robust, nm.clone()));
    for k in [1, 2, 3, 4] {
        v.push((
            format!("gpu newton-{k}"),
            Solver::FixedNewton(k),
            nm.clone(),
        ));
    }
    v.push(("gpu closed-form".into(), Solver::ClosedForm, nm.clone()));
    v.push(("gpu f64".into(), Solver::F64, nm.clone()));
    v.push((
        "gpu robust mask-only".into(),
        Solver::Robust,
        vec![Output::Mask],
    ));
    v.push((
        "gpu robust normal-only".into(),
        Solver::Robust,
        vec![Output::Normal],
    ));
    v.push((
        "gpu robust full".into(),
        Solver::Robust,
        Output::ALL.to_vec(),
    ));
    // The floors of the output specialisations: what storing those outputs
    // alone costs. They come first, so every row finds its floor.
    v.insert(
        1,
        (
            "gpu store-only floor, mask".into(),
            Solver::StoreOnly,
            vec![Output::Mask],
        ),
    );
    v.insert(
        2,
        (
            "gpu store-only floor, full".into(),
            Solver::StoreOnly,
            Output::ALL.to_vec(),
        ),
    );
    let mut v: Vec<GpuVariant> = v
        .into_iter()
        .map(|(name, solver, outputs)| (name, solver, outputs, Precision::F32, false))
        .collect();
    add_packed(&mut v, &nm);
    v.push((
        "gpu f64 end to end".into(),
        Solver::Robust,
        nm,
        Precision::F64,
        false,
    ));
    v
}

/// Normals packed into 4 bytes: the floor right after the unpacked floors
/// (its throughput / floor column is then the speedup of packing), and the
/// default solver.
fn add_packed(v: &mut Vec<GpuVariant>, outputs: &[Output]) {
    v.insert(
        3,
        (
            "gpu store-only floor, packed normals".into(),
            Solver::StoreOnly,
            outputs.to_vec(),
            Precision::F32,
            true,
        ),
    );
    v.push((
        "gpu robust, packed normals".into(),
        Solver::Robust,
        outputs.to_vec(),
        Precision::F32,
        true,
    ));
}

pub(crate) fn outputs_name(outputs: &[Output]) -> String {
    outputs
        .iter()
        .map(|o| o.name())
        .collect::<Vec<_>>()
        .join("+")
}
