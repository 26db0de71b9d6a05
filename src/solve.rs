//! Solving receivers on the GPU or the CPU through one interface.
//!
//! [`BandSolver`] solves one [`Band`] (whole rows of a grid, or a chunk of
//! points) for one light; [`GpuBands`] runs the WGSL kernel and
//! [`CpuBands`] the f64 reference with its optics. `alhazen solve`
//! ([`solve`]), the maps, the stress suite and the report all go through it.

use std::time::{Duration, Instant};

use glam::DVec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::gpu::{GpuSolver, Job};
use crate::grid::Band;
use crate::io::Normals;
use crate::math::optics::optics;
use crate::math::reference::{self, Reflection};
use crate::problem::{BeyondF32, LocalLight, Setup, Sphere, Status, StatusCounts, local_f32};
use crate::shader::variant::{LightKind, Output, Precision, ReceiverKind, Solver, Variant};

/// Where to solve.
///
/// ```
/// use alhazen::Backend;
/// assert_eq!("auto".parse::<Backend>().unwrap(), Backend::Auto);
/// assert_eq!(Backend::Cpu.name(), "cpu");
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Backend {
    /// The WGSL kernel in f32 on a GPU adapter (Vulkan unless ALHAZEN_BACKEND says otherwise).
    #[default]
    Gpu,
    /// The f64 reference on all CPU cores.
    Cpu,
    /// The GPU if an adapter opens, else the CPU with a warning.
    Auto,
}

impl Backend {
    /// Every backend.
    pub const ALL: [Backend; 3] = [Backend::Gpu, Backend::Cpu, Backend::Auto];

    /// The name, as on the command line and in scene files.
    pub fn name(self) -> &'static str {
        match self {
            Backend::Gpu => "gpu",
            Backend::Cpu => "cpu",
            Backend::Auto => "auto",
        }
    }
}

impl std::str::FromStr for Backend {
    type Err = String;

    fn from_str(s: &str) -> Result<Backend, String> {
        Backend::ALL
            .into_iter()
            .find(|b| b.name() == s)
            .ok_or_else(|| format!("unknown backend '{s}': gpu, cpu or auto"))
    }
}

/// Which per-receiver quantities a band solve computes besides the status.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Wanted {
    /// The unit normal N.
    pub normal: bool,
    /// The world reflection point.
    pub point: bool,
    /// The path length.
    pub path_length: bool,
    /// cos θ.
    pub incidence: bool,
    /// The reflected irradiance.
    pub irradiance: bool,
}

impl Wanted {
    /// True when a world quantity is wanted.
    pub fn world(&self) -> bool {
        self.point || self.path_length || self.incidence || self.irradiance
    }

    /// The kernel outputs: the mask, and every wanted quantity.
    pub fn outputs(&self) -> Vec<Output> {
        [
            (true, Output::Mask),
            (self.normal, Output::Normal),
            (self.point, Output::Point),
            (self.path_length, Output::PathLength),
            (self.incidence, Output::Incidence),
            (self.irradiance, Output::Irradiance),
        ]
        .into_iter()
        .filter_map(|(on, o)| on.then_some(o))
        .collect()
    }
}

/// One light of a band solve, sphere-local, with the world sphere (for the
/// world outputs) and its intensity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BandLight {
    /// The light, sphere-local.
    pub light: LocalLight,
    /// The world sphere.
    pub sphere: Sphere,
    /// Point light: intensity; directional: beam irradiance.
    pub intensity: f64,
}

/// Results of one band for one light, in f64 (an f32 GPU value widens
/// exactly). Vectors of quantities not wanted are empty.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BandResults {
    /// Status of each receiver.
    pub status: Vec<Status>,
    /// Unit normal N, NaN unless lit.
    pub normal: Vec<DVec3>,
    /// World reflection point, NaN unless lit.
    pub point: Vec<DVec3>,
    /// World path length, NaN unless lit.
    pub path_length: Vec<f64>,
    /// cos θ, NaN unless lit.
    pub cos_incidence: Vec<f64>,
    /// Irradiance normal to the ray, 0 unless lit.
    pub irradiance: Vec<f64>,
}

/// Solves bands of receivers for one light at a time.
pub trait BandSolver {
    /// Statuses, and the `wanted` quantities, of every receiver of `band`.
    fn solve_band(&mut self, band: &Band, light: &BandLight, wanted: Wanted)
    -> Result<BandResults>;

    /// The backend this is: [`Backend::Gpu`] or [`Backend::Cpu`].
    fn backend(&self) -> Backend;

    /// The GPU adapter, for the GPU.
    fn adapter(&self) -> Option<String>;

    /// Where the time of the bands solved so far went.
    fn times(&self) -> SolveTimes;
}

