//! `alhazen._alhazen`: the native half of the Python package.
//!
//! The Python half (`alhazen/__init__.py`) holds the documented API and
//! turns array-likes into numpy arrays; this module checks and solves them
//! through the library, so that results and messages are those of
//! `alhazen solve`:
//!
//! * the points are checked with the library's own checks
//!   ([`alhazen::io::check_shape`], [`alhazen::io::dtype_error`],
//!   [`alhazen::io::finite_row`]), naming the argument `points` where
//!   the CLI names the file;
//! * they are solved by one [`PointSolve`] in chunks of [`CHUNK`] rows, each
//!   written straight into the preallocated numpy outputs, so that memory
//!   stays at the input and output arrays plus one chunk;
//! * the GIL is released while the GPU or the CPU works, and a panic is
//!   caught and raised as `RuntimeError`: none crosses into Python.
//!
//! Library errors become `ValueError` for bad input
//! ([`ErrorCategory::Input`]), else `RuntimeError` (no usable GPU, a GPU
//! failure), with the library's message, which is what the CLI prints after
//! `error: `.

mod probe;

use std::ops::Range;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

use alhazen::io::{check_shape, dtype_error, finite_row};
use alhazen::render::RenderOptions;
use alhazen::scene::Scene;
use alhazen::solve::PointSolve;
use alhazen::{
    Backend, ErrorCategory, GpuSolver, Light, Normals, Precision, Setup, Solver, Sphere,
};
use glam::DVec3;
use numpy::ndarray::{ArrayView2, ArrayViewMut1, ArrayViewMut2, s};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

/// Rows converted and solved at a time: 2²⁰ receivers, 24 MiB of f64
/// points, whatever the length of the input.
const CHUNK: usize = 1 << 20;

/// What the messages call the receivers, where the CLI names the file.
const POINTS: &str = "points";

/// A library error as a Python exception: `ValueError` for bad input,
/// `RuntimeError` (with what to do) for a missing GPU and anything else.
fn py_err(e: alhazen::Error) -> PyErr {
    let message = e.to_string();
    match (e.category(), &e) {
        (ErrorCategory::Input, _) => PyValueError::new_err(message),
        (_, alhazen::Error::NoAdapter { .. }) => PyRuntimeError::new_err(format!(
            "{message}: install a Vulkan driver (on Debian/Ubuntu: `apt-get install \
             libvulkan1 mesa-vulkan-drivers` for lavapipe), set ALHAZEN_BACKEND to another \
             wgpu backend, or use backend=\"cpu\""
        )),
        _ => PyRuntimeError::new_err(message),
    }
}

/// Runs `f` without the GIL, turning a panic into `RuntimeError`.
fn detached<T: Send>(py: Python<'_>, f: impl FnOnce() -> alhazen::Result<T> + Send) -> PyResult<T> {
    let result = py.detach(|| catch_unwind(AssertUnwindSafe(f)));
    match result {
        Ok(r) => r.map_err(py_err),
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(PyRuntimeError::new_err(format!(
                "internal error in alhazen (please report it): {what}"
            )))
        }
    }
}

/// An array that other Rust code holds mutably: an error, not a panic.
fn borrowed(e: numpy::BorrowError) -> PyErr {
    PyRuntimeError::new_err(format!("an array is borrowed mutably elsewhere: {e}"))
}

fn parse_backend(backend: &str) -> PyResult<Backend> {
    backend.parse().map_err(PyValueError::new_err)
}

/// Opens the GPU for `backend`: none for the CPU, and for `auto` none
/// (with a Python warning) when no adapter opens.
fn open_gpu(py: Python<'_>, backend: Backend) -> PyResult<Option<GpuSolver>> {
    if backend == Backend::Cpu {
        return Ok(None);
    }
    match detached(py, GpuSolver::open) {
        Ok(gpu) => Ok(Some(gpu)),
        Err(e) if backend == Backend::Auto => {
            let message = format!("{}; falling back to the CPU reference", e.value(py));
            let warning = py.get_type::<pyo3::exceptions::PyRuntimeWarning>();
            PyErr::warn(py, &warning, &std::ffi::CString::new(message)?, 1)?;
            Ok(None)
        }
        Err(e) => Err(e),
    }
}

