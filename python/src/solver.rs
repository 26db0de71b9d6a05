//! `alhazen._alhazen.Solver`: points in, normals and statuses out.
//!
//! * The points are checked with the library's own checks
//!   ([`check_shape`], [`dtype_error`], [`finite_row`]), naming the
//!   argument `points` where the CLI names the file, before any is solved.
//! * They are solved by one [`PointSolve`] in chunks of [`CHUNK`] rows
//!   ([`PointSolve::solve_into`]): a C-contiguous array's rows are handed
//!   over where they lie (other layouts are copied one chunk at a time),
//!   and each result is written once into the preallocated numpy outputs,
//!   so that memory stays at the input and output arrays. Ctrl-C is
//!   checked between chunks ([`in_chunks`]).
//! * `solver=` names the GPU root finder as `alhazen solve --solver` does
//!   ([`Solver::parse`], the library's check of benchmark-only variants).
//! * A GPU Solver lends its device, its compiled kernels and its tile
//!   buffers to one solve or render at a time ([`GpuTurn`]); other threads
//!   wait their turn with the GIL released. A CPU Solver has
//!   no state to guard, and its solves run side by side.

use std::ops::Range;
use std::path::Path;
use std::sync::{Condvar, Mutex, PoisonError};
use std::time::Duration;

use alhazen::io::{check_shape, dtype_error, finite_row};
use alhazen::solve::{NormalsMut, PointSolve, Receivers};
use alhazen::{Backend, GpuSolver, Light, Precision, Setup, Solver, Sphere};
use glam::DVec3;
use numpy::ndarray::ArrayView2;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use rayon::prelude::*;

use crate::common::{
    borrowed, check_headroom, in_chunks, open_gpu, parse_backend, py_err, reserve, zeros,
};

/// Rows solved at a time, between two checks of Ctrl-C: 2²⁰ receivers
/// (and the most copied at once from an array that is not C-contiguous),
/// whatever the length of the input.
pub const CHUNK: usize = 1 << 20;

/// Bytes per row that the library may hold at once while it solves a
/// chunk (the GPU's buffers, and a copy of the chunk for an array that is
/// not C-contiguous), checked free before the first chunk. An upper bound:
/// the peak address space of a 4-chunk solve beyond its inputs and outputs
/// was 104 MiB a chunk on the CPU, 168 MiB on lavapipe in f32 and 274 MiB
/// in f64 when every chunk was also converted to f64 points and its
/// results copied out, which solves no longer do
/// (`python/tests/test_robust.py` leaves less free, and expects
/// `MemoryError`).
const WORK_BYTES_PER_ROW: usize = 512;

/// What the messages call the receivers, where the CLI names the file.
const POINTS: &str = "points";

/// How long a solve waiting for the GPU sleeps before it checks Ctrl-C.
const TURN_POLL: Duration = Duration::from_millis(50);

/// The GPU of a Solver, lent to one solve at a time.
struct GpuTurn {
    slot: Mutex<Option<GpuSolver>>,
    returned: Condvar,
}

/// The GPU while one solve holds it; given back when dropped, whatever
/// the solve's outcome.
struct Lent<'a> {
    turn: &'a GpuTurn,
    gpu: Option<GpuSolver>,
}

impl GpuTurn {
    /// Waits, with the GIL released, until the GPU is free; Ctrl-C raises
    /// `KeyboardInterrupt` while waiting.
    fn take(&self, py: Python<'_>) -> PyResult<Lent<'_>> {
        loop {
            let gpu = py.detach(|| {
                let slot = self.slot.lock().unwrap_or_else(PoisonError::into_inner);
                let (mut slot, _) = self
                    .returned
                    .wait_timeout_while(slot, TURN_POLL, |s| s.is_none())
                    .unwrap_or_else(PoisonError::into_inner);
                slot.take()
            });
            if let Some(gpu) = gpu {
                return Ok(Lent {
                    turn: self,
                    gpu: Some(gpu),
                });
            }
            py.check_signals()?;
        }
    }
}

impl Drop for Lent<'_> {
    fn drop(&mut self) {
        if let Some(gpu) = self.gpu.take() {
            *self
                .turn
                .slot
                .lock()
                .unwrap_or_else(PoisonError::into_inner) = Some(gpu);
            self.turn.returned.notify_one();
        }
    }
}

