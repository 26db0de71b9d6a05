//! `alhazen._alhazen.Solver`: points in, normals and statuses out.
//!
//! * The points are checked with the library's own checks
//!   ([`check_shape`], [`dtype_error`], [`finite_row`]), naming the
//!   argument `points` where the CLI names the file, before any is solved.
//! * They are solved by one [`PointSolve`] in chunks of [`CHUNK`] rows, each
//!   written straight into the preallocated numpy outputs, so that memory
//!   stays at the input and output arrays plus one chunk. Ctrl-C is checked
//!   between chunks ([`in_chunks`]).
//! * A GPU Solver lends its device to one solve at a time ([`GpuTurn`]);
//!   other threads wait their turn with the GIL released. A CPU Solver has
//!   no state to guard, and its solves run side by side.

use std::ops::Range;
use std::path::Path;
use std::sync::{Condvar, Mutex, PoisonError};
use std::time::Duration;

use alhazen::io::{check_shape, dtype_error, finite_row};
use alhazen::solve::{PointSolve, has_f64};
use alhazen::{Backend, GpuSolver, Light, Normals, Precision, Setup, Solver, Sphere};
use glam::DVec3;
use numpy::ndarray::ArrayView2;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use rayon::prelude::*;

use crate::common::{
    borrowed, check_headroom, in_chunks, open_gpu, parse_backend, py_err, reserve, zeros,
};

/// Rows converted and solved at a time: 2²⁰ receivers, 24 MiB of f64
/// points, whatever the length of the input.
pub const CHUNK: usize = 1 << 20;

/// Bytes per row that the library may hold at once while it solves a
/// chunk (its copies of the points, the GPU's buffers, the results and
/// their conversion), checked free before the first chunk. Measured as the
/// peak address space of a 4-chunk solve beyond its inputs and outputs:
/// 104 MiB a chunk on the CPU, 168 MiB on lavapipe in f32 and 274 MiB in
/// f64 (`python/tests/test_robust.py` leaves less free, and expects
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

/// Receivers as f64 rows, from a float32 or float64 array of any layout
/// (a C-contiguous one read as one slice), read on all cores.
trait Rows: Sync {
    fn len(&self) -> usize;
    /// The first row of `rows` with a coordinate that is not finite.
    fn first_non_finite(&self, rows: Range<usize>) -> Option<usize>;
    fn row(&self, i: usize) -> [f64; 3];
    /// Appends `rows` to `out` as points.
    fn extend_points(&self, rows: Range<usize>, out: &mut Vec<DVec3>);
}

impl<T: Copy + Into<f64> + Sync> Rows for ArrayView2<'_, T> {
    fn len(&self) -> usize {
        self.nrows()
    }

    fn row(&self, i: usize) -> [f64; 3] {
        [
            self[[i, 0]].into(),
            self[[i, 1]].into(),
            self[[i, 2]].into(),
        ]
    }

    fn first_non_finite(&self, rows: Range<usize>) -> Option<usize> {
        let finite = |r: [f64; 3]| r.iter().all(|x| x.is_finite());
        match self.as_slice() {
            Some(flat) => flat[rows.start * 3..rows.end * 3]
                .par_chunks_exact(3)
                .position_first(|r| !finite([r[0].into(), r[1].into(), r[2].into()]))
                .map(|i| rows.start + i),
            None => rows.into_par_iter().find_first(|&i| !finite(self.row(i))),
        }
    }

    fn extend_points(&self, rows: Range<usize>, out: &mut Vec<DVec3>) {
        match self.as_slice() {
            Some(flat) => out.par_extend(
                flat[rows.start * 3..rows.end * 3]
                    .par_chunks_exact(3)
                    .map(|r| DVec3::new(r[0].into(), r[1].into(), r[2].into())),
            ),
            None => out.par_extend(rows.into_par_iter().map(|i| DVec3::from_array(self.row(i)))),
        }
    }
}

/// Copies the rows of a solved chunk to `out`, from row `start` on.
fn copy_rows<T: Copy + Send + Sync>(out: &mut [T], start: usize, rows: &[[T; 3]]) {
    out[start * 3..(start + rows.len()) * 3]
        .par_chunks_mut(3 * 4096)
        .zip(rows.as_flattened().par_chunks(3 * 4096))
        .for_each(|(dst, src)| dst.copy_from_slice(src));
}

/// The GPU device and its compiled pipelines, kept across solves.
#[pyclass(name = "Solver", module = "alhazen._alhazen", frozen)]
pub struct PySolver {
    /// The backend that runs: GPU or CPU (`auto` is resolved at creation).
    backend: Backend,
    /// The adapter's description, or "cpu".
    adapter: String,
    /// The GPU has `SHADER_F64`.
    f64: bool,
    /// The GPU, for the GPU backend.
    gpu: Option<GpuTurn>,
}

