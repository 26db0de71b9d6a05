//! The two [`BandSolver`]s: [`GpuBands`], the WGSL kernel, and
//! [`CpuBands`], the f64 reference with its optics.

use std::time::{Duration, Instant};

use glam::DVec3;
use rayon::prelude::*;

use crate::error::Result;
use crate::gpu::GpuSolver;
use crate::gpu::packed::decode_normal;
use crate::gpu::params::local_f32x4;
use crate::gpu::runner::{TileBytes, UploadRows};
use crate::grid::Band;
use crate::math::optics::optics;
use crate::math::reference;
use crate::problem::{Status, local_f64};
use crate::shader::variant::{LightKind, Output, Precision, ReceiverKind, Solver, Variant};
use crate::solve::types::{Backend, BandLight, BandResults, BandSolver, SolveTimes, Wanted};

/// The WGSL kernel on a [`GpuSolver`], with one root finder.
#[derive(Debug)]
pub struct GpuBands<'a> {
    gpu: &'a mut GpuSolver,
    solver: Solver,
    precision: Precision,
    packed_normals: bool,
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
            packed_normals: false,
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

    /// The same bands with normals packed into 4 bytes
    /// ([`Variant::with_packed_normals`]), decoded on the host (NaN where
    /// the receiver is not lit, as unpacked normals are). The f32 kernel
    /// only: an f64 variant with packed normals is refused when it runs.
    pub fn with_packed_normals(mut self) -> Self {
        self.packed_normals = true;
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
        let mut variant = Variant::new(band.kind, &wanted.outputs())?
            .with_light(LightKind::of(&light.light))
            .with_solver(self.solver)
            .with_precision(self.precision);
        if self.packed_normals {
            variant = variant.with_packed_normals();
        }
        let n = band.len();
        let mut r = BandResults {
            status: Vec::with_capacity(n),
            ..Default::default()
        };
        let wide = self.precision == Precision::F64;
        let table: Option<&[u8]> = match (band.kind, wide) {
            (ReceiverKind::EnvGrid, false) => Some(bytemuck::cast_slice(&band.table)),
            (ReceiverKind::EnvGrid, true) => Some(bytemuck::cast_slice(&band.table_f64)),
            _ => None,
        };
        let mut fill = |first: u64, upload: &UploadRows<'_>| {
            let points = &band.points[first as usize..first as usize + upload.rows];
            if wide {
                upload.write::<32, ()>(&|k| {
                    Ok(bytemuck::cast(local_f64(points[k]).extend(0.0).to_array()))
                })?;
            } else {
                upload.write::<16, ()>(&|k| Ok(bytemuck::cast(local_f32x4(points[k], 0.0))))?;
            }
            Ok(())
        };
        let packed = self.packed_normals;
        let mut read = |tile: TileBytes<'_>| read_tile(&tile, wide, packed, &mut r);
        let params = band.params(&light.light, &light.sphere, light.intensity);
        let stats = self
            .gpu
            .run_tiles(&variant, &params, n as u64, table, &mut fill, &mut read)?;
        self.wall_time += stats.wall_time;
        if let Some(k) = stats.kernel_time {
            *self.kernel_time.get_or_insert(Duration::ZERO) += k;
        }
        Ok(r)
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

/// Appends one tile's outputs to `r`, widened to f64 from the f32 kernel.
fn read_tile(tile: &TileBytes<'_>, wide: bool, packed: bool, r: &mut BandResults) -> Result<()> {
    let first = r.status.len();
    for b in tile.output(Output::Mask).as_chunks::<4>().0 {
        r.status.push(Status::try_from(u32::from_ne_bytes(*b))?);
    }
    if packed {
        let rows = tile.output(Output::Normal).as_chunks::<4>().0;
        let statuses = &r.status[first..];
        r.normal.extend(
            rows.iter()
                .zip(statuses)
                .map(|(b, &s)| decode_normal(u32::from_ne_bytes(*b), s == Status::Lit)),
        );
    }
    let vec3 = |bytes: &[u8], out: &mut Vec<DVec3>| {
        if wide {
            let rows = bytes.as_chunks::<32>().0;
            out.extend(rows.iter().map(|b| {
                let v: [f64; 4] = bytemuck::pod_read_unaligned(b);
                DVec3::new(v[0], v[1], v[2])
            }));
        } else {
            let rows = bytes.as_chunks::<16>().0;
            out.extend(rows.iter().map(|b| {
                let v: [f32; 4] = bytemuck::pod_read_unaligned(b);
                glam::Vec3::new(v[0], v[1], v[2]).as_dvec3()
            }));
        }
    };
    if !packed {
        vec3(tile.output(Output::Normal), &mut r.normal);
    }
    vec3(tile.output(Output::Point), &mut r.point);
    let scalar = |bytes: &[u8], out: &mut Vec<f64>| {
        if wide {
            let rows = bytes.as_chunks::<8>().0;
            out.extend(rows.iter().map(|b| f64::from_ne_bytes(*b)));
        } else {
            let rows = bytes.as_chunks::<4>().0;
            out.extend(rows.iter().map(|b| f64::from(f32::from_ne_bytes(*b))));
        }
    };
    scalar(tile.output(Output::PathLength), &mut r.path_length);
    scalar(tile.output(Output::Incidence), &mut r.cos_incidence);
    scalar(tile.output(Output::Irradiance), &mut r.irradiance);
    Ok(())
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