/// The receivers of one solve: a float32 or float64 array.
enum Input<'a, 'py> {
    F32(&'a Bound<'py, PyArray2<f32>>),
    F64(&'a Bound<'py, PyArray2<f64>>),
}

/// The normals output of one solve, matching the backend's element type,
/// as flat C-order rows.
enum NormalsOut<'a> {
    F32(&'a mut [f32]),
    F64(&'a mut [f64]),
}

impl NormalsOut<'_> {
    /// Rows `rows` of the output, as [`PointSolve::solve_into`] writes them.
    fn rows(&mut self, rows: Range<usize>) -> NormalsMut<'_> {
        let flat = rows.start * 3..rows.end * 3;
        match self {
            NormalsOut::F32(out) => NormalsMut::F32(out[flat].as_chunks_mut::<3>().0),
            NormalsOut::F64(out) => NormalsMut::F64(out[flat].as_chunks_mut::<3>().0),
        }
    }
}

/// A coordinate type of the input arrays: float32 or float64, whose rows
/// the library reads as they are ([`Receivers::F32`], [`Receivers::F64`]).
trait Coord: Copy + Into<f64> + Send + Sync + numpy::Element {
    fn receivers(rows: &[[Self; 3]]) -> Receivers<'_>;
}

impl Coord for f32 {
    fn receivers(rows: &[[f32; 3]]) -> Receivers<'_> {
        Receivers::F32(rows)
    }
}

impl Coord for f64 {
    fn receivers(rows: &[[f64; 3]]) -> Receivers<'_> {
        Receivers::F64(rows)
    }
}

/// Row `i` of `rows`, in f64.
fn row<T: Coord>(rows: &ArrayView2<'_, T>, i: usize) -> [f64; 3] {
    [
        rows[[i, 0]].into(),
        rows[[i, 1]].into(),
        rows[[i, 2]].into(),
    ]
}

/// Values that one task of [`first_non_finite`] checks: whole rows, many
/// of them, so that the search's shared "found" flag is read per block and
/// the check of a block compiles to vector code.
const CHECK_BLOCK: usize = 3 * 4096;

/// The first row of `range` with a coordinate that is not finite, read on
/// all cores. (A float32 is finite exactly when its f64 widening is.)
fn first_non_finite<T: Coord>(rows: &ArrayView2<'_, T>, range: Range<usize>) -> Option<usize> {
    let finite = |x: &T| Into::<f64>::into(*x).is_finite();
    match rows.as_slice() {
        Some(flat) => {
            let flat = &flat[range.start * 3..range.end * 3];
            let block = flat
                .par_chunks(CHECK_BLOCK)
                .position_first(|b| !b.iter().fold(true, |ok, x| ok & finite(x)))?;
            let start = block * CHECK_BLOCK;
            let within = flat[start..].iter().position(|x| !finite(x))?;
            Some(range.start + (start + within) / 3)
        }
        None => range
            .into_par_iter()
            .with_min_len(4096)
            .find_first(|&i| !row(rows, i).iter().all(|x| x.is_finite())),
    }
}

/// Rows `range` of `rows` as the library reads them: a C-contiguous array
/// lends its own memory; any other layout is copied into `scratch` (one
/// chunk, reused), on all cores.
fn receivers<'s, T: Coord>(
    rows: &'s ArrayView2<'_, T>,
    range: Range<usize>,
    scratch: &'s mut Vec<[T; 3]>,
) -> Receivers<'s> {
    match rows.as_slice() {
        Some(flat) => T::receivers(flat[range.start * 3..range.end * 3].as_chunks::<3>().0),
        None => {
            scratch.clear();
            scratch.par_extend(
                range
                    .into_par_iter()
                    .map(|i| [rows[[i, 0]], rows[[i, 1]], rows[[i, 2]]]),
            );
            T::receivers(scratch)
        }
    }
}

