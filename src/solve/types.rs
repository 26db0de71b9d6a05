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

impl Normals {
    /// Empty normals of `precision`, to be filled by [`Normals::resize`]
    /// and [`Normals::as_mut`].
    pub fn empty(precision: Precision) -> Normals {
        match precision {
            Precision::F32 => Normals::F32(Vec::new()),
            Precision::F64 => Normals::F64(Vec::new()),
        }
    }

    /// Sets the number of receivers to `len`, keeping the allocation: a
    /// buffer reused from chunk to chunk allocates only when it grows.
    pub fn resize(&mut self, len: usize) {
        match self {
            Normals::F32(n) => n.resize(len, [0.0; 3]),
            Normals::F64(n) => n.resize(len, [0.0; 3]),
        }
    }

    /// The normals as a destination for [`PointSolve::solve_into`](crate::solve::PointSolve::solve_into).
    ///
    /// ```
    /// use alhazen::{Normals, Precision};
    /// let mut n = Normals::empty(Precision::F64);
    /// n.resize(3);
    /// assert_eq!(n.as_mut().len(), 3);
    /// ```
    pub fn as_mut(&mut self) -> NormalsMut<'_> {
        match self {
            Normals::F32(n) => NormalsMut::F32(n),
            Normals::F64(n) => NormalsMut::F64(n),
        }
    }
}

/// World receivers borrowed from the caller, one `[x, y, z]` row each:
/// what [`PointSolve::solve_into`](crate::solve::PointSolve::solve_into)
/// reads, without a copy. A C-contiguous `(n, 3)` array is such a slice:
/// `flat.as_chunks::<3>().0` (or `bytemuck::cast_slice`) views a flat
/// `&[f32]` or `&[f64]` of `3n` values as rows.
///
/// ```
/// use alhazen::solve::Receivers;
/// let flat = [14.0f32, 0.0, 4.0, 10.0, 0.0, -6.0];
/// let rows = Receivers::F32(flat.as_chunks::<3>().0);
/// assert_eq!(rows.len(), 2);
/// assert_eq!(rows.get(1), glam::DVec3::new(10.0, 0.0, -6.0));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Receivers<'a> {
    /// float32 rows, each widened exactly to f64.
    F32(&'a [[f32; 3]]),
    /// float64 rows.
    F64(&'a [[f64; 3]]),
    /// glam points.
    Points(&'a [DVec3]),
}

impl Receivers<'_> {
    /// The number of receivers.
    pub fn len(&self) -> usize {
        match self {
            Receivers::F32(r) => r.len(),
            Receivers::F64(r) => r.len(),
            Receivers::Points(r) => r.len(),
        }
    }

    /// True for no receivers.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Receiver `i`, in f64.
    ///
    /// # Panics
    ///
    /// If `i` is out of range.
    #[inline]
    pub fn get(&self, i: usize) -> DVec3 {
        match self {
            Receivers::F32(r) => DVec3::from_array(r[i].map(f64::from)),
            Receivers::F64(r) => DVec3::from_array(r[i]),
            Receivers::Points(r) => r[i],
        }
    }
}

/// Where [`PointSolve::solve_into`](crate::solve::PointSolve::solve_into)
/// writes the normals: one `[x, y, z]` row per receiver, in the precision
/// the backend computes them in ([`PointSolve::normal_precision`](crate::solve::PointSolve::normal_precision)).
/// A C-contiguous `(n, 3)` array is such a slice:
/// `flat.as_chunks_mut::<3>().0`.
///
/// ```
/// use alhazen::solve::NormalsMut;
/// let mut flat = [0.0f32; 6];
/// let out = NormalsMut::F32(flat.as_chunks_mut::<3>().0);
/// assert_eq!((out.len(), out.precision()), (2, alhazen::Precision::F32));
/// ```
#[derive(Debug, PartialEq)]
pub enum NormalsMut<'a> {
    /// float32 normals (the f32 GPU kernel's).
    F32(&'a mut [[f32; 3]]),
    /// float64 normals (the f64 kernel's and the CPU's).
    F64(&'a mut [[f64; 3]]),
}

impl NormalsMut<'_> {
    /// The number of receivers.
    pub fn len(&self) -> usize {
        match self {
            NormalsMut::F32(n) => n.len(),
            NormalsMut::F64(n) => n.len(),
        }
    }

    /// True for no receivers.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The element type.
    pub fn precision(&self) -> Precision {
        match self {
            NormalsMut::F32(_) => Precision::F32,
            NormalsMut::F64(_) => Precision::F64,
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
    /// The WGSL kernel on a GPU adapter (wgpu's primary backends, Vulkan,
    /// Metal or DX12, unless WGPU_BACKEND says otherwise), in f32 or f64
    /// ([`Precision`]).
    #[default]
    Gpu,
    /// The f64 reference on all CPU cores.
    Cpu,
    /// The faster of the two: a hardware GPU; the CPU when the only
    /// adapter is a software one (it runs on the same cores), when none
    /// opens, or when it lacks what the precision needs; each with a note
    /// ([`open_backend`](crate::solve::open_backend)).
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
