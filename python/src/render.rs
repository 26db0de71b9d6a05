//! `alhazen._alhazen.render`: a scene rendered as `alhazen render --npz`
//! renders it, on the GPU of a [`PySolver`] (kept across calls) or on one
//! opened for this render.

use std::path::{Path, PathBuf};

use alhazen::render::RenderOptions;
use alhazen::scene::Scene;
use pyo3::exceptions::{PyRuntimeError, PyUserWarning, PyValueError};
use pyo3::prelude::*;

use crate::common::{detached, open_gpu, parse_backend, py_err, warn};
use crate::solver::PySolver;

/// The key of the summary in the package's result, which a receiver set's
/// key (its file stem) must not take.
const SUMMARY_KEY: &str = "summary";

/// Refuses a receiver set whose result key would be [`SUMMARY_KEY`]: with
/// one light, the key is the set's name.
fn check_keys(scene: &Scene) -> PyResult<()> {
    if scene.lights.len() != 1 {
        return Ok(());
    }
    match scene.receivers.iter().position(|r| r.name() == SUMMARY_KEY) {
        Some(i) => Err(py_err(alhazen::Error::Scene {
            scene: scene.source.clone(),
            field: format!("receivers[{i}].name"),
            message: format!(
                "`{SUMMARY_KEY}` is the key of the summary in the result of alhazen.render; \
                 give the receiver set another `name`"
            ),
        })),
        None => Ok(()),
    }
}

/// Renders a scene: from the file `path`, or from TOML `text` (relative
/// paths resolved from the working directory). Writes into `out_dir`: the
/// `.npz` arrays and `summary.json`, and the PNG maps when `maps`. Runs on
/// `solver`'s device and backend when given (its GPU lent for the render),
/// else opens `backend`. Returns the summary as JSON and every file
/// written.
#[pyfunction]
#[pyo3(signature = (path, text, out_dir, maps, resolution, backend, solver = None))]
#[expect(
    clippy::too_many_arguments,
    reason = "the Python keywords, checked by alhazen._checks"
)]
pub fn render(
    py: Python<'_>,
    path: Option<PathBuf>,
    text: Option<String>,
    out_dir: PathBuf,
    maps: bool,
    resolution: Option<[u32; 2]>,
    backend: &str,
    solver: Option<PyRef<'_, PySolver>>,
) -> PyResult<(String, Vec<PathBuf>)> {
    let backend = match &solver {
        Some(solver) => solver.requested(),
        None => parse_backend(backend)?,
    };
    let mut scene = match (path, text) {
        (Some(path), None) => Scene::load(&path),
        (None, Some(text)) => Scene::from_toml(&text, "scene", Path::new(".")),
        _ => {
            return Err(PyValueError::new_err(
                "scene: give either a TOML file or TOML text",
            ));
        }
    }
    .map_err(py_err)?;
    if let Some(resolution) = resolution {
        scene
            .set_grid_resolution(resolution)
            .map_err(|e| PyValueError::new_err(format!("resolution: {e}")))?;
        if scene.receivers.iter().all(|r| r.resolution().is_none()) {
            let category = py.get_type::<PyUserWarning>();
            warn(
                py,
                category.as_any(),
                "resolution: the scene has only points receivers, which have no resolution; \
                 it is ignored",
            )?;
        }
    }
    check_keys(&scene)?;
    let mut options = RenderOptions::new(out_dir);
    options.npz = true;
    options.maps = maps;
    options.backend = Some(backend);
    let run = |gpu: Option<&mut alhazen::GpuSolver>| {
        detached(py, || {
            alhazen::render::render(&scene, &options, gpu).map_err(py_err)
        })
    };
    let rendered = match &solver {
        Some(solver) => solver.with_gpu(py, run)?,
        None => run(open_gpu(py, backend)?.as_mut())?,
    };
    let summary = serde_json::to_string(&rendered.summary)
        .map_err(|e| PyRuntimeError::new_err(format!("summary as JSON: {e}")))?;
    Ok((summary, rendered.files))
}
