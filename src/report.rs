//! Error against run time: every way of solving the problem in this crate
//! gets a row, timed the same way on the same receivers, and a point on one
//! chart. This is what `alhazen report` runs.
//!
//! Timing: one warm-up run, then the median (with min and max) of at least
//! [`MIN_RUNS`] runs. GPU kernel time comes from timestamp queries around
//! the compute pass; wall time includes buffer creation, upload and
//! readback; pipeline compile time is reported apart. Receivers generated in
//! the shader (grid) and read from a buffer (points) are separate rows. The
//! store-only kernel writes the same outputs and solves nothing: it is the
//! floor on this adapter, and every GPU row is also given as a ratio to it.
//!
//! Error: every variant against the CPU f64 reference, on the same f32
//! receivers, for the report scene's grid and (when given) the stress suite.

use std::path::Path;
use std::time::{Duration, Instant};

use glam::{DVec3, Vec3};
use serde::Serialize;

use crate::baseline::roots_baseline;
use crate::compare::{Comparison, ErrorStats};
use crate::error::Result;
use crate::gpu::{GpuSolver, Job};
use crate::io::write_atomic;
use crate::kernel::{KernelParams, LightKind, Output, ReceiverKind, Solver, Variant};
use crate::maps::Grid;
use crate::plot::{LogLogChart, PALETTE, Series, SeriesStyle};
use crate::reference::{self, Reflection};
use crate::scene::{LocalLight, ReceiverSpec, Scene, Setup, Status};

/// Timed runs per row, after one warm-up run.
pub const MIN_RUNS: usize = 5;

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
}

impl ReportOptions {
    /// The full report: sizes 64² … 4096².
    pub fn full() -> ReportOptions {
        ReportOptions {
            sizes: vec![64, 256, 1024, 4096],
            runs: 7,
            error_size: 1024,
            max_serial_receivers: usize::MAX,
        }
    }

    /// `--quick`: under a minute on lavapipe.
    pub fn quick() -> ReportOptions {
        ReportOptions {
            sizes: vec![64, 256, 512],
            runs: MIN_RUNS,
            error_size: 256,
            max_serial_receivers: 1 << 18,
        }
    }
}

/// Median, min and max of repeated measurements, in milliseconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Timing {
    /// Median.
    pub median_ms: f64,
    /// Fastest run.
    pub min_ms: f64,
    /// Slowest run.
    pub max_ms: f64,
}

