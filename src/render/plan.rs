//! What a render will do, decided before anything is solved or written: the
//! backend, the quantities to compute, the lights, the notes for the user
//! and the names of the output files.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::problem::LocalLight;
use crate::render::paint::Painter;
use crate::scene::{LitSetup, ReceiverSpec, Scene, SceneOutput};
use crate::shader::variant::Output;
use crate::solve::{Backend, BandLight, Wanted};

/// The decisions of one render.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The backend that runs: [`Backend::Gpu`] or [`Backend::Cpu`].
    pub backend: Backend,
    /// The validated lights with their intensities.
    pub setups: Vec<LitSetup>,
    /// The same lights as band solves take them.
    pub lights: Vec<BandLight>,
    /// The quantities the backend computes.
    pub wanted: Wanted,
    /// The error map (and the CPU reference it needs) is computed.
    pub error: bool,
    /// Things the user should know: outputs skipped and why.
    pub notes: Vec<String>,
    /// Every input of the render, so that no output overwrites one.
    pub inputs: Vec<PathBuf>,
    /// The output directory.
    pub out_dir: PathBuf,
    /// Write the raw arrays.
    pub npz: bool,
}

impl Plan {
    /// The plan for `scene` with `backend` (the scene's unless overridden),
    /// when a GPU is available or not.
    pub fn new(
        scene: &Scene,
        backend: Backend,
        have_gpu: bool,
        out_dir: &Path,
        npz: bool,
    ) -> Result<Plan> {
        let setups = scene.setups()?;
        let mut notes = Vec::new();
        let backend = match (backend, have_gpu) {
            (Backend::Cpu, _) => Backend::Cpu,
            (_, true) => Backend::Gpu,
            (Backend::Gpu, false) => {
                return Err(Error::NoAdapter {
                    backend: "GPU".into(),
                });
            }
            (Backend::Auto, false) => {
                notes.push("no GPU: the maps come from the CPU reference".into());
                Backend::Cpu
            }
        };
        let mut error = scene.wants(SceneOutput::Error);
        if error && backend == Backend::Cpu {
            error = false;
            notes.push(
                "the error map compares the GPU with the CPU reference; it was skipped because \
                 the CPU rendered the maps"
                    .into(),
            );
        }
        let wants = |o: Output| scene.wants(SceneOutput::Kernel(o));
        let wanted = Wanted {
            normal: wants(Output::Normal) || error,
            point: wants(Output::Point),
            path_length: wants(Output::PathLength),
            incidence: wants(Output::Incidence),
            irradiance: wants(Output::Irradiance),
        };
        let lights = setups
            .iter()
            .map(|s| {
                Ok(BandLight {
                    light: s.setup.local_light()?,
                    sphere: scene.sphere,
                    intensity: s.intensity,
                })
            })
            .collect::<Result<_>>()?;
        let inputs = std::iter::once(PathBuf::from(&scene.source))
            .chain(scene.receivers.iter().filter_map(|r| match r {
                ReceiverSpec::Points(p) => Some(scene.resolve(&p.path)),
                _ => None,
            }))
            .collect();
        Ok(Plan {
            backend,
            setups,
            lights,
            wanted,
            error,
            notes,
            inputs,
            out_dir: out_dir.to_path_buf(),
            npz,
        })
    }

    /// Number of lights.
    pub fn lights_len(&self) -> usize {
        self.lights.len()
    }

    /// The sphere-local light `l`.
    pub fn light(&self, l: usize) -> &LocalLight {
        &self.lights[l].light
    }

    /// Fails if `path` would overwrite an input.
    pub fn check_output(&self, path: &Path) -> Result<()> {
        let inputs: Vec<&Path> = self.inputs.iter().map(|p| p.as_path()).collect();
        crate::io::refuse_overwrite(path, &inputs)
    }

    /// `NAME` or `NAME.lightK` for a per-light file.
    pub fn file_stem(&self, set: &str, light: Option<usize>) -> String {
        match light {
            Some(l) if self.lights_len() > 1 => format!("{set}.light{}", l + 1),
            _ => set.to_string(),
        }
    }

    /// The PNG of one map of set `set`.
    pub fn map_path(&self, set: &str, painter: &Painter) -> PathBuf {
        let stem = match painter {
            Painter::TotalIrradiance(_) => set.to_string(),
            p => self.file_stem(set, p.light()),
        };
        self.out_dir
            .join(format!("{stem}.{}.png", painter.output_name()))
    }

    /// The `.npz` of set `set` for light `l`.
    pub fn npz_path(&self, set: &str, l: usize) -> PathBuf {
        self.out_dir
            .join(format!("{}.npz", self.file_stem(set, Some(l))))
    }
}