#[pymethods]
impl PySolver {
    #[new]
    #[pyo3(signature = (backend = "gpu"))]
    fn new(py: Python<'_>, backend: &str) -> PyResult<PySolver> {
        let gpu = open_gpu(py, parse_backend(backend)?)?;
        Ok(match gpu {
            Some(gpu) => PySolver {
                backend: Backend::Gpu,
                adapter: gpu.context.describe(),
                f64: has_f64(&gpu),
                gpu: Some(GpuTurn {
                    slot: Mutex::new(Some(gpu)),
                    returned: Condvar::new(),
                }),
            },
            None => PySolver {
                backend: Backend::Cpu,
                adapter: Backend::Cpu.name().to_string(),
                f64: true,
                gpu: None,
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

    /// Solves `points`, an (n, 3) float32 or float64 numpy array of native
    /// byte order and any strides. Returns `(normal, status)`.
    #[pyo3(signature = (points, light, centre, radius, directional, precision))]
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
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyArray1<u8>>)> {
        let precision = match precision {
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
        let sphere = Sphere::new(DVec3::from_array(centre), radius).map_err(py_err)?;
        let light = DVec3::from_array(light);
        let light = if directional {
            Light::Directional(light)
        } else {
            Light::Point(light)
        };
        let setup = Setup::new(sphere, light).map_err(py_err)?;
        let array = points
            .cast::<PyUntypedArray>()
            .map_err(|_| PyValueError::new_err("points: expected a numpy array"))?;
        let shape: Vec<u64> = array.shape().iter().map(|&d| d as u64).collect();
        let n = check_shape(Path::new(POINTS), &shape).map_err(py_err)? as usize;
        let input = if let Ok(a) = array.cast::<PyArray2<f32>>() {
            Input::F32(a)
        } else if let Ok(a) = array.cast::<PyArray2<f64>>() {
            Input::F64(a)
        } else {
            // The numpy type string, e.g. '<i8', as the CLI names it.
            let type_str: String = array.dtype().getattr("str")?.extract()?;
            return Err(py_err(dtype_error(Path::new(POINTS), &type_str)));
        };
        let f32_normals = self.backend == Backend::Gpu && precision == Precision::F32;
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
                self.solve_rows(py, &setup, precision, &rows.as_array(), out, status_out)?;
            }
            Input::F64(a) => {
                let rows = a.try_readonly().map_err(borrowed)?;
                self.solve_rows(py, &setup, precision, &rows.as_array(), out, status_out)?;
            }
        }
        drop(status_rw);
        Ok((normal, status))
    }
}

impl PySolver {
    /// Checks every row, as `alhazen solve` does before solving, then
    /// solves them in chunks of [`CHUNK`] into `normal` and `status`.
    fn solve_rows(
        &self,
        py: Python<'_>,
        setup: &Setup,
        precision: Precision,
        rows: &dyn Rows,
        mut normal: NormalsOut<'_>,
        status: &mut [u8],
    ) -> PyResult<()> {
        let n = rows.len();
        in_chunks(py, n, CHUNK, |range| match rows.first_non_finite(range) {
            Some(row) => finite_row(Path::new(POINTS), row, rows.row(row))
                .map(drop)
                .map_err(py_err),
            None => Ok(()),
        })?;
        let mut chunk = reserve::<DVec3>(CHUNK.min(n), "one chunk of points")?;
        check_headroom(
            CHUNK.min(n) * WORK_BYTES_PER_ROW,
            "the working memory of one chunk",
        )?;
        let mut lent = match &self.gpu {
            Some(turn) => Some(turn.take(py)?),
            None => None,
        };
        let gpu = lent.as_mut().and_then(|l| l.gpu.as_mut());
        let mut solve = PointSolve::new_in(setup, self.backend, gpu, Solver::default(), precision)
            .map_err(py_err)?
            .reading(Path::new(POINTS));
        in_chunks(py, n, CHUNK, |range| {
            let start = range.start;
            chunk.clear();
            rows.extend_points(range.clone(), &mut chunk);
            let solved = solve.solve_chunk(&chunk).map_err(py_err)?;
            status[range].copy_from_slice(&solved.status);
            match (&mut normal, &solved.normals) {
                (NormalsOut::F32(out), Normals::F32(v)) => copy_rows(out, start, v),
                (NormalsOut::F64(out), Normals::F64(v)) => copy_rows(out, start, v),
                _ => {
                    return Err(PyRuntimeError::new_err(
                        "internal error in alhazen (please report it): the backend returned \
                         normals of another element type than expected",
                    ));
                }
            }
            Ok(())
        })
    }
}