/// The GPU device and its compiled pipelines, kept across solves and
/// renders.
#[pyclass(name = "Solver", module = "alhazen._alhazen", frozen)]
pub struct PySolver {
    /// The backend asked for: `auto` stays `auto` (what [`PySolver::render`]
    /// passes on, and what decides whether `solver=` is refused).
    requested: Backend,
    /// The backend that runs: GPU or CPU (`auto` is resolved at creation).
    backend: Backend,
    /// The adapter's description, or "cpu".
    adapter: String,
    /// The GPU has `SHADER_F64`.
    f64: bool,
    /// The GPU, for the GPU backend.
    gpu: Option<GpuTurn>,
    /// The GPU time between the kernel passes' timestamps of the last
    /// solve, where the adapter has timestamp queries.
    last_kernel: Mutex<Option<Duration>>,
}

#[pymethods]
impl PySolver {
    #[new]
    #[pyo3(signature = (backend = "gpu"))]
    fn new(py: Python<'_>, backend: &str) -> PyResult<PySolver> {
        let requested = parse_backend(backend)?;
        let gpu = open_gpu(py, requested)?;
        Ok(match gpu {
            Some(gpu) => PySolver {
                requested,
                backend: Backend::Gpu,
                adapter: gpu.context.describe(),
                f64: gpu.context.has_f64(),
                gpu: Some(GpuTurn {
                    slot: Mutex::new(Some(gpu)),
                    returned: Condvar::new(),
                }),
                last_kernel: Mutex::new(None),
            },
            None => PySolver {
                requested,
                backend: Backend::Cpu,
                adapter: Backend::Cpu.name().to_string(),
                f64: true,
                gpu: None,
                last_kernel: Mutex::new(None),
            },
        })
    }

    /// The adapter, e.g. "llvmpipe (...) (Vulkan, Cpu, ...)", or "cpu".
    #[getter]
    fn adapter(&self) -> &str {
        &self.adapter
    }

    /// The backend that runs: "gpu" or "cpu".
    #[getter]
    fn backend(&self) -> &'static str {
        self.backend.name()
    }

    /// The kernels compiled on this Solver's GPU so far (0 on the CPU):
    /// what shows that solves and renders share one device.
    #[getter]
    fn _compiled_kernels(&self, py: Python<'_>) -> PyResult<usize> {
        match &self.gpu {
            Some(turn) => {
                let lent = turn.take(py)?;
                Ok(lent.gpu.as_ref().map_or(0, GpuSolver::cached_variants))
            }
            None => Ok(0),
        }
    }

    /// The GPU kernel's time in the last solve on this Solver, in seconds
    /// (the sum over its passes, between their timestamps): `None` on the
    /// CPU, before a solve, after one that failed, or without timestamp
    /// queries. What `python/bench.py` divides the solve's wall time by.
    #[getter]
    fn _last_kernel_s(&self) -> Option<f64> {
        self.last_kernel
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .map(|d| d.as_secs_f64())
    }

    /// Solves `points`, an (n, 3) float32 or float64 numpy array of native
    /// byte order and any strides, with the GPU root finder `solver` (the
    /// default one when `None`). Returns `(normal, status)`.
    #[pyo3(signature = (points, light, centre, radius, directional, precision, solver))]
    #[expect(
        clippy::too_many_arguments,
        reason = "the Python keywords, checked by alhazen._checks"
    )]
    fn solve<'py>(
        &self,
        py: Python<'py>,
        points: &Bound<'py, PyAny>,
        light: [f64; 3],
        centre: [f64; 3],
        radius: f64,
        directional: bool,
        precision: &str,
        solver: Option<&str>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyArray1<u8>>)> {
        // A solve that fails leaves no kernel time of an earlier one.
        *self
            .last_kernel
            .lock()
            .unwrap_or_else(PoisonError::into_inner) = None;
        let precision = self.precision(precision)?;
        let setup = problem(light, centre, radius, directional)?;
        let solver = self.root_finder(&setup, solver)?;
        let (n, input) = input(points)?;
        let job = Job {
            setup: &setup,
            precision,
            solver,
        };
        self.solve_input(py, &job, input, n)
    }
}

