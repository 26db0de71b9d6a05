//! The two [`BandSolver`]s: [`GpuBands`], the WGSL kernel, and
//! [`CpuBands`], the f64 reference with its optics.

use std::time::{Duration, Instant};

use glam::DVec3;
use rayon::prelude::*;

use crate::error::Result;
use crate::gpu::{GpuSolver, Job};
use crate::grid::Band;
use crate::math::optics::optics;
use crate::math::reference;
use crate::problem::Status;
use crate::shader::variant::{LightKind, Precision, ReceiverKind, Solver, Variant};
use crate::solve::types::{Backend, BandLight, BandResults, BandSolver, SolveTimes, Wanted};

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

/// The f64 reference on all cores ([`crate::math::reference`]), with the world
/// quantities from [`crate::math::optics`].
#[derive(Debug, Clone, Default)]
pub struct CpuBands {
    /// Wall time spent solving.
    pub time: Duration,
    /// Which grid positions it solves at: the f32 kernel's
    /// ([`Band::exact_positions`], so that its maps compare with the f32
    /// GPU's) or the f64 kernel's ([`Band::positions_f64`]). Points are
    /// solved as given either way.
    pub precision: Precision,
}

impl CpuBands {
    /// The CPU solving at the receivers of the `precision` kernel.
    ///
    /// ```
    /// use alhazen::Precision;
    /// let cpu = alhazen::solve::CpuBands::at(Precision::F64);
    /// assert_eq!(cpu.precision, Precision::F64);
    /// ```
    pub fn at(precision: Precision) -> CpuBands {
        CpuBands {
            precision,
            ..Default::default()
        }
    }
}

impl BandSolver for CpuBands {
    fn solve_band(
        &mut self,
        band: &Band,
        light: &BandLight,
        wanted: Wanted,
    ) -> Result<BandResults> {
        let start = Instant::now();
        // Points are solved as given, without a copy.
        let grid;
        let local: &[DVec3] = match (band.kind, self.precision) {
            (ReceiverKind::Points, _) => &band.points,
            (_, Precision::F32) => {
                grid = band.exact_positions();
                &grid
            }
            (_, Precision::F64) => {
                grid = band.positions_f64();
                &grid
            }
        };
        let refl = reference::reflection_points(local, &light.light);
        let mut r = BandResults {
            status: refl.par_iter().map(|x| x.status).collect(),
            ..Default::default()
        };
        if wanted.normal {
            r.normal = refl.par_iter().map(|x| x.normal).collect();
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
