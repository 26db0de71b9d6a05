//! The scene format: what `alhazen render` reads from TOML. It parses and
//! validates, nothing else.
//!
//! A [`Scene`] holds the sphere, one or more lights, receiver sets (plane
//! grids, environment grids, `.npy` points), the outputs wanted, the backend
//! and the solver. Every table rejects unknown keys, and [`Scene::validate`]
//! checks every value, naming the offending field in [`Error::Scene`]. The
//! `docs/cli.md` documents the format.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

mod format;
mod receivers;
mod validate;

pub use format::*;
pub use receivers::*;

impl Scene {
    /// Parses and validates a scene from TOML text. `source` names it in
    /// messages and `base_dir` resolves its relative paths.
    pub fn from_toml(text: &str, source: &str, base_dir: &Path) -> Result<Scene> {
        let mut scene: Scene = toml::from_str(text).map_err(|e| Error::BadFile {
            path: PathBuf::from(source),
            message: format!("not a valid scene: {e}"),
        })?;
        scene.source = source.to_string();
        scene.base_dir = base_dir.to_path_buf();
        scene.validate()?;
        Ok(scene)
    }

    /// Reads, parses and validates a scene file.
    pub fn load(path: &Path) -> Result<Scene> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::bad_file(path, crate::error::io_message(&e)))?;
        let base_dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        Scene::from_toml(&text, &path.display().to_string(), &base_dir)
    }

    /// The built-in default scene ([`DEFAULT_SCENE_TOML`]).
    pub fn default_scene() -> Result<Scene> {
        Scene::from_toml(DEFAULT_SCENE_TOML, "built-in default", Path::new("."))
    }

    /// Sets the resolution of every grid, e.g. for a quick preview.
    pub fn set_grid_resolution(&mut self, resolution: [u32; 2]) -> Result<()> {
        for r in &mut self.receivers {
            if let Some(res) = r.resolution_mut() {
                *res = resolution;
            }
        }
        self.validate()
    }
}
