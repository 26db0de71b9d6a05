//! World receivers solved in chunks ([`PointSolve`]) or at once ([`solve`]).

use std::time::{Duration, Instant};

use glam::DVec3;
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::gpu::GpuSolver;
use crate::grid::Band;
use crate::problem::{Setup, StatusCounts};
use crate::shader::variant::{Precision, Solver};
use crate::solve::bands::{CpuBands, GpuBands};
use crate::solve::local::local_points;
use crate::solve::types::{Backend, BandLight, BandSolver, Normals, Wanted};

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
        let mut counts = StatusCounts::default();
        counts.add_codes(&self.status);
        counts
    }
}

/// One chunk of a [`PointSolve`]: normals (world orientation, NaN where not
/// lit) and status codes, one per receiver of the chunk.
#[derive(Debug, Clone, PartialEq)]
pub struct SolvedChunk {
    /// Normals: f32 from the GPU, f64 from the CPU.
    pub normals: Normals,
    /// Status codes (see [`Status`](crate::Status)).
    pub status: Vec<u8>,
}

/// A solve of world receivers that arrive in chunks, for one sphere and one
/// light: the device, the pipelines and the prepared light are kept across
/// chunks, so that a file or an array of any length is solved in bounded
/// memory. [`solve`] is one chunk of this.
///
/// ```
/// use alhazen::solve::PointSolve;
/// use alhazen::{Backend, Light, Setup, Solver, Sphere};
/// use glam::DVec3;
/// let setup = Setup::new(Sphere::new(DVec3::new(10.0, 0.0, 0.0), 2.0)?, Light::Point(DVec3::new(10.0, 0.0, 6.0)))?;
/// let mut solve = PointSolve::new(&setup, Backend::Cpu, None, Solver::default())?;
/// let a = solve.solve_chunk(&[DVec3::new(14.0, 0.0, 4.0)])?;
/// let b = solve.solve_chunk(&[DVec3::new(10.0, 0.0, -6.0)])?;
/// assert_eq!((a.status[0], b.status[0]), (0, 1));
/// assert_eq!(solve.rows(), 2);
/// # Ok::<(), alhazen::Error>(())
/// ```
pub struct PointSolve<'a> {
    setup: Setup,
    light: BandLight,
    solver: Box<dyn BandSolver + Send + 'a>,
    precision: Precision,
    rows: usize,
    time: Duration,
    /// The file the receivers come from, named in errors.
    source: Option<std::path::PathBuf>,
}

impl std::fmt::Debug for PointSolve<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PointSolve")
            .field("setup", &self.setup)
            .field("backend", &self.solver.backend())
            .field("rows", &self.rows)
            .finish()
    }
}