/// The time a [`BandSolver`] spent.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SolveTimes {
    /// GPU time between the kernel passes' timestamps, summed; `None`
    /// without timestamp queries or when the GPU did not run.
    pub kernel: Option<Duration>,
    /// Wall time of the GPU runs: upload, dispatch, wait, readback.
    pub gpu_wall: Duration,
    /// Wall time on the CPU.
    pub cpu: Duration,
}

/// The WGSL kernel on a [`GpuSolver`], with one root finder.
#[derive(Debug)]
pub struct GpuBands<'a> {
    gpu: &'a mut GpuSolver,
    solver: Solver,
    precision: Precision,
    /// GPU time between the kernel passes' timestamps, summed; `None`
    /// without timestamp queries or before any band.
    pub kernel_time: Option<Duration>,
    /// Wall time of the GPU runs: upload, dispatch, wait, readback.
    pub wall_time: Duration,
}

impl<'a> GpuBands<'a> {
    /// Bands on `gpu` with `solver`.
    pub fn new(gpu: &'a mut GpuSolver, solver: Solver) -> GpuBands<'a> {
        GpuBands {
            gpu,
            solver,
            precision: Precision::F32,
            kernel_time: None,
            wall_time: Duration::ZERO,
        }
    }
}

impl GpuBands<'_> {
    /// The same bands in another precision: [`Precision::F64`] runs the
    /// f64 end-to-end kernel (f64 receivers, light and outputs).
    pub fn with_precision(mut self, precision: Precision) -> Self {
        self.precision = precision;
        self
    }
}

impl BandSolver for GpuBands<'_> {
    fn solve_band(
        &mut self,
        band: &Band,
        light: &BandLight,
        wanted: Wanted,
    ) -> Result<BandResults> {
        let variant = Variant::new(band.kind, &wanted.outputs())?
            .with_light(LightKind::of(&light.light))
            .with_solver(self.solver)
            .with_precision(self.precision);
        let points = band.kind == ReceiverKind::Points;
        let (packed, wide) = match self.precision {
            Precision::F32 => (band.packed_points(), Vec::new()),
            Precision::F64 => (Vec::new(), band.packed_points_f64()),
        };
        let job = Job {
            params: band.params(&light.light, &light.sphere, light.intensity),
            total: band.len() as u64,
            receivers: (points && self.precision == Precision::F32).then_some(&packed[..]),
            wide_receivers: (points && self.precision == Precision::F64).then_some(&wide[..]),
            table: (band.kind == ReceiverKind::EnvGrid && self.precision == Precision::F32)
                .then_some(&band.table[..]),
            wide_table: (band.kind == ReceiverKind::EnvGrid && self.precision == Precision::F64)
                .then_some(&band.table_f64[..]),
        };
        let (data, stats) = self.gpu.run_collect(&variant, &job)?;
        self.wall_time += stats.wall_time;
        if let Some(k) = stats.kernel_time {
            *self.kernel_time.get_or_insert(Duration::ZERO) += k;
        }
        if self.precision == Precision::F64 {
            let w = data.wide;
            return Ok(BandResults {
                status: data
                    .mask
                    .iter()
                    .map(|&m| Status::try_from(m))
                    .collect::<Result<_>>()?,
                normal: w
                    .normal
                    .iter()
                    .map(|n| DVec3::new(n[0], n[1], n[2]))
                    .collect(),
                point: w
                    .point
                    .iter()
                    .map(|p| DVec3::new(p[0], p[1], p[2]))
                    .collect(),
                path_length: w.path_length,
                cos_incidence: w.incidence,
                irradiance: w.irradiance,
            });
        }
        let widen = |v: &[f32]| v.iter().map(|&x| f64::from(x)).collect();
        Ok(BandResults {
            status: data.statuses()?,
            normal: data.normals(),
            point: data
                .point
                .iter()
                .map(|p| glam::Vec3::new(p[0], p[1], p[2]).as_dvec3())
                .collect(),
            path_length: widen(&data.path_length),
            cos_incidence: widen(&data.incidence),
            irradiance: widen(&data.irradiance),
        })
    }

    fn backend(&self) -> Backend {
        Backend::Gpu
    }

    fn adapter(&self) -> Option<String> {
        Some(self.gpu.context.describe())
    }

    fn times(&self) -> SolveTimes {
        SolveTimes {
            kernel: self.kernel_time,
            gpu_wall: self.wall_time,
            cpu: Duration::ZERO,
        }
    }
}

/// The f64 reference on all cores ([`crate::reference`]), with the world
/// quantities from [`crate::math::optics`].
#[derive(Debug, Clone, Default)]
pub struct CpuBands {
    /// Wall time spent solving.
    pub time: Duration,
}

