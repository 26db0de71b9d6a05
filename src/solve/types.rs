//! The types of a band solve: where to solve, what is wanted, the light,
//! the results, and the [`BandSolver`] interface.

use std::time::Duration;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::grid::Band;
use crate::problem::{LocalLight, Sphere, Status};
use crate::shader::variant::{Output, Precision};

/// Per-receiver normals in the precision they were computed in: f32 from
/// the f32 GPU kernel, f64 from the f64 kernel and the CPU.
///
/// ```
/// use alhazen::{Normals, Precision};
/// let n = Normals::F32(vec![[0.0, 0.0, 1.0]; 2]);
/// assert_eq!((n.len(), n.precision()), (2, Precision::F32));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub enum Normals {
    /// float32 normals.
    F32(Vec<[f32; 3]>),
    /// float64 normals.
    F64(Vec<[f64; 3]>),
}

impl Normals {
    /// The number of receivers.
    pub fn len(&self) -> usize {
        match self {
            Normals::F32(n) => n.len(),
            Normals::F64(n) => n.len(),
        }
    }

    /// True for no receivers.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The element type.
    pub fn precision(&self) -> Precision {
        match self {
            Normals::F32(_) => Precision::F32,
            Normals::F64(_) => Precision::F64,
        }
    }
}

/// Where to solve.
///
/// ```
/// use alhazen::Backend;
/// assert_eq!("auto".parse::<Backend>().unwrap(), Backend::Auto);
/// assert_eq!(Backend::Cpu.name(), "cpu");
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Backend {
    /// The WGSL kernel on a GPU adapter (Vulkan unless ALHAZEN_BACKEND says
    /// otherwise), in f32 or f64 ([`Precision`]).
    #[default]
    Gpu,
    /// The f64 reference on all CPU cores.
    Cpu,
    /// The GPU if an adapter opens, else the CPU; the caller is told why
    /// the GPU was not used.
    Auto,
}

impl Backend {
    /// Every backend.
    pub const ALL: [Backend; 3] = [Backend::Gpu, Backend::Cpu, Backend::Auto];

    /// The name, as on the command line and in scene files.
    pub fn name(self) -> &'static str {
        match self {
            Backend::Gpu => "gpu",
            Backend::Cpu => "cpu",
            Backend::Auto => "auto",
        }
    }
}

impl std::str::FromStr for Backend {
    type Err = String;

    fn from_str(s: &str) -> Result<Backend, String> {
        Backend::ALL
            .into_iter()
            .find(|b| b.name() == s)
            .ok_or_else(|| format!("unknown backend '{s}': gpu, cpu or auto"))
    }
}

/// Which per-receiver quantities a band solve computes besides the status.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Wanted {
    /// The unit normal N.
    pub normal: bool,
    /// The world reflection point.
    pub point: bool,
    /// The path length.
    pub path_length: bool,
    /// cos θ.
    pub incidence: bool,
    /// The reflected irradiance.
    pub irradiance: bool,
}

impl Wanted {
    /// True when a world quantity is wanted.
    pub fn world(&self) -> bool {
        self.point || self.path_length || self.incidence || self.irradiance
    }

    /// The kernel outputs: the mask, and every wanted quantity.
    pub fn outputs(&self) -> Vec<Output> {
        [
            (true, Output::Mask),
            (self.normal, Output::Normal),
            (self.point, Output::Point),
            (self.path_length, Output::PathLength),
            (self.incidence, Output::Incidence),
            (self.irradiance, Output::Irradiance),
        ]
        .into_iter()
        .filter_map(|(on, o)| on.then_some(o))
        .collect()
    }
}

/// One light of a band solve, sphere-local, with the world sphere (for the
/// world outputs) and its intensity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BandLight {
    /// The light, sphere-local.
    pub light: LocalLight,
    /// The world sphere.
    pub sphere: Sphere,
    /// Point light: intensity; directional: beam irradiance.
    pub intensity: f64,
}

/// Results of one band for one light, in f64 (an f32 GPU value widens
/// exactly). Vectors of quantities not wanted are empty.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BandResults {
    /// Status of each receiver.
    pub status: Vec<Status>,
    /// Unit normal N, NaN unless lit.
    pub normal: Vec<DVec3>,
    /// World reflection point, NaN unless lit.
    pub point: Vec<DVec3>,
    /// World path length, NaN unless lit.
    pub path_length: Vec<f64>,
    /// cos θ, NaN unless lit.
    pub cos_incidence: Vec<f64>,
    /// Irradiance normal to the ray, 0 unless lit.
    pub irradiance: Vec<f64>,
}

/// Solves bands of receivers for one light at a time.
pub trait BandSolver {
    /// Statuses, and the `wanted` quantities, of every receiver of `band`.
    fn solve_band(&mut self, band: &Band, light: &BandLight, wanted: Wanted)
    -> Result<BandResults>;

    /// The backend this is: [`Backend::Gpu`] or [`Backend::Cpu`].
    fn backend(&self) -> Backend;

    /// The GPU adapter, for the GPU.
    fn adapter(&self) -> Option<String>;

    /// Where the time of the bands solved so far went.
    fn times(&self) -> SolveTimes;
}

/// The time a [`BandSolver`] spent.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SolveTimes {
    /// GPU time between the kernel passes' timestamps, summed; `None`
    /// without timestamp queries or when the GPU did not run.
    pub kernel: Option<Duration>,
    /// Wall time of the GPU runs: upload, dispatch, wait, readback.
    pub gpu_wall: Duration,
    /// Wall time on the CPU.
    pub cpu: Duration,
}
