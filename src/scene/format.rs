//! The types of a scene file and what they say.

use std::path::{Path, PathBuf};

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::receivers::ReceiverSpec;
use crate::Backend;
use crate::error::{Error, Result};
use crate::problem::{Light, Setup, Sphere};
use crate::shader::variant::{Output, Solver};

/// The built-in default scene, also shipped as `scenes/default.toml`: what
/// bare `alhazen` renders.
pub const DEFAULT_SCENE_TOML: &str = include_str!("../../scenes/default.toml");

/// Longest side of a grid, in receivers.
pub const MAX_GRID_SIDE: u32 = 16384;

/// Most receiver evaluations (receivers × lights, over all receiver sets)
/// in one scene: four full-size 16384 × 16384 grids.
pub const MAX_SCENE_WORK: u64 = 1 << 30;

/// Most lights in one scene.
pub const MAX_LIGHTS: usize = 16;

/// Longest receiver-set name; names become file names.
pub const MAX_NAME_LEN: usize = 64;

/// A scene: what `alhazen render` reads from a TOML file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Name shown in summaries and map keys; defaults to the file stem.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// The mirrored sphere.
    pub sphere: Sphere,
    /// One or more lights (`[[lights]]` tables).
    pub lights: Vec<SceneLight>,
    /// One or more receiver sets (`[[receivers]]` tables).
    pub receivers: Vec<ReceiverSpec>,
    /// What to compute and write; see [`SceneOutput`].
    #[serde(default = "SceneOutput::defaults")]
    pub outputs: Vec<SceneOutput>,
    /// Where to solve.
    #[serde(default)]
    pub backend: Backend,
    /// The kernel's root finder.
    #[serde(default)]
    pub solver: Solver,
    /// The GPU kernel's precision: `f32` (default) or `f64` (f64 end to
    /// end; needs `SHADER_F64`).
    #[serde(default)]
    pub precision: crate::shader::variant::Precision,
    /// Where the scene came from, for messages: a path or `built-in default`.
    #[serde(skip)]
    pub source: String,
    /// Directory that relative paths in the scene are resolved against.
    #[serde(skip)]
    pub base_dir: PathBuf,
}

/// One light of a scene: exactly one of `position` (a point light) and
/// `direction` (a light at infinity, from the scene towards the light).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneLight {
    /// Position of a point light, world coordinates.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position: Option<DVec3>,
    /// Direction towards a light at infinity (any non-zero length).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub direction: Option<DVec3>,
    /// Point light: radiant intensity (power per steradian). Directional
    /// light: irradiance of the beam, normal to it. Default 1.
    #[serde(default = "one")]
    pub intensity: f64,
}

fn one() -> f64 {
    1.0
}

impl SceneLight {
    /// The light, or a message about what is wrong and the field it names.
    fn light(&self) -> std::result::Result<Light, (&'static str, String)> {
        match (self.position, self.direction) {
            (Some(p), None) => Ok(Light::Point(p)),
            (None, Some(d)) => Ok(Light::Directional(d)),
            (Some(_), Some(_)) => Err((
                "position",
                "give either `position` (a point light) or `direction` (a light at \
                 infinity), not both"
                    .into(),
            )),
            (None, None) => Err((
                "position",
                "missing: give `position` (a point light) or `direction` (a light at infinity)"
                    .into(),
            )),
        }
    }
}

/// One thing a scene asks for: a kernel [`Output`] (named by
/// [`Output::name`]) or `error`, the GPU-vs-CPU angular error map, which
/// needs the CPU reference and the GPU's normals.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
#[non_exhaustive]
pub enum SceneOutput {
    /// A per-receiver output of the kernel.
    Kernel(Output),
    /// The angular error of the GPU's normal against the CPU f64 reference.
    Error,
}

impl SceneOutput {
    /// Every output a scene can ask for.
    pub fn all() -> Vec<SceneOutput> {
        let mut all: Vec<SceneOutput> = Output::ALL.iter().map(|&o| Self::Kernel(o)).collect();
        all.push(SceneOutput::Error);
        all
    }

    /// What a scene without `outputs` gets.
    pub fn defaults() -> Vec<SceneOutput> {
        vec![
            SceneOutput::Kernel(Output::Normal),
            SceneOutput::Kernel(Output::Mask),
            SceneOutput::Kernel(Output::Irradiance),
            SceneOutput::Error,
        ]
    }

    /// The name, as in scene files and output file names.
    pub fn name(self) -> &'static str {
        match self {
            SceneOutput::Kernel(o) => o.name(),
            SceneOutput::Error => "error",
        }
    }
}

impl TryFrom<String> for SceneOutput {
    type Error = String;

    fn try_from(name: String) -> std::result::Result<Self, String> {
        SceneOutput::all()
            .into_iter()
            .find(|o| o.name() == name)
            .ok_or_else(|| {
                let names: Vec<_> = SceneOutput::all().iter().map(|o| o.name()).collect();
                format!(
                    "unknown output `{name}`, expected one of {}",
                    names.join(", ")
                )
            })
    }
}

impl From<SceneOutput> for String {
    fn from(o: SceneOutput) -> String {
        o.name().to_string()
    }
}

/// One validated light with its intensity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LitSetup {
    /// Sphere and light.
    pub setup: Setup,
    /// See [`SceneLight::intensity`].
    pub intensity: f64,
}

impl Scene {
    /// The name shown in summaries: `name`, else the file stem of `source`.
    pub fn display_name(&self) -> String {
        if let Some(name) = &self.name {
            return name.clone();
        }
        Path::new(&self.source)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .filter(|s| !s.is_empty() && self.source != "built-in default")
            .unwrap_or_else(|| "default".into())
    }

    /// True when the scene asks for `output`.
    pub fn wants(&self, output: SceneOutput) -> bool {
        self.outputs.contains(&output)
    }

    /// The validated lights with the sphere.
    pub fn setups(&self) -> Result<Vec<LitSetup>> {
        self.lights
            .iter()
            .enumerate()
            .map(|(i, l)| {
                let light = l
                    .light()
                    .map_err(|(f, m)| self.err(format!("lights[{i}].{f}"), m))?;
                let field = match light {
                    Light::Point(_) => "position",
                    Light::Directional(_) => "direction",
                };
                let setup = Setup::new(self.sphere, light)
                    .map_err(|e| self.err(format!("lights[{i}].{field}"), e.to_string()))?;
                Ok(LitSetup {
                    setup,
                    intensity: l.intensity,
                })
            })
            .collect()
    }

    pub(crate) fn err(&self, field: impl Into<String>, message: impl Into<String>) -> Error {
        Error::Scene {
            scene: self.source.clone(),
            field: field.into(),
            message: message.into(),
        }
    }

    /// The `.npy` path of a points set, resolved against [`Scene::base_dir`].
    pub fn resolve(&self, path: &Path) -> PathBuf {
        if path.is_absolute() {
            path.to_path_buf()
        } else {
            self.base_dir.join(path)
        }
    }
}