impl BandSolver for CpuBands {
    fn solve_band(
        &mut self,
        band: &Band,
        light: &BandLight,
        wanted: Wanted,
    ) -> Result<BandResults> {
        let start = Instant::now();
        let local = band.exact_positions();
        let refl = reference::reflection_points(&local, &light.light);
        let mut r = BandResults {
            status: refl.iter().map(|x| x.status).collect(),
            ..Default::default()
        };
        if wanted.normal {
            r.normal = refl.iter().map(|x| x.normal).collect();
        }
        if wanted.world() {
            let o: Vec<_> = local
                .par_iter()
                .zip(&refl)
                .map(|(&s, x)| optics(s, &light.light, x, &light.sphere, light.intensity))
                .collect();
            let pick = |on: bool, f: &dyn Fn(&crate::math::optics::Optics) -> f64| {
                if on {
                    o.iter().map(f).collect()
                } else {
                    Vec::new()
                }
            };
            if wanted.point {
                r.point = o.iter().map(|x| x.point).collect();
            }
            r.path_length = pick(wanted.path_length, &|x| x.path_length);
            r.cos_incidence = pick(wanted.incidence, &|x| x.cos_incidence);
            r.irradiance = pick(wanted.irradiance, &|x| x.irradiance);
        }
        self.time += start.elapsed();
        Ok(r)
    }

    fn backend(&self) -> Backend {
        Backend::Cpu
    }

    fn adapter(&self) -> Option<String> {
        None
    }

    fn times(&self) -> SolveTimes {
        SolveTimes {
            cpu: self.time,
            ..Default::default()
        }
    }
}

/// The f64 reference at exactly the receivers and the light the kernel
/// solved (for [`Precision::F32`] both rounded to f32; for
/// [`Precision::F64`] the f64 receivers and light), so that a difference
/// from the kernel is the solver's alone: what the error map compares with.
pub fn reference_at_kernel_inputs(
    band: &Band,
    light: &LocalLight,
    precision: Precision,
) -> Vec<Reflection> {
    if precision == Precision::F64 {
        return reference::reflection_points(&band.positions_f64(), light);
    }
    let local: Vec<DVec3> = band.positions().iter().map(|p| p.as_dvec3()).collect();
    reference::reflection_points(&local, &light.rounded_to_f32())
}

/// Normals and statuses of sphere-local receivers for a sphere-local light
/// on any backend: what the stress suite, the report and the tests run.
pub fn solve_local(
    solver: &mut dyn BandSolver,
    local: &[DVec3],
    light: &LocalLight,
) -> Result<Vec<(DVec3, Status)>> {
    let band = Band::points(local.to_vec(), 0);
    let light = BandLight {
        light: *light,
        sphere: Sphere::UNIT,
        intensity: 1.0,
    };
    let wanted = Wanted {
        normal: true,
        ..Default::default()
    };
    let r = solver.solve_band(&band, &light, wanted)?;
    Ok(r.normal.into_iter().zip(r.status).collect())
}

/// World receivers in sphere-local f64, each checked for the f32 kernel's
/// range ([`local_f32`]); the error gives the first row out of range.
pub fn local_points(
    sphere: &Sphere,
    points: &[DVec3],
) -> std::result::Result<Vec<DVec3>, (usize, BeyondF32)> {
    points
        .iter()
        .enumerate()
        .map(|(row, &p)| {
            let local = sphere.to_local(p);
            local_f32(local).map(|_| local).map_err(|e| (row, e))
        })
        .collect()
}

/// Results of [`solve`].
#[derive(Debug, Clone, PartialEq)]
pub struct Solved {
    /// Normals in world orientation, NaN where not lit.
    pub normals: Normals,
    /// Status codes.
    pub status: Vec<u8>,
    /// The backend that actually ran.
    pub backend: Backend,
    /// Time spent solving (upload and readback included for the GPU).
    pub time: Duration,
    /// Adapter description, for the GPU.
    pub adapter: Option<String>,
}

impl Solved {
    /// Receivers per status.
    pub fn counts(&self) -> StatusCounts {
        self.status
            .iter()
            .filter_map(|&s| Status::from_code(s.into()))
            .collect()
    }
}

/// Solves for world-space receivers. `gpu` is used for the GPU backend; for
/// [`Backend::Auto`] a failure to provide it (`None`) falls back to the CPU.
///
/// ```no_run
/// use alhazen::{Backend, Light, Setup, Sphere, gpu::GpuSolver};
/// use glam::DVec3;
/// let setup = Setup::new(Sphere::new(DVec3::new(10.0, 0.0, 0.0), 2.0)?, Light::Point(DVec3::new(10.0, 0.0, 6.0)))?;
/// let mut gpu = GpuSolver::open()?;
/// let solved = alhazen::solve(&setup, &[DVec3::new(14.0, 0.0, 4.0)], Backend::Gpu, Some(&mut gpu))?;
/// assert_eq!(solved.status, [0]);
/// # Ok::<(), alhazen::Error>(())
/// ```
pub fn solve(
    setup: &Setup,
    points: &[DVec3],
    backend: Backend,
    gpu: Option<&mut GpuSolver>,
) -> Result<Solved> {
    solve_with(setup, points, backend, gpu, Solver::default())
}

