//! World receivers solved in chunks ([`PointSolve`]) or at once ([`solve`]).

use std::time::{Duration, Instant};

use glam::DVec3;

use crate::error::{Error, Result};
use crate::gpu::GpuSolver;
use crate::grid::Band;
use crate::problem::{Setup, StatusCounts};
use crate::shader::variant::{LightKind, Output, Precision, ReceiverKind, Solver, Variant};
use crate::solve::stream::{GpuPoints, Rows, cpu_into, gpu_into};
use crate::solve::types::{Backend, BandLight, Normals, NormalsMut, Receivers};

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
    engine: Engine<'a>,
    precision: Precision,
    rows: usize,
    time: Duration,
    /// GPU time between the kernel passes' timestamps, summed.
    kernel_time: Option<Duration>,
    /// The file the receivers come from, named in errors.
    source: Option<std::path::PathBuf>,
}

/// What solves a [`PointSolve`]'s chunks.
enum Engine<'a> {
    /// The kernel: its variant and its parameters, set once.
    Gpu(Box<GpuPoints<'a>>),
    /// The fast CPU backend.
    Cpu,
}

impl std::fmt::Debug for PointSolve<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PointSolve")
            .field("setup", &self.setup)
            .field("backend", &self.backend())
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
        let engine = match (backend, gpu) {
            (Backend::Gpu | Backend::Auto, Some(gpu)) => {
                let variant = Variant::new(ReceiverKind::Points, &[Output::Mask, Output::Normal])?
                    .with_light(LightKind::of(&light.light))
                    .with_solver(solver)
                    .with_precision(precision);
                let params = Band::points(Vec::new(), 0).params(
                    &light.light,
                    &light.sphere,
                    light.intensity,
                );
                Engine::Gpu(Box::new(GpuPoints {
                    gpu,
                    variant,
                    params,
                }))
            }
            (Backend::Gpu, None) => return Err(Error::NoGpuGiven),
            (Backend::Cpu | Backend::Auto, _) => Engine::Cpu,
        };
        Ok(PointSolve {
            setup: *setup,
            light,
            engine,
            precision,
            rows: 0,
            time: Duration::ZERO,
            kernel_time: None,
            source: None,
        })
    }

    /// Names `path`, the file the receivers come from, in errors about them.
    pub fn reading(mut self, path: &std::path::Path) -> PointSolve<'a> {
        self.source = Some(path.to_path_buf());
        self
    }

    /// Solves the next chunk of world receivers into the caller's slices:
    /// `normals` (of [`PointSolve::normal_precision`]: f32 from the f32
    /// GPU kernel, f64 otherwise) and `status` (codes 0 lit, 1 shadowed,
    /// 2 inside), one of each per receiver. Each receiver is read once
    /// from `receivers` and each result written once into the outputs;
    /// nothing is allocated per call, and the GPU's buffers and pipelines
    /// are kept in the [`GpuSolver`] from call to call.
    ///
    /// A receiver that is not finite is an error naming its row (numbered
    /// on from the earlier chunks), as is one beyond 1e30 radii for the
    /// f32 kernel; the f64 kernel and the CPU take any finite distance. On
    /// an error the outputs are unspecified.
    ///
    /// ```
    /// use alhazen::solve::{NormalsMut, PointSolve, Receivers};
    /// use alhazen::{Backend, Light, Precision, Setup, Solver, Sphere};
    /// use glam::DVec3;
    /// let setup = Setup::new(Sphere::new(DVec3::new(10.0, 0.0, 0.0), 2.0)?, Light::Point(DVec3::new(10.0, 0.0, 6.0)))?;
    /// // Backend::Gpu with Some(&mut gpu) runs the kernel, with f32 normals.
    /// let mut solve = PointSolve::new(&setup, Backend::Cpu, None, Solver::default())?;
    /// assert_eq!(solve.normal_precision(), Precision::F64);
    /// // An (n, 3) float32 array, C order, as numpy holds it.
    /// let points = [14.0f32, 0.0, 4.0, 10.0, 0.0, -6.0];
    /// let (mut normals, mut status) = ([0.0f64; 6], [0u8; 2]);
    /// solve.solve_into(
    ///     Receivers::F32(points.as_chunks::<3>().0),
    ///     NormalsMut::F64(normals.as_chunks_mut::<3>().0),
    ///     &mut status,
    /// )?;
    /// assert_eq!(status, [0, 1]);
    /// assert!((normals[2] - 0.922).abs() < 1e-3 && normals[3].is_nan());
    /// # Ok::<(), alhazen::Error>(())
    /// ```
    pub fn solve_into(
        &mut self,
        receivers: Receivers<'_>,
        normals: NormalsMut<'_>,
        status: &mut [u8],
    ) -> Result<()> {
        let n = receivers.len();
        if normals.len() != n || status.len() != n {
            return Err(Error::InvalidInput(format!(
                "{n} receivers need {n} normals and {n} statuses, given {} and {}",
                normals.len(),
                status.len()
            )));
        }
        let want = self.normal_precision();
        if normals.precision() != want {
            return Err(Error::InvalidInput(format!(
                "this solve writes {} normals, given {} ones",
                want.name(),
                normals.precision().name()
            )));
        }
        let rows = Rows {
            source: self.source.as_deref(),
            first: self.rows,
        };
        let start = Instant::now();
        let sphere = self.setup.sphere;
        match (&mut self.engine, normals) {
            (Engine::Gpu(kernel), normals) => {
                let stats = gpu_into(kernel, &sphere, receivers, normals, status, rows)?;
                if let Some(k) = stats.kernel_time {
                    *self.kernel_time.get_or_insert(Duration::ZERO) += k;
                }
            }
            (Engine::Cpu, NormalsMut::F64(normals)) => {
                cpu_into(&sphere, &self.light.light, receivers, normals, status, rows)?;
            }
            (Engine::Cpu, NormalsMut::F32(_)) => unreachable!("checked against normal_precision"),
        }
        self.time += start.elapsed();
        self.rows += n;
        Ok(())
    }

    /// Solves the next chunk of world receivers, into new vectors (see
    /// [`PointSolve::solve_into`], which writes into the caller's).
    pub fn solve_chunk(&mut self, points: &[DVec3]) -> Result<SolvedChunk> {
        let mut normals = Normals::empty(self.normal_precision());
        normals.resize(points.len());
        let mut status = vec![0; points.len()];
        self.solve_into(Receivers::Points(points), normals.as_mut(), &mut status)?;
        Ok(SolvedChunk { normals, status })
    }

    /// Receivers solved so far.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Time spent in [`PointSolve::solve_into`]'s solves (upload and
    /// readback included for the GPU), summed over the chunks.
    pub fn time(&self) -> Duration {
        self.time
    }

    /// GPU time between the kernel passes' timestamps, summed over the
    /// chunks: `None` on the CPU, or without timestamp queries.
    pub fn kernel_time(&self) -> Option<Duration> {
        self.kernel_time
    }

    /// The backend that runs: [`Backend::Gpu`] or [`Backend::Cpu`].
    pub fn backend(&self) -> Backend {
        match self.engine {
            Engine::Gpu(_) => Backend::Gpu,
            Engine::Cpu => Backend::Cpu,
        }
    }

    /// The GPU adapter, for the GPU.
    pub fn adapter(&self) -> Option<String> {
        match &self.engine {
            Engine::Gpu(kernel) => Some(kernel.gpu.context.describe()),
            Engine::Cpu => None,
        }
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

/// The error of an f64 solve on a GPU without `SHADER_F64`.
pub(crate) fn missing_f64(gpu: &GpuSolver) -> Error {
    Error::MissingFeature(format!(
        "SHADER_F64, which --precision f64 on the GPU needs ({})",
        gpu.context.describe()
    ))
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
        Some(g) if precision == Precision::F64 && !g.context.has_f64() => {
            let missing = missing_f64(&g);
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