/// The normals output of one solve, matching the backend's element type.
enum NormalsOut<'a> {
    F32(ArrayViewMut2<'a, f32>),
    F64(ArrayViewMut2<'a, f64>),
}

/// Receivers as f64 rows, from a float32 or float64 array of any layout
/// (a C-contiguous one read as one slice).
trait Rows: Sync {
    fn len(&self) -> usize;
    fn row(&self, i: usize) -> [f64; 3];
    /// The first row with a coordinate that is not finite.
    fn first_non_finite(&self) -> Option<usize>;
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

    fn first_non_finite(&self) -> Option<usize> {
        match self.as_slice() {
            Some(flat) => flat
                .iter()
                .position(|&x| !x.into().is_finite())
                .map(|i| i / 3),
            None => (0..self.nrows()).find(|&i| !self.row(i).iter().all(|x| x.is_finite())),
        }
    }

    fn extend_points(&self, rows: Range<usize>, out: &mut Vec<DVec3>) {
        match self.as_slice() {
            Some(flat) => out.extend(
                flat[rows.start * 3..rows.end * 3]
                    .chunks_exact(3)
                    .map(|r| DVec3::new(r[0].into(), r[1].into(), r[2].into())),
            ),
            None => out.extend(rows.map(|i| DVec3::from_array(self.row(i)))),
        }
    }
}

/// Checks every row, as `alhazen solve` does before solving, then solves
/// them in chunks of [`CHUNK`] into `normal` and `status`.
fn solve_into(
    mut solve: PointSolve<'_>,
    points: &dyn Rows,
    mut normal: NormalsOut<'_>,
    mut status: ArrayViewMut1<'_, u8>,
) -> alhazen::Result<()> {
    let n = points.len();
    if let Some(row) = points.first_non_finite() {
        finite_row(Path::new(POINTS), row, points.row(row))?;
    }
    let mut chunk: Vec<DVec3> = Vec::with_capacity(CHUNK.min(n));
    for start in (0..n).step_by(CHUNK) {
        let end = (start + CHUNK).min(n);
        chunk.clear();
        points.extend_points(start..end, &mut chunk);
        let solved = solve.solve_chunk(&chunk)?;
        let mut codes = status.slice_mut(s![start..end]);
        match codes.as_slice_mut() {
            Some(out) => out.copy_from_slice(&solved.status),
            None => codes
                .iter_mut()
                .zip(&solved.status)
                .for_each(|(o, &c)| *o = c),
        }
        match (&mut normal, &solved.normals) {
            (NormalsOut::F32(out), Normals::F32(v)) => copy_rows(out, start, v),
            (NormalsOut::F64(out), Normals::F64(v)) => copy_rows(out, start, v),
            _ => {
                return Err(alhazen::Error::InvalidInput(
                    "the backend returned normals of another element type than expected (a bug)"
                        .into(),
                ));
            }
        }
    }
    Ok(())
}

fn copy_rows<T: Copy>(out: &mut ArrayViewMut2<'_, T>, start: usize, rows: &[[T; 3]]) {
    let mut block = out.slice_mut(s![start..start + rows.len(), ..]);
    if let Some(flat) = block.as_slice_mut() {
        flat.copy_from_slice(rows.as_flattened());
        return;
    }
    for (mut dst, src) in block.rows_mut().into_iter().zip(rows) {
        dst[0] = src[0];
        dst[1] = src[1];
        dst[2] = src[2];
    }
}

/// The GPU device and its compiled pipelines, kept across solves.
#[pyclass(name = "Solver", module = "alhazen._alhazen")]
struct PySolver {
    /// The backend that runs: GPU or CPU (`auto` is resolved at creation).
    backend: Backend,
    gpu: Option<GpuSolver>,
}

#[pymethods]
impl PySolver {
    #[new]
    #[pyo3(signature = (backend = "gpu"))]
    fn new(py: Python<'_>, backend: &str) -> PyResult<PySolver> {
        let gpu = open_gpu(py, parse_backend(backend)?)?;
        let backend = if gpu.is_some() {
            Backend::Gpu
        } else {
            Backend::Cpu
        };
        Ok(PySolver { backend, gpu })
    }

    /// The adapter, e.g. "llvmpipe (...) (Vulkan, Cpu, ...)", or "cpu".
    #[getter]
    fn adapter(&self) -> String {
        match &self.gpu {
            Some(gpu) => gpu.context.describe(),
            None => Backend::Cpu.name().to_string(),
        }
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
        reason = "the Python keywords, checked here"
    )]
    fn solve<'py>(
        &mut self,
        py: Python<'py>,
        points: &Bound<'py, PyAny>,
        light: [f64; 3],
        centre: [f64; 3],
        radius: f64,
        directional: bool,
        precision: &str,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyArray1<u8>>)> {
        let precision: Precision = match precision {
            "f32" => Precision::F32,
            "f64" => Precision::F64,
            other => {
                return Err(PyValueError::new_err(format!(
                    "precision must be \"f32\" or \"f64\", not {other:?}"
                )));
            }
        };
        if precision == Precision::F64
            && let Some(gpu) = &self.gpu
            && !alhazen::solve::has_f64(gpu)
        {
            return Err(PyRuntimeError::new_err(format!(
                "the GPU adapter lacks SHADER_F64, which precision=\"f64\" on the GPU needs ({}); \
                 use backend=\"cpu\" for the f64 reference",
                gpu.context.describe()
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
        let status = PyArray1::<u8>::zeros(py, n, false);
        let gpu_normals = self.backend == Backend::Gpu && precision == Precision::F32;
        let normal = if gpu_normals {
            PyArray2::<f32>::zeros(py, [n, 3], false).into_any()
        } else {
            PyArray2::<f64>::zeros(py, [n, 3], false).into_any()
        };
        let gpu = self.gpu.as_mut();
        let backend = self.backend;
        let mut status_rw = status.try_readwrite().map_err(borrowed)?;
        let status_view = status_rw.as_array_mut();
        let run = |rows: &dyn Rows| -> PyResult<()> {
            let (mut f32_rw, mut f64_rw);
            let out = if gpu_normals {
                f32_rw = normal
                    .cast::<PyArray2<f32>>()?
                    .try_readwrite()
                    .map_err(borrowed)?;
                NormalsOut::F32(f32_rw.as_array_mut())
            } else {
                f64_rw = normal
                    .cast::<PyArray2<f64>>()?
                    .try_readwrite()
                    .map_err(borrowed)?;
                NormalsOut::F64(f64_rw.as_array_mut())
            };
            detached(py, move || {
                let solve = PointSolve::new_in(&setup, backend, gpu, Solver::default(), precision)?
                    .reading(Path::new(POINTS));
                solve_into(solve, rows, out, status_view)
            })
        };
        if let Ok(a) = array.cast::<PyArray2<f32>>() {
            run(&a.try_readonly().map_err(borrowed)?.as_array())?;
        } else if let Ok(a) = array.cast::<PyArray2<f64>>() {
            run(&a.try_readonly().map_err(borrowed)?.as_array())?;
        } else {
            // The numpy type string, e.g. '<i8', as the CLI names it.
            let type_str: String = array.dtype().getattr("str")?.extract()?;
            return Err(py_err(dtype_error(Path::new(POINTS), &type_str)));
        }
        drop(status_rw);
        Ok((normal, status))
    }
}

/// Renders a scene: from the file `path`, or from TOML `text` (relative
/// paths resolved from the working directory). Writes into `out_dir`: the
/// `.npz` arrays and `summary.json`, and the PNG maps when `maps`. Returns
/// the summary as JSON and every file written.
#[pyfunction]
#[pyo3(signature = (path, text, out_dir, maps, resolution, backend))]
fn render(
    py: Python<'_>,
    path: Option<PathBuf>,
    text: Option<String>,
    out_dir: PathBuf,
    maps: bool,
    resolution: Option<[u32; 2]>,
    backend: &str,
) -> PyResult<(String, Vec<PathBuf>)> {
    let backend = parse_backend(backend)?;
    let mut scene = match (path, text) {
        (Some(path), _) => Scene::load(&path),
        (None, Some(text)) => Scene::from_toml(&text, "scene", Path::new(".")),
        (None, None) => Err(alhazen::Error::InvalidInput(
            "scene: give a TOML file or TOML text".into(),
        )),
    }
    .map_err(py_err)?;
    if let Some(resolution) = resolution {
        scene.set_grid_resolution(resolution).map_err(py_err)?;
    }
    let mut gpu = open_gpu(py, backend)?;
    let mut options = RenderOptions::new(out_dir);
    options.npz = true;
    options.maps = maps;
    options.backend = Some(backend);
    let rendered = detached(py, || {
        alhazen::render::render(&scene, &options, gpu.as_mut())
    })?;
    let summary = serde_json::to_string(&rendered.summary)
        .map_err(|e| PyRuntimeError::new_err(format!("summary as JSON: {e}")))?;
    Ok((summary, rendered.files))
}

/// The native module.
#[pymodule]
fn _alhazen(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySolver>()?;
    m.add_function(wrap_pyfunction!(render, m)?)?;
    m.add_function(wrap_pyfunction!(probe::probe_unwrap, m)?)?;
    m.add_function(wrap_pyfunction!(probe::probe_ball, m)?)?;
    m.add("CHUNK_ROWS", CHUNK)?;
    Ok(())
}
