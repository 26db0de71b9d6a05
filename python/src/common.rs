//! What every native function of the package shares: library errors as
//! Python exceptions, work with the GIL released and panics caught, work in
//! chunks with Ctrl-C checked between them, fallible allocation, and
//! warnings at the caller's line.

use std::ops::Range;
use std::panic::{AssertUnwindSafe, catch_unwind};

use alhazen::{Backend, ErrorCategory, GpuSolver};
use numpy::{Element, PyArray};
use pyo3::exceptions::{
    PyFileExistsError, PyFileNotFoundError, PyIsADirectoryError, PyMemoryError,
    PyNotADirectoryError, PyOSError, PyPermissionError, PyRuntimeError, PyValueError,
};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

/// What to do without a GPU adapter, in the package's words.
pub const NO_ADAPTER_HINT: &str = "install a Vulkan driver (on Debian/Ubuntu: `apt-get install \
     libvulkan1 mesa-vulkan-drivers` for lavapipe), set WGPU_BACKEND to another wgpu backend, \
     or use backend=\"cpu\"";

/// A library error as a Python exception: `ValueError` for bad input,
/// `RuntimeError` (with what to do) for a missing GPU, an `OSError` of the
/// matching subclass for a file that cannot be read or written, else
/// `RuntimeError`; always with the library's message.
pub fn py_err(e: alhazen::Error) -> PyErr {
    let message = e.to_string();
    match (&e, e.category()) {
        (alhazen::Error::NoAdapter { .. }, _) => {
            PyRuntimeError::new_err(format!("{message}: {NO_ADAPTER_HINT}"))
        }
        (_, ErrorCategory::Input) => PyValueError::new_err(message),
        (alhazen::Error::Write { error, .. } | alhazen::Error::Io(error), _) => {
            os_error(error.kind(), message)
        }
        _ => PyRuntimeError::new_err(message),
    }
}

/// The `OSError` subclass Python raises for an I/O error of `kind`.
fn os_error(kind: std::io::ErrorKind, message: String) -> PyErr {
    use std::io::ErrorKind as K;
    match kind {
        K::NotFound => PyFileNotFoundError::new_err(message),
        K::PermissionDenied | K::ReadOnlyFilesystem => PyPermissionError::new_err(message),
        K::IsADirectory => PyIsADirectoryError::new_err(message),
        K::NotADirectory => PyNotADirectoryError::new_err(message),
        K::AlreadyExists => PyFileExistsError::new_err(message),
        K::OutOfMemory => PyMemoryError::new_err(message),
        _ => PyOSError::new_err(message),
    }
}

/// `RuntimeError` for a panic caught in native code: none reaches Python.
fn panic_err(panic: Box<dyn std::any::Any + Send>) -> PyErr {
    let what = panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into());
    PyRuntimeError::new_err(format!(
        "internal error in alhazen (please report it): {what}"
    ))
}

/// Runs `f` with the GIL released, a panic raised as `RuntimeError`.
/// (Library errors become exceptions through [`py_err`], which needs no
/// GIL: the exception is made when it is raised.)
pub fn detached<T: Send>(py: Python<'_>, f: impl FnOnce() -> PyResult<T> + Send) -> PyResult<T> {
    match py.detach(|| catch_unwind(AssertUnwindSafe(f))) {
        Ok(r) => r,
        Err(panic) => Err(panic_err(panic)),
    }
}

/// Runs `f` on `0..n` in ranges of at most `chunk`, each with the GIL
/// released, and runs Python's signal handlers before each range: Ctrl-C
/// raises `KeyboardInterrupt` within one range, and the caller drops the
/// work done so far.
pub fn in_chunks(
    py: Python<'_>,
    n: usize,
    chunk: usize,
    mut f: impl FnMut(Range<usize>) -> PyResult<()> + Send,
) -> PyResult<()> {
    for start in (0..n).step_by(chunk.max(1)) {
        py.check_signals()?;
        let rows = start..(start + chunk).min(n);
        detached(py, || f(rows))?;
    }
    Ok(())
}

/// An array that other Rust code holds mutably: an error, not a panic.
pub fn borrowed(e: impl std::fmt::Display) -> PyErr {
    PyRuntimeError::new_err(format!("an array is borrowed mutably elsewhere: {e}"))
}

/// A zeroed numpy array, or `MemoryError` when numpy cannot allocate it.
pub fn zeros<'py, T: Element, const D: usize>(
    py: Python<'py>,
    shape: [usize; D],
) -> PyResult<Bound<'py, PyArray<T, numpy::ndarray::Dim<[usize; D]>>>>
where
    [usize; D]: numpy::ndarray::IntoDimension<Dim = numpy::ndarray::Dim<[usize; D]>>,
    numpy::ndarray::Dim<[usize; D]>: numpy::ndarray::Dimension,
{
    let shape = PyTuple::new(py, shape)?;
    let array = py
        .import("numpy")?
        .getattr("zeros")?
        .call1((shape, numpy::dtype::<T>(py)))?;
    Ok(array.cast_into::<PyArray<T, _>>()?)
}

/// A vector with room for `n` elements, or `MemoryError`: Rust aborts the
/// process when an allocation fails, so large buffers are reserved here.
pub fn reserve<T>(n: usize, what: &str) -> PyResult<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(n).map_err(|_| {
        PyMemoryError::new_err(format!(
            "cannot allocate {} MiB for {what}",
            (n as u128 * size_of::<T>() as u128).div_ceil(1 << 20)
        ))
    })?;
    Ok(v)
}

/// Checks that `bytes` of memory can be had now (then frees them): the
/// working memory that the library allocates while it solves one chunk,
/// which Rust could not otherwise report as `MemoryError`.
pub fn check_headroom(bytes: usize, what: &str) -> PyResult<()> {
    reserve::<u8>(bytes, what).map(drop)
}

/// Issues `message` as a warning of `category` at the first caller outside
/// the package (`alhazen._checks.warn`): an exception if warnings are
/// errors.
pub fn warn(py: Python<'_>, category: &Bound<'_, PyAny>, message: &str) -> PyResult<()> {
    py.import("alhazen._checks")?
        .getattr("warn")?
        .call1((message, category))?;
    Ok(())
}

/// The backend named by a Python argument.
pub fn parse_backend(backend: &str) -> PyResult<Backend> {
    backend.parse().map_err(PyValueError::new_err)
}

/// Opens the GPU that `backend` resolves to
/// ([`alhazen::solve::open_backend`], the library's one decision): none for
/// the CPU; for `auto`, none (with a `RuntimeWarning` that says why) without
/// a hardware GPU. An error that is not the GPU's absence, such as an
/// unknown name in `WGPU_BACKEND`, is raised for `auto` too.
pub fn open_gpu(py: Python<'_>, backend: Backend) -> PyResult<Option<GpuSolver>> {
    let opened = py
        .detach(|| catch_unwind(|| alhazen::solve::open_backend(backend, alhazen::Precision::F32)));
    match opened {
        Ok(Ok(opened)) => {
            if let Some(note) = &opened.note {
                let hint = match &opened.fallback {
                    Some(alhazen::Error::NoAdapter { .. }) => {
                        format!(" (for the GPU: {NO_ADAPTER_HINT})")
                    }
                    _ => String::new(),
                };
                let category = py.get_type::<pyo3::exceptions::PyRuntimeWarning>();
                warn(py, category.as_any(), &format!("{note}{hint}"))?;
            }
            Ok(opened.gpu)
        }
        Ok(Err(e)) => Err(py_err(e)),
        Err(panic) => Err(panic_err(panic)),
    }
}