/// The sphere and the light of one solve, checked by the library.
fn problem(light: [f64; 3], centre: [f64; 3], radius: f64, directional: bool) -> PyResult<Setup> {
    let sphere = Sphere::new(DVec3::from_array(centre), radius).map_err(py_err)?;
    let light = DVec3::from_array(light);
    let light = if directional {
        Light::Directional(light)
    } else {
        Light::Point(light)
    };
    Setup::new(sphere, light).map_err(py_err)
}

/// The number of rows of `points` and the array itself, float32 or
/// float64, with the CLI's messages for another shape or dtype.
fn input<'a, 'py>(points: &'a Bound<'py, PyAny>) -> PyResult<(usize, Input<'a, 'py>)> {
    let array = points
        .cast::<PyUntypedArray>()
        .map_err(|_| PyValueError::new_err("points: expected a numpy array"))?;
    let shape: Vec<u64> = array.shape().iter().map(|&d| d as u64).collect();
    let n = check_shape(Path::new(POINTS), &shape).map_err(py_err)? as usize;
    let input = if let Ok(a) = points.cast::<PyArray2<f32>>() {
        Input::F32(a)
    } else if let Ok(a) = points.cast::<PyArray2<f64>>() {
        Input::F64(a)
    } else {
        // The numpy type string, e.g. '<i8', as the CLI names it.
        let type_str: String = array.dtype().getattr("str")?.extract()?;
        return Err(py_err(dtype_error(Path::new(POINTS), &type_str)));
    };
    Ok((n, input))
}

/// What one solve solves: the problem, the precision and the root finder.
struct Job<'a> {
    setup: &'a Setup,
    precision: Precision,
    solver: Solver,
}

impl PySolver {
    /// The backend asked for at creation (`auto` unresolved).
    pub fn requested(&self) -> Backend {
        self.requested
    }

    /// Runs `f` with this Solver's GPU (none on the CPU), lent for the
    /// duration: other solves and renders on the Solver wait their turn.
    pub fn with_gpu<T>(
        &self,
        py: Python<'_>,
        f: impl FnOnce(Option<&mut GpuSolver>) -> PyResult<T>,
    ) -> PyResult<T> {
        let mut lent = match &self.gpu {
            Some(turn) => Some(turn.take(py)?),
            None => None,
        };
        f(lent.as_mut().and_then(|l| l.gpu.as_mut()))
    }

    /// The GPU root finder named `name`, as `alhazen solve --solver` takes
    /// it: one of the library's names, not a benchmark-only one (the
    /// library's own check, made on a CPU solve of `setup`), and refused on
    /// a Solver made with `backend="cpu"`, which always runs the f64
    /// reference. With `backend="auto"` resolved to the CPU it is accepted
    /// and does nothing, as with `alhazen solve --backend auto`.
    fn root_finder(&self, setup: &Setup, name: Option<&str>) -> PyResult<Solver> {
        let Some(name) = name else {
            return Ok(Solver::default());
        };
        let solver =
            Solver::parse(name).map_err(|e| PyValueError::new_err(format!("solver: {e}")))?;
        PointSolve::new(setup, Backend::Cpu, None, solver)
            .map_err(|e| PyValueError::new_err(format!("solver: {e}")))?;
        if self.requested == Backend::Cpu {
            return Err(PyValueError::new_err(format!(
                "solver: solver={name:?} applies to the GPU kernel; backend=\"cpu\" always runs \
                 the f64 reference (leave solver out, or use backend=\"gpu\")"
            )));
        }
        Ok(solver)
    }

