//! The report's timing rows: every GPU variant on the grid and as points,
//! interleaved, and the CPU solvers.

use std::time::{Duration, Instant};

use glam::DVec3;

use super::types::{GpuVariant, MIN_RUNS, ReportOptions, Spread, TimingRow, outputs_name};
use super::workload::Workload;
use crate::error::Result;
use crate::gpu::{GpuSolver, Job};
use crate::math::baseline::roots_baseline;
use crate::math::eberly;
use crate::math::reference::{self, Reflection};
use crate::problem::LocalLight;
use crate::shader::variant::{LightKind, Output, Precision, ReceiverKind, Solver, Variant};

/// One timed GPU configuration.
struct Config<'a> {
    name: &'a str,
    precision: Precision,
    solver: Solver,
    outputs: &'a [Output],
    kind: ReceiverKind,
    variant: Variant,
    compile: Option<Duration>,
}

/// The kernel and wall times of every configuration over interleaved runs.
fn timed_runs<'j>(
    gpu: &mut GpuSolver,
    configs: &[Config<'_>],
    runs: usize,
    job_for: &dyn Fn(ReceiverKind, Precision) -> Job<'j>,
) -> Result<Vec<(Vec<Duration>, Vec<Duration>)>> {
    for c in configs {
        gpu.run(&c.variant, &job_for(c.kind, c.precision), |_| Ok(()))?;
    }
    let mut times = vec![(Vec::new(), Vec::new()); configs.len()];
    for _ in 0..runs.max(MIN_RUNS) {
        for (c, (walls, kernels)) in configs.iter().zip(&mut times) {
            let start = Instant::now();
            let stats = gpu.run(&c.variant, &job_for(c.kind, c.precision), |_| Ok(()))?;
            walls.push(start.elapsed());
            kernels.extend(stats.kernel_time);
        }
    }
    Ok(times)
}

/// Every variant compiled, on the grid and as points.
fn configs<'a>(gpu: &mut GpuSolver, variants: &'a [GpuVariant]) -> Result<Vec<Config<'a>>> {
    let mut configs = Vec::new();
    for (name, solver, outputs, precision, packed) in variants {
        for kind in [ReceiverKind::EnvGrid, ReceiverKind::Points] {
            let mut variant = Variant::new(kind, outputs)?
                .with_light(LightKind::Point)
                .with_solver(*solver)
                .with_precision(*precision);
            if *packed {
                variant = variant.with_packed_normals();
            }
            let compile = gpu.kernel(&variant)?.1;
            configs.push(Config {
                name,
                precision: *precision,
                solver: *solver,
                outputs,
                kind,
                variant,
                compile,
            });
        }
    }
    Ok(configs)
}

/// Every GPU variant at one grid size, on the grid and as points.
///
/// Every configuration is compiled and warmed up first; then the timed runs
/// go round all configurations in turn, so that a slow spell of the machine
/// affects every row alike, not one row.
pub(super) fn gpu_rows(
    gpu: &mut GpuSolver,
    options: &ReportOptions,
    variants: &[GpuVariant],
    size: u32,
    progress: &mut dyn FnMut(&str),
) -> Result<Vec<TimingRow>> {
    let w = Workload::default_scene(size, size)?;
    let packed: Vec<[f32; 4]> = w.points.iter().map(|p| [p.x, p.y, p.z, 0.0]).collect();
    // The f64 end-to-end rows read the same receivers as f64.
    let wide: Vec<[f64; 4]> = w
        .points
        .iter()
        .map(|p| p.as_dvec3().extend(0.0).to_array())
        .collect();
    let count = w.points.len();
    let configs = configs(gpu, variants)?;
    let job_for = |kind: ReceiverKind, precision: Precision| Job {
        params: w.params,
        total: count as u64,
        receivers: (kind == ReceiverKind::Points && precision == Precision::F32)
            .then_some(&packed[..]),
        wide_receivers: (kind == ReceiverKind::Points && precision == Precision::F64)
            .then_some(&wide[..]),
        table: (kind == ReceiverKind::EnvGrid && precision == Precision::F32)
            .then_some(&w.table[..]),
        wide_table: (kind == ReceiverKind::EnvGrid && precision == Precision::F64)
            .then_some(&w.table_f64[..]),
    };
    let times = timed_runs(gpu, &configs, options.runs, &job_for)?;
    // Store-only time per (outputs, receivers): each row's floor.
    let mut floor: Vec<(String, ReceiverKind, f64)> = Vec::new();
    let mut rows = Vec::new();
    for (c, (walls, kernels)) in configs.iter().zip(&times) {
        let outputs_key = outputs_name(c.outputs);
        let kernel = (!kernels.is_empty()).then(|| Spread::from(kernels));
        let wall = Spread::from(walls);
        let basis = kernel.map_or(wall.median_ms, |k| k.median_ms);
        if c.solver == Solver::StoreOnly {
            floor.push((outputs_key.clone(), c.kind, basis));
        }
        let floor_time = floor
            .iter()
            .find(|(o, k, _)| *o == outputs_key && *k == c.kind)
            .map(|f| f.2);
        let row = TimingRow {
            name: c.name.to_string(),
            receivers: if c.kind == ReceiverKind::Points {
                "points"
            } else {
                "grid"
            }
            .into(),
            outputs: outputs_key,
            size,
            count,
            compile_ms: c.compile.map(|d| d.as_secs_f64() * 1e3),
            kernel,
            wall,
            ns_per_receiver: basis * 1e6 / count as f64,
            throughput_vs_floor: floor_time.map(|f| f / basis),
        };
        progress(&format!(
            "{:<26} {:<6} {:>5}²  {:>9.3} ms  {:>7.2} ns/receiver",
            row.name, row.receivers, size, basis, row.ns_per_receiver
        ));
        rows.push(row);
    }
    Ok(rows)
}