impl Timing {
    fn from(durations: &[Duration]) -> Timing {
        let mut ms: Vec<f64> = durations.iter().map(|d| d.as_secs_f64() * 1e3).collect();
        ms.sort_by(f64::total_cmp);
        Timing {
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
    pub kernel: Option<Timing>,
    /// Wall time of the whole run.
    pub wall: Timing,
    /// Median time per receiver in ns: kernel time for GPU rows, wall for CPU.
    pub ns_per_receiver: f64,
    /// Store-only time for the same outputs and receivers / this row's
    /// time (GPU rows; 1 = as fast as the floor).
    pub throughput_vs_floor: Option<f64>,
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
    /// Error rows.
    pub errors: Vec<ErrorRow>,
    /// Targets at the largest size.
    pub targets: Vec<Target>,
    /// Variants the adapter cannot run.
    pub not_available: Vec<String>,
}

/// The report's workload: the built-in default scene's environment map
/// (directions at 6 radii around the ball, its lamp), at `width × height`.
#[derive(Debug, Clone)]
pub struct Workload {
    /// The sphere and the light.
    pub setup: Setup,
    /// Kernel parameters of the whole grid as one dispatch.
    pub params: KernelParams,
    /// The environment grid's table (binding 1).
    pub table: Vec<[f32; 2]>,
    /// The same receivers as sphere-local f32 points, bit for bit
    /// ([`crate::maps::receiver_position`]), for points rows and the CPU.
    pub points: Vec<Vec3>,
}

impl Workload {
    /// The default scene's environment map at `width × height`.
    pub fn default_scene(width: u32, height: u32) -> Result<Workload> {
        let mut scene = Scene::default_scene()?;
        let spec = scene
            .receivers
            .iter_mut()
            .find_map(|r| match r {
                ReceiverSpec::Environment(e) => Some(e),
                _ => None,
            })
            .ok_or_else(|| {
                crate::Error::InvalidInput("default scene has no environment map".into())
            })?;
        spec.resolution = [width, height];
        let spec = spec.clone();
        let lit = scene
            .setups()?
            .into_iter()
            .next()
            .ok_or_else(|| crate::Error::InvalidInput("default scene has no light".into()))?;
        let grid = Grid::environment(&spec, &scene.sphere);
        let band = grid.band(0..height);
        let light = lit.setup.local_light()?;
        let mut params = band.params(&light, &scene.sphere, lit.intensity);
        params.count = width * height;
        Ok(Workload {
            setup: lit.setup,
            params,
            points: band.positions(),
            table: band.table,
        })
    }

    /// Number of receivers.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when there are no receivers.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

fn median_of<T>(runs: usize, mut f: impl FnMut() -> Result<T>) -> Result<(Vec<Duration>, T)> {
    let mut last = f()?; // warm-up
    let mut times = Vec::with_capacity(runs);
    for _ in 0..runs.max(MIN_RUNS) {
        let start = Instant::now();
        last = f()?;
        times.push(start.elapsed());
    }
    Ok((times, last))
}

fn reference_pairs(results: &[Reflection]) -> Vec<(DVec3, Status)> {
    results.iter().map(|r| (r.normal, r.status)).collect()
}

/// The GPU variants of the report, with their display names.
pub fn gpu_variants() -> Vec<(String, Solver, Vec<Output>)> {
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
    v.push(("gpu f64".into(), Solver::F64, nm));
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
    v
}

fn outputs_name(outputs: &[Output]) -> String {
    outputs
        .iter()
        .map(|o| o.name())
        .collect::<Vec<_>>()
        .join("+")
}

/// Runs the report: timing rows for every variant and size, error rows for
/// every variant on the error workload and on `stress` (sphere-local f32
/// receivers with their lights, if given). `progress` gets one line per row.
pub fn run_report(
    gpu: &mut GpuSolver,
    options: &ReportOptions,
    stress: &[(Vec<Vec3>, LocalLight)],
    mut progress: impl FnMut(&str),
) -> Result<Report> {
    let light = Workload::default_scene(2, 1)?.setup.local_light()?;
    let has_f64 = gpu
        .context
        .device
        .features()
        .contains(wgpu::Features::SHADER_F64);
    let mut not_available = Vec::new();
    if !has_f64 {
        not_available.push("gpu f64: adapter lacks SHADER_F64".to_string());
    }
    let variants: Vec<_> = gpu_variants()
        .into_iter()
        .filter(|(_, s, _)| has_f64 || *s != Solver::F64)
        .collect();
    let mut timing = Vec::new();
    for &size in &options.sizes {
        let Workload {
            params,
            table,
            points,
            ..
        } = Workload::default_scene(size, size)?;
        let packed: Vec<[f32; 4]> = points.iter().map(|p| [p.x, p.y, p.z, 0.0]).collect();
        let local: Vec<DVec3> = points.iter().map(|p| p.as_dvec3()).collect();
        let count = points.len();
        // Every configuration is compiled and warmed up first; then the
        // timed runs go round all configurations in turn, so that a slow
        // spell of the machine affects every row alike, not one row.
        let mut configs = Vec::new();
        for (name, solver, outputs) in &variants {
            for kind in [ReceiverKind::EnvGrid, ReceiverKind::Points] {
                let variant = Variant::new(kind, outputs)?
                    .with_light(LightKind::Point)
                    .with_solver(*solver);
                let compile = gpu.kernel(&variant)?.1;
                configs.push((name, *solver, outputs, kind, variant, compile));
            }
        }
        let job_for = |kind: ReceiverKind| Job {
            params,
            total: count as u64,
            receivers: (kind == ReceiverKind::Points).then_some(&packed[..]),
            table: (kind == ReceiverKind::EnvGrid).then_some(&table[..]),
        };
        for config in &configs {
            gpu.run(&config.4, &job_for(config.3), |_| Ok(()))?;
        }
        let mut walls = vec![Vec::new(); configs.len()];
        let mut kernels = vec![Vec::new(); configs.len()];
        for _ in 0..options.runs.max(MIN_RUNS) {
            for (i, config) in configs.iter().enumerate() {
                let start = Instant::now();
                let stats = gpu.run(&config.4, &job_for(config.3), |_| Ok(()))?;
                walls[i].push(start.elapsed());
                kernels[i].extend(stats.kernel_time);
            }
        }
        // Store-only time per (outputs, receivers): each row's floor.
        let mut floor: Vec<(String, usize, f64)> = Vec::new();
        for (i, (name, solver, outputs, kind, _, compile)) in configs.iter().enumerate() {
            let ri = usize::from(*kind == ReceiverKind::Points);
            let outputs_key = outputs_name(outputs);
            let kernel = (!kernels[i].is_empty()).then(|| Timing::from(&kernels[i]));
            let wall = Timing::from(&walls[i]);
            let basis = kernel.map_or(wall.median_ms, |k| k.median_ms);
            if *solver == Solver::StoreOnly {
                floor.push((outputs_key.clone(), ri, basis));
            }
            let floor_time = floor
                .iter()
                .find(|(o, r, _)| *o == outputs_key && *r == ri)
                .map(|f| f.2);
            let row = TimingRow {
                name: name.to_string(),
                receivers: if ri == 1 { "points" } else { "grid" }.into(),
                outputs: outputs_name(outputs),
                size,
                count,
                compile_ms: compile.map(|d| d.as_secs_f64() * 1e3),
                kernel,
                wall,
                ns_per_receiver: basis * 1e6 / count as f64,
                throughput_vs_floor: floor_time.map(|f| f / basis),
            };
            progress(&format!(
                "{:<26} {:<6} {:>5}²  {:>9.3} ms  {:>7.2} ns/receiver",
                row.name, row.receivers, size, basis, row.ns_per_receiver
            ));
            timing.push(row);
        }
        type CpuRow<'a> = (&'a str, Box<dyn Fn() -> Vec<Reflection> + 'a>);
        let cpu_rows: Vec<CpuRow> = vec![
            (
                "cpu f64 reference 1 thread",
                Box::new(|| reference::reflection_points_serial(&local, &light)),
            ),
            (
                "cpu f64 reference rayon",
                Box::new(|| reference::reflection_points(&local, &light)),
            ),
            (
                "cpu roots baseline rayon",
                Box::new(|| roots_baseline(&local, &light)),
            ),
        ];
        for (name, f) in cpu_rows {
            if name.contains("1 thread") && count > options.max_serial_receivers {
                continue;
            }
            let (walls, _) = median_of(options.runs, || Ok(f()))?;
            let wall = Timing::from(&walls);
            progress(&format!(
                "{name:<26} points {size:>5}²  {:>9.3} ms  {:>7.2} ns/receiver",
                wall.median_ms,
                wall.median_ms * 1e6 / count as f64
            ));
            timing.push(TimingRow {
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
    }

    // Errors, on the same f32 receivers for every variant.
    let mut errors = Vec::new();
    let points = Workload::default_scene(options.error_size, options.error_size)?.points;
    let mut workloads: Vec<(String, Vec<Vec3>, LocalLight)> = vec![(
        format!("default scene grid {}²", options.error_size),
        points,
        light,
    )];
    for (i, (pts, l)) in stress.iter().enumerate() {
        workloads.push((format!("stress {i}"), pts.clone(), *l));
    }
    let mut stress_acc: Vec<(String, Vec<f64>, usize)> = Vec::new();
    for (wname, pts, wlight) in &workloads {
        let local: Vec<DVec3> = pts.iter().map(|p| p.as_dvec3()).collect();
        let reference = reference_pairs(&reference::reflection_points(&local, wlight));
        let mut rows: Vec<(String, Comparison)> = Vec::new();
        for (name, solver, outputs) in &variants {
            if *solver == Solver::StoreOnly
                || !outputs.contains(&Output::Normal)
                || outputs.len() != 2
            {
                continue;
            }
            let result = crate::stress::gpu_solve_with(gpu, &local, wlight, *solver)?;
            rows.push((name.clone(), Comparison::new(&result, &reference)));
        }
        if !wlight.is_directional() {
            let baseline = reference_pairs(&roots_baseline(&local, wlight));
            rows.push((
                "cpu roots baseline rayon".into(),
                Comparison::new(&baseline, &reference),
            ));
        }
        for (name, cmp) in rows {
            if wname.starts_with("stress") {
                // Pool the stress workloads into one row per variant.
                let lit: Vec<f64> = cmp
                    .per_receiver
                    .iter()
                    .copied()
                    .filter(|e| !e.is_nan())
                    .collect();
                match stress_acc.iter_mut().find(|(n, _, _)| *n == name) {
                    Some(entry) => {
                        entry.1.extend(lit);
                        entry.2 += cmp.status_mismatches;
                    }
                    None => stress_acc.push((name, lit, cmp.status_mismatches)),
                }
            } else {
                progress(&format!(
                    "{name:<26} {wname}: max {:.2e} rad",
                    cmp.error.max
                ));
                errors.push(ErrorRow {
                    name,
                    workload: wname.clone(),
                    error: cmp.error,
                    status_mismatches: cmp.status_mismatches,
                });
            }
        }
    }
    for (name, values, mismatches) in stress_acc {
        errors.push(ErrorRow {
            name,
            workload: "stress suite".into(),
            error: ErrorStats::from_values(&values),
            status_mismatches: mismatches,
        });
    }

    let targets = targets(&timing);
    Ok(Report {
        date: utc_now(),
        adapter: gpu.context.describe(),
        cpu_threads: rayon::current_num_threads(),
        scene: "the built-in default scene's environment map (square grids), its lamp".into(),
        timing,
        errors,
        targets,
        not_available,
    })
}

fn targets(timing: &[TimingRow]) -> Vec<Target> {
    let Some(size) = timing.iter().map(|r| r.size).max() else {
        return Vec::new();
    };
    let find = |name: &str, receivers: &str| {
        timing
            .iter()
            .find(|r| r.size == size && r.name == name && r.receivers == receivers)
    };
    let mut out = Vec::new();
    let mut push = |description: String, measured: f64, required: f64| {
        out.push(Target {
            description,
            measured,
            required,
            met: measured >= required,
        })
    };
    if let Some(robust) = find("gpu robust (default)", "grid") {
        if let Some(r) = robust.throughput_vs_floor {
            push(
                format!("{size}² grid: default kernel throughput / store-only floor"),
                r,
                0.4,
            );
        }
        for (name, required) in [
            ("cpu f64 reference rayon", 5.0),
            ("cpu roots baseline rayon", 10.0),
        ] {
            if let Some(cpu) = find(name, "points") {
                let gpu_kernel = robust.kernel.map_or(robust.wall.median_ms, |k| k.median_ms);
                push(
                    format!("{size}²: {name} wall / default GPU kernel time"),
                    cpu.wall.median_ms / gpu_kernel,
                    required,
                );
                push(
                    format!("{size}²: {name} wall / default GPU wall time (upload + readback)"),
                    cpu.wall.median_ms / robust.wall.median_ms,
                    required,
                );
            }
        }
    }
    if let (Some(mask), Some(full)) = (
        find("gpu robust mask-only", "grid"),
        find("gpu robust full", "grid"),
    ) {
        let t = |r: &TimingRow| r.kernel.map_or(r.wall.median_ms, |k| k.median_ms);
        push(
            format!("{size}² grid: full / mask-only kernel time"),
            t(full) / t(mask),
            3.0,
        );
    }
    out
}

/// The current UTC time as `YYYY-MM-DD HH:MM UTC`, from the system clock.
pub fn utc_now() -> String {
    let now = std::time::SystemTime::now();
    let secs = now
        .duration_since(std::time::SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let of_day = secs % 86_400;
    format!(
        "{} {:02}:{:02} UTC",
        utc_date(now),
        of_day / 3600,
        (of_day % 3600) / 60
    )
}

/// YYYY-MM-DD (UTC) of a time, without a calendar dependency.
pub fn utc_date(t: std::time::SystemTime) -> String {
    let days = t
        .duration_since(std::time::SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() / 86_400) as i64;
    // Howard Hinnant's civil_from_days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}-{month:02}-{day:02}")
}

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("–".into(), |v| format!("{v:.digits$}"))
}

impl Report {
    /// The report as Markdown tables.
    pub fn to_markdown(&self) -> String {
        let mut md = String::new();
        md.push_str(&format!(
            "Measured {} on **{}**, {} CPU threads. Scene: {}.\n\n",
            self.date, self.adapter, self.cpu_threads, self.scene
        ));
        md.push_str("| variant | receivers | outputs | size | receivers n | compile ms | kernel ms (median [min, max]) | wall ms (median [min, max]) | ns / receiver | throughput / floor |\n");
        md.push_str("|---|---|---|---|---|---|---|---|---|---|\n");
        for r in &self.timing {
            let kernel = r.kernel.map_or("–".into(), |k| {
                format!("{:.3} [{:.3}, {:.3}]", k.median_ms, k.min_ms, k.max_ms)
            });
            md.push_str(&format!(
                "| {} | {} | {} | {}² | {} | {} | {} | {:.3} [{:.3}, {:.3}] | {:.2} | {} |\n",
                r.name,
                r.receivers,
                r.outputs,
                r.size,
                r.count,
                fmt_opt(r.compile_ms, 1),
                kernel,
                r.wall.median_ms,
                r.wall.min_ms,
                r.wall.max_ms,
                r.ns_per_receiver,
                fmt_opt(r.throughput_vs_floor, 2),
            ));
        }
        md.push_str("\n| variant | workload | max error (rad) | p99 | median | status mismatches |\n|---|---|---|---|---|---|\n");
        for e in &self.errors {
            md.push_str(&format!(
                "| {} | {} | {:.2e} | {:.2e} | {:.2e} | {} |\n",
                e.name, e.workload, e.error.max, e.error.p99, e.error.median, e.status_mismatches
            ));
        }
        md.push_str("\n| target | measured | required | met |\n|---|---|---|---|\n");
        for t in &self.targets {
            md.push_str(&format!(
                "| {} | {:.2}× | {:.1}× | {} |\n",
                t.description,
                t.measured,
                t.required,
                if t.met { "yes" } else { "**no**" }
            ));
        }
        for n in &self.not_available {
            md.push_str(&format!("\nNot available: {n}\n"));
        }
        md
    }

    /// The error-against-time chart: one point per variant and size (grid
    /// rows, max error on the default scene grid), the Pareto front joined.
    pub fn chart(&self) -> LogLogChart {
        // The reference has zero error against itself; draw it at this floor.
        const REFERENCE_ERROR_FLOOR: f64 = 1e-16;
        let error_of = |name: &str| {
            if name.starts_with("cpu f64 reference") {
                return Some(REFERENCE_ERROR_FLOOR);
            }
            self.errors
                .iter()
                .find(|e| e.name == name && e.workload.starts_with("default scene grid"))
                .map(|e| e.error.max.max(REFERENCE_ERROR_FLOOR))
        };
        let mut names: Vec<&str> = Vec::new();
        for r in &self.timing {
            if !names.contains(&r.name.as_str()) {
                names.push(&r.name);
            }
        }
        let mut all = Vec::new();
        let mut series = Vec::new();
        for name in &names {
            let Some(err) = error_of(name) else { continue };
            let points: Vec<(f64, f64)> = self
                .timing
                .iter()
                .filter(|r| r.name == *name && (r.receivers == "grid" || r.name.starts_with("cpu")))
                .map(|r| (r.ns_per_receiver, err))
                .collect();
            all.extend(points.iter().copied());
            series.push(Series {
                name: name.to_string(),
                colour: PALETTE[series.len() % PALETTE.len()],
                points,
                style: SeriesStyle::Markers,
            });
        }
        let mut front: Vec<(f64, f64)> = all
            .iter()
            .copied()
            .filter(|&(t, e)| {
                !all.iter()
                    .any(|&(t2, e2)| (t2 <= t && e2 < e) || (t2 < t && e2 <= e))
            })
            .collect();
        front.sort_by(|a, b| a.0.total_cmp(&b.0));
        series.push(Series {
            name: "Pareto front".into(),
            colour: [0, 0, 0],
            points: front,
            style: SeriesStyle::Line,
        });
        LogLogChart {
            title: "Error against run time".into(),
            subtitle: format!(
                "{} - {} (reference drawn at 1e-16)",
                self.adapter, self.date
            ),
            x_label: "time per receiver (ns; GPU kernel time, CPU wall time)".into(),
            y_label: "max angular error (rad)".into(),
            series,
        }
    }

    /// Writes `report.md`, `report.json` and `error_vs_time.png` into `dir`.
    pub fn write(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|source| crate::Error::Write {
            path: dir.to_path_buf(),
            source,
        })?;
        let md = self.to_markdown();
        write_atomic(&dir.join("report.md"), |w| {
            std::io::Write::write_all(w, md.as_bytes())
        })?;
        let json = serde_json::to_string_pretty(self).map_err(|e| crate::Error::Write {
            path: dir.join("report.json"),
            source: std::io::Error::other(e),
        })?;
        write_atomic(&dir.join("report.json"), |w| {
            std::io::Write::write_all(w, json.as_bytes())
        })?;
        self.chart()
            .render(1000, 640)
            .save_png(&dir.join("error_vs_time.png"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, SystemTime};

    #[test]
    fn utc_date_matches_known_days() {
        let at = |secs: u64| utc_date(SystemTime::UNIX_EPOCH + Duration::from_secs(secs));
        assert_eq!(at(0), "1970-01-01");
        assert_eq!(at(951_782_400), "2000-02-29");
        assert_eq!(at(1_796_947_200), "2026-12-11");
    }
}