/// [`solve`] with a chosen GPU solver variant (the CPU always runs the f64 reference).
pub fn solve_with(
    setup: &Setup,
    points: &[DVec3],
    backend: Backend,
    gpu: Option<&mut GpuSolver>,
    solver: Solver,
) -> Result<Solved> {
    solve_in(setup, points, backend, gpu, solver, Precision::F32)
}

/// True when the GPU has `SHADER_F64`, which [`Precision::F64`] needs.
pub fn has_f64(gpu: &GpuSolver) -> bool {
    gpu.context
        .device
        .features()
        .contains(wgpu::Features::SHADER_F64)
}

/// The GPU to use for `precision`: with [`Precision::F64`] an adapter
/// without `SHADER_F64` is an error ([`Error::MissingFeature`], exit code 3)
/// for [`Backend::Gpu`], and for [`Backend::Auto`] is dropped, with the
/// warning to print, so that the CPU runs instead.
pub fn gpu_for_precision(
    gpu: Option<GpuSolver>,
    backend: Backend,
    precision: Precision,
) -> Result<(Option<GpuSolver>, Option<String>)> {
    match gpu {
        Some(g) if precision == Precision::F64 && !has_f64(&g) => {
            let missing = Error::MissingFeature(format!(
                "SHADER_F64, which --precision f64 on the GPU needs ({})",
                g.context.describe()
            ));
            if backend == Backend::Auto {
                Ok((
                    None,
                    Some(format!("{missing}; falling back to the CPU reference")),
                ))
            } else {
                Err(missing)
            }
        }
        gpu => Ok((gpu, None)),
    }
}

/// [`solve_with`] in a chosen precision: [`Precision::F64`] runs the GPU
/// kernel f64 end to end (f64 receivers in, f64 normals out, needs
/// `SHADER_F64`); the CPU is f64 in any case.
pub fn solve_in(
    setup: &Setup,
    points: &[DVec3],
    backend: Backend,
    gpu: Option<&mut GpuSolver>,
    solver: Solver,
    precision: Precision,
) -> Result<Solved> {
    let light = BandLight {
        light: setup.local_light()?,
        sphere: setup.sphere,
        intensity: 1.0,
    };
    let local = local_points(&setup.sphere, points)
        .map_err(|(row, e)| Error::InvalidInput(format!("receiver row {row} {e}")))?;
    let band = Band::points(local, 0);
    let wanted = Wanted {
        normal: true,
        ..Default::default()
    };
    let start = Instant::now();
    let mut solver: Box<dyn BandSolver + '_> = match (backend, gpu) {
        (Backend::Gpu | Backend::Auto, Some(gpu)) => {
            Box::new(GpuBands::new(gpu, solver).with_precision(precision))
        }
        (Backend::Gpu, None) => {
            return Err(Error::NoAdapter {
                backend: "GPU".into(),
            });
        }
        (Backend::Cpu | Backend::Auto, _) => Box::new(CpuBands::default()),
    };
    let r = solver.solve_band(&band, &light, wanted)?;
    let normals = match solver.backend() {
        // Exact: the f32 values the GPU wrote, widened and narrowed again.
        Backend::Gpu if precision == Precision::F32 => {
            Normals::F32(r.normal.iter().map(|n| n.as_vec3().to_array()).collect())
        }
        _ => Normals::F64(r.normal.iter().map(|n| n.to_array()).collect()),
    };
    Ok(Solved {
        normals,
        status: r.status.iter().map(|s| s.code()).collect(),
        backend: solver.backend(),
        time: start.elapsed(),
        adapter: solver.adapter(),
    })
}

/// One summary line: counts per status and time.
pub fn summary_line(solved: &Solved) -> String {
    let c = solved.counts();
    let n = solved.status.len();
    format!(
        "{n} receivers: {} {}, {} {}, {} {} in {:.3} ms ({})",
        c.lit,
        Status::Lit.name(),
        c.shadowed,
        Status::Shadowed.name(),
        c.inside,
        Status::Inside.name(),
        solved.time.as_secs_f64() * 1e3,
        match (&solved.backend, &solved.adapter) {
            (Backend::Gpu, Some(a)) => format!("gpu: {a}"),
            (b, _) => b.name().to_string(),
        }
    )
}