/// A warm-up run of each, then `runs` rounds (at least [`MIN_RUNS`]) that
/// time each function in turn, so that a slow spell of a shared machine
/// affects every row alike: the wall times of each.
fn interleaved_wall_times<T>(runs: usize, fs: &[&dyn Fn() -> T]) -> Vec<Vec<Duration>> {
    for f in fs {
        std::hint::black_box(f());
    }
    let mut times = vec![Vec::new(); fs.len()];
    for _ in 0..runs.max(MIN_RUNS) {
        for (f, t) in fs.iter().zip(&mut times) {
            let start = Instant::now();
            std::hint::black_box(f());
            t.push(start.elapsed());
        }
    }
    times
}

/// The CPU rows at grid side `size`: the single-thread row is left out
/// above `options.max_serial_receivers`.
pub(super) fn cpu_row_count(options: &ReportOptions, size: u32) -> usize {
    let count = size as usize * size as usize;
    if count > options.max_serial_receivers {
        3
    } else {
        4
    }
}

/// The CPU solvers at one grid size: the fast CPU backend (the f64 twin of
/// the kernel, which is also the reference and what `--backend cpu` runs)
/// on one thread and on all cores, Eberly's quartic, and the `roots`
/// baseline.
pub(super) fn cpu_rows(
    options: &ReportOptions,
    size: u32,
    light: &LocalLight,
    progress: &mut dyn FnMut(&str),
) -> Result<Vec<TimingRow>> {
    let points = Workload::default_scene(size, size)?.points;
    let local: Vec<DVec3> = points.iter().map(|p| p.as_dvec3()).collect();
    let count = local.len();
    type CpuRow<'a> = (&'a str, Box<dyn Fn() -> Vec<Reflection> + 'a>);
    let cpu_rows: Vec<CpuRow> = vec![
        (
            "cpu f64 fast 1 thread",
            Box::new(|| reference::reflection_points_serial(&local, light)),
        ),
        (
            "cpu f64 fast rayon",
            Box::new(|| reference::reflection_points(&local, light)),
        ),
        (
            "cpu f64 eberly quartic rayon",
            Box::new(|| eberly::reflection_points(&local, light)),
        ),
        (
            "cpu roots baseline rayon",
            Box::new(|| roots_baseline(&local, light)),
        ),
    ];
    let cpu_rows: Vec<CpuRow> = cpu_rows
        .into_iter()
        .filter(|(name, _)| !(name.contains("1 thread") && count > options.max_serial_receivers))
        .collect();
    let fs: Vec<&dyn Fn() -> Vec<Reflection>> = cpu_rows.iter().map(|(_, f)| f.as_ref()).collect();
    let times = interleaved_wall_times(options.runs, &fs);
    let mut rows = Vec::new();
    for ((name, _), walls) in cpu_rows.iter().zip(&times) {
        let name = *name;
        let wall = Spread::from(walls);
        progress(&format!(
            "{name:<26} points {size:>5}²  {:>9.3} ms  {:>7.2} ns/receiver",
            wall.median_ms,
            wall.median_ms * 1e6 / count as f64
        ));
        rows.push(TimingRow {
            name: name.into(),
            receivers: "points".into(),
            outputs: "normal+mask".into(),
            size,
            count,
            compile_ms: None,
            kernel: None,
            wall,
            ns_per_receiver: wall.median_ms * 1e6 / count as f64,
            throughput_vs_floor: None,
        });
    }
    Ok(rows)
}