impl<'a> PointSolve<'a> {
    /// A solve for `setup` on `backend`. `gpu` is used for the GPU backend;
    /// for [`Backend::Auto`] a missing `gpu` (`None`) means the CPU. The
    /// CPU always runs the f64 reference; `solver` picks the GPU's root
    /// finder, and a benchmark-only one (store-only) is refused.
    pub fn new(
        setup: &Setup,
        backend: Backend,
        gpu: Option<&'a mut GpuSolver>,
        solver: Solver,
    ) -> Result<PointSolve<'a>> {
        PointSolve::new_in(setup, backend, gpu, solver, Precision::F32)
    }

    /// [`PointSolve::new`] in a chosen precision: [`Precision::F64`] runs
    /// the GPU kernel f64 end to end (f64 receivers in, f64 normals out;
    /// see [`gpu_for_precision`] for a GPU without `SHADER_F64`).
    pub fn new_in(
        setup: &Setup,
        backend: Backend,
        gpu: Option<&'a mut GpuSolver>,
        solver: Solver,
        precision: Precision,
    ) -> Result<PointSolve<'a>> {
        if solver.is_benchmark_only() {
            return Err(Error::InvalidInput(format!(
                "solver {} is a benchmark variant that computes no reflection; \
                 choose robust, newton-K, closed-form or f64",
                solver.name()
            )));
        }
        let light = BandLight {
            light: setup.local_light()?,
            sphere: setup.sphere,
            intensity: 1.0,
        };
        let solver: Box<dyn BandSolver + Send + 'a> = match (backend, gpu) {
            (Backend::Gpu | Backend::Auto, Some(gpu)) => {
                Box::new(GpuBands::new(gpu, solver).with_precision(precision))
            }
            (Backend::Gpu, None) => return Err(Error::NoGpuGiven),
            (Backend::Cpu | Backend::Auto, _) => Box::new(CpuBands::at(precision)),
        };
        Ok(PointSolve {
            setup: *setup,
            light,
            solver,
            precision,
            rows: 0,
            time: Duration::ZERO,
            source: None,
        })
    }

    /// Names `path`, the file the receivers come from, in errors about them.
    pub fn reading(mut self, path: &std::path::Path) -> PointSolve<'a> {
        self.source = Some(path.to_path_buf());
        self
    }

    /// Solves the next chunk of world receivers. Rows are numbered on from
    /// the earlier chunks in errors, e.g. a receiver beyond the f32 range
    /// (which only the f32 kernel has).
    pub fn solve_chunk(&mut self, points: &[DVec3]) -> Result<SolvedChunk> {
        let local = if self.precision == Precision::F32 || self.backend() == Backend::Cpu {
            local_points(&self.setup.sphere, points).map_err(|(row, e)| {
                let row = self.rows + row;
                match &self.source {
                    Some(path) => Error::bad_file(path, format!("row {row} {e}")),
                    None => Error::InvalidInput(format!("receiver row {row} {e}")),
                }
            })?
        } else {
            points
                .par_iter()
                .map(|&p| self.setup.sphere.to_local(p))
                .collect()
        };
        let band = Band::points(local, 0);
        let wanted = Wanted {
            normal: true,
            ..Default::default()
        };
        let start = Instant::now();
        let r = self.solver.solve_band(&band, &self.light, wanted)?;
        self.time += start.elapsed();
        self.rows += points.len();
        let normals = match self.normal_precision() {
            // Exact: the f32 values the GPU wrote, widened and narrowed again.
            Precision::F32 => Normals::F32(
                r.normal
                    .par_iter()
                    .map(|n| n.as_vec3().to_array())
                    .collect(),
            ),
            _ => Normals::F64(r.normal.par_iter().map(|n| n.to_array()).collect()),
        };
        Ok(SolvedChunk {
            normals,
            status: r.status.par_iter().map(|s| s.code()).collect(),
        })
    }

    /// Receivers solved so far.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Time spent in [`PointSolve::solve_chunk`]'s solves (upload and
    /// readback included for the GPU), summed over the chunks.
    pub fn time(&self) -> Duration {
        self.time
    }

    /// The backend that runs: [`Backend::Gpu`] or [`Backend::Cpu`].
    pub fn backend(&self) -> Backend {
        self.solver.backend()
    }

    /// The GPU adapter, for the GPU.
    pub fn adapter(&self) -> Option<String> {
        self.solver.adapter()
    }

    /// The element type of the normals this solve gives: f32 from the f32
    /// GPU kernel, f64 otherwise.
    pub fn normal_precision(&self) -> Precision {
        match (self.backend(), self.precision) {
            (Backend::Gpu, Precision::F32) => Precision::F32,
            _ => Precision::F64,
        }
    }
}

/// Solves for world-space receivers. `gpu` is used for the GPU backend; for
/// [`Backend::Auto`] a failure to provide it (`None`) falls back to the CPU.
///
/// ```no_run
/// use alhazen::{Backend, GpuSolver, Light, Setup, Sphere};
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

/// [`solve`] with a chosen GPU solver variant (the CPU always runs the f64
/// reference): one chunk of a [`PointSolve`].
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
/// without `SHADER_F64` is an error ([`Error::MissingFeature`]) for
/// [`Backend::Gpu`], and for [`Backend::Auto`] is dropped, with that error
/// as the reason, so that the CPU runs instead.
pub fn gpu_for_precision(
    gpu: Option<GpuSolver>,
    backend: Backend,
    precision: Precision,
) -> Result<(Option<GpuSolver>, Option<Error>)> {
    match gpu {
        Some(g) if precision == Precision::F64 && !has_f64(&g) => {
            let missing = Error::MissingFeature(format!(
                "SHADER_F64, which the f64 kernel (Precision::F64) needs ({})",
                g.context.describe()
            ));
            if backend == Backend::Auto {
                Ok((None, Some(missing)))
            } else {
                Err(missing)
            }
        }
        gpu => Ok((gpu, None)),
    }
}

/// [`solve_with`] in a chosen precision: [`Precision::F64`] runs the GPU
/// kernel f64 end to end (f64 receivers in, f64 normals out, needs
/// `SHADER_F64`); the CPU is f64 in any case. One chunk of a [`PointSolve`].
pub fn solve_in(
    setup: &Setup,
    points: &[DVec3],
    backend: Backend,
    gpu: Option<&mut GpuSolver>,
    solver: Solver,
    precision: Precision,
) -> Result<Solved> {
    let mut solve = PointSolve::new_in(setup, backend, gpu, solver, precision)?;
    let chunk = solve.solve_chunk(points)?;
    Ok(Solved {
        normals: chunk.normals,
        status: chunk.status,
        backend: solve.backend(),
        time: solve.time(),
        adapter: solve.adapter(),
    })
}
