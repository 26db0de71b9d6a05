//! What a render will do, decided before anything is solved or written: the
//! backend, the quantities to compute, the lights, the notes for the user
//! and the names of the output files.

use std::path::{Path, PathBuf};

use crate::Backend;
use crate::error::{Error, Result};
use crate::problem::LocalLight;
use crate::render::paint::Painter;
use crate::scene::{ReceiverSpec, Scene, SceneOutput};
use crate::shader::variant::{Output, Solver};
use crate::solve::{BandLight, Wanted};

/// The decisions of one render.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The backend that runs: [`Backend::Gpu`] or [`Backend::Cpu`].
    pub backend: Backend,
    /// The GPU's precision (the scene's `precision`).
    pub precision: crate::shader::variant::Precision,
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
    /// Where the files are written until the render commits them (see
    /// [`crate::io::Staging`]); `None` writes them in place.
    pub stage_dir: Option<PathBuf>,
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
            (Backend::Gpu, false) => return Err(Error::NoGpuGiven),
            (Backend::Auto, false) => {
                notes.push(
                    "backend auto without a hardware GPU (none, a software adapter, or one \
                     without what the precision needs): the maps come from the CPU reference"
                        .into(),
                );
                Backend::Cpu
            }
        };
        if backend == Backend::Cpu && scene.solver != Solver::default() {
            notes.push(format!(
                "solver = \"{}\" applies to the GPU kernel; the CPU ran the f64 reference",
                scene.solver.name()
            ));
        }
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
            precision: scene.precision,
            lights,
            wanted,
            error,
            notes,
            inputs,
            out_dir: out_dir.to_path_buf(),
            stage_dir: None,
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

    /// Where the output `path` (in [`Plan::out_dir`]) is written until the
    /// commit.
    pub fn staged(&self, path: &Path) -> PathBuf {
        match (&self.stage_dir, path.file_name()) {
            (Some(dir), Some(name)) => dir.join(name),
            _ => path.to_path_buf(),
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(backend: Backend, have_gpu: bool) -> Result<Plan> {
        let scene = Scene::default_scene()?;
        Plan::new(&scene, backend, have_gpu, Path::new("out"), false)
    }

    #[test]
    fn the_backend_that_runs_and_what_the_user_is_told() {
        let gpu = plan(Backend::Gpu, true).unwrap();
        assert_eq!(gpu.backend, Backend::Gpu);
        assert!(gpu.error && gpu.wanted.normal && gpu.notes.is_empty());
        // No GPU: `gpu` fails, `auto` falls back and says so, and the error
        // map, which needs both, is skipped with a note.
        assert!(matches!(plan(Backend::Gpu, false), Err(Error::NoGpuGiven)));
        let auto = plan(Backend::Auto, false).unwrap();
        assert_eq!(auto.backend, Backend::Cpu);
        assert!(!auto.error);
        assert_eq!(auto.notes.len(), 2, "{:?}", auto.notes);
        let cpu = plan(Backend::Cpu, true).unwrap();
        assert_eq!(
            (cpu.backend, cpu.error, cpu.notes.len()),
            (Backend::Cpu, false, 1)
        );
    }

    #[test]
    fn file_names_carry_the_light_only_when_there_are_several() {
        let one = plan(Backend::Cpu, false).unwrap();
        assert_eq!(one.file_stem("wall", Some(0)), "wall");
        assert_eq!(
            one.map_path("wall", &Painter::Mask(0)),
            Path::new("out/wall.mask.png")
        );
        let mut two = one.clone();
        two.lights.push(two.lights[0]);
        assert_eq!(two.file_stem("wall", Some(1)), "wall.light2");
        assert_eq!(two.npz_path("wall", 0), Path::new("out/wall.light1.npz"));
        assert_eq!(
            two.map_path(
                "wall",
                &Painter::TotalIrradiance(crate::render::scale::Scale::Linear { lo: 0.0, hi: 1.0 })
            ),
            Path::new("out/wall.irradiance.png")
        );
    }
}