    /// The precision named `name`, refused in f64 on a GPU without
    /// `SHADER_F64`.
    fn precision(&self, name: &str) -> PyResult<Precision> {
        let precision = match name {
            "f32" => Precision::F32,
            "f64" => Precision::F64,
            other => {
                return Err(PyValueError::new_err(format!(
                    "precision must be \"f32\" or \"f64\", not {other:?}"
                )));
            }
        };
        if precision == Precision::F64 && !self.f64 {
            return Err(PyRuntimeError::new_err(format!(
                "the GPU adapter lacks SHADER_F64, which precision=\"f64\" on the GPU needs ({}); \
                 use backend=\"cpu\" for the f64 reference",
                self.adapter
            )));
        }
        Ok(precision)
    }

    /// Solves the `n` rows of `input` into new numpy outputs, returned as
    /// `(normal, status)`: float32 normals from the GPU in f32, float64
    /// otherwise.
    fn solve_input<'py>(
        &self,
        py: Python<'py>,
        job: &Job<'_>,
        input: Input<'_, 'py>,
        n: usize,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyArray1<u8>>)> {
        let f32_normals = self.backend == Backend::Gpu && job.precision == Precision::F32;
        let status = zeros::<u8, 1>(py, [n])?;
        let normal = if f32_normals {
            zeros::<f32, 2>(py, [n, 3])?.into_any()
        } else {
            zeros::<f64, 2>(py, [n, 3])?.into_any()
        };
        let mut status_rw = status.try_readwrite().map_err(borrowed)?;
        let (mut f32_rw, mut f64_rw);
        let out = if f32_normals {
            f32_rw = normal
                .cast::<PyArray2<f32>>()?
                .try_readwrite()
                .map_err(borrowed)?;
            NormalsOut::F32(f32_rw.as_slice_mut().map_err(borrowed)?)
        } else {
            f64_rw = normal
                .cast::<PyArray2<f64>>()?
                .try_readwrite()
                .map_err(borrowed)?;
            NormalsOut::F64(f64_rw.as_slice_mut().map_err(borrowed)?)
        };
        let status_out = status_rw.as_slice_mut().map_err(borrowed)?;
        match input {
            Input::F32(a) => {
                let rows = a.try_readonly().map_err(borrowed)?;
                self.solve_rows(py, job, &rows.as_array(), out, status_out)?;
            }
            Input::F64(a) => {
                let rows = a.try_readonly().map_err(borrowed)?;
                self.solve_rows(py, job, &rows.as_array(), out, status_out)?;
            }
        }
        drop(status_rw);
        Ok((normal, status))
    }

    /// Checks every row, as `alhazen solve` does before solving, then
    /// solves them in chunks of [`CHUNK`] straight into `normal` and
    /// `status`: a C-contiguous array's rows are read where they lie.
    fn solve_rows<T: Coord>(
        &self,
        py: Python<'_>,
        job: &Job<'_>,
        rows: &ArrayView2<'_, T>,
        mut normal: NormalsOut<'_>,
        status: &mut [u8],
    ) -> PyResult<()> {
        let n = rows.nrows();
        in_chunks(py, n, CHUNK, |range| match first_non_finite(rows, range) {
            Some(i) => finite_row(Path::new(POINTS), i, row(rows, i))
                .map(drop)
                .map_err(py_err),
            None => Ok(()),
        })?;
        let scratch_rows = if rows.is_standard_layout() {
            0
        } else {
            CHUNK.min(n)
        };
        let mut scratch = reserve::<[T; 3]>(scratch_rows, "one chunk of points")?;
        check_headroom(
            CHUNK.min(n) * WORK_BYTES_PER_ROW,
            "the working memory of one chunk",
        )?;
        self.with_gpu(py, |gpu| {
            let mut solve =
                PointSolve::new_in(job.setup, self.backend, gpu, job.solver, job.precision)
                    .map_err(py_err)?
                    .reading(Path::new(POINTS));
            in_chunks(py, n, CHUNK, |range| {
                let receivers = receivers(rows, range.clone(), &mut scratch);
                solve
                    .solve_into(receivers, normal.rows(range.clone()), &mut status[range])
                    .map_err(py_err)
            })?;
            *self
                .last_kernel
                .lock()
                .unwrap_or_else(PoisonError::into_inner) = solve.kernel_time();
            Ok(())
        })
    }
}
