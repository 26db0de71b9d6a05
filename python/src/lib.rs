//! `alhazen._alhazen`: the native half of the Python package.
//!
//! The Python half (`alhazen/__init__.py`) holds the documented API and
//! checks every argument's type and form (`alhazen/_checks.py`); this
//! module checks the values with the library's own checks and solves them
//! through the library, so that results and messages are those of
//! `alhazen solve` and `alhazen render`:
//!
//! * [`solver`]: `Solver`, points in chunks into preallocated numpy arrays;
//! * [`render`]: `render`, a scene's arrays and summary;
//! * [`common`]: what they share: library errors as exceptions
//!   ([`common::py_err`]: `ValueError` for bad input, `RuntimeError` with
//!   the install hint for a missing GPU, `OSError` subclasses for files,
//!   `MemoryError` for allocations), work with the GIL released and panics
//!   caught ([`common::detached`]), chunks with Ctrl-C checked between them
//!   ([`common::in_chunks`]), fallible allocation, and warnings at the
//!   caller's line. No panic crosses into Python.

mod common;
mod probe;
mod render;
mod solver;

use pyo3::prelude::*;

/// The native module.
#[pymodule]
fn _alhazen(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("CHUNK_ROWS", solver::CHUNK)?;
    m.add_class::<solver::PySolver>()?;
    m.add_function(wrap_pyfunction!(render::render, m)?)?;
    m.add_function(wrap_pyfunction!(probe::probe_unwrap, m)?)?;
    m.add_function(wrap_pyfunction!(probe::probe_ball, m)?)?;
    Ok(())
}
