//! What selects a compiled kernel: where the receivers come from, which
//! outputs are written, the kind of light and the root finder. Plain values,
//! no wgpu: the scene format and the GPU host both stand on them.
//!
//! A [`Variant`] declares its WGSL as `//#if` features (kept or dropped by
//! [`crate::shader::assemble`]) and pipeline-overridable constants (set when
//! the pipeline is created): the light kind and the number of fixed Newton
//! steps are `override`s, so point and directional pipelines, and every
//! `newton-K`, share one WGSL text.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::problem::LocalLight;
use crate::shader::assemble::{Feature, Features, preprocess};
use crate::shader::sources::{KERNEL_WGSL, REFLECTION_F64_WGSL, REFLECTION_WGSL, VARIANTS_WGSL};

/// Where a kernel's receivers come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum ReceiverKind {
    /// A storage buffer of sphere-local points.
    Points,
    /// A plane grid generated in the shader from `origin`, `axis_u`, `axis_v`.
    PlaneGrid,
    /// An equirectangular environment grid generated in the shader from the
    /// grid table and the map axes.
    EnvGrid,
}

impl ReceiverKind {
    /// Every kind.
    pub const ALL: [ReceiverKind; 3] = [
        ReceiverKind::Points,
        ReceiverKind::PlaneGrid,
        ReceiverKind::EnvGrid,
    ];

    fn feature(self) -> Feature {
        match self {
            ReceiverKind::Points => Feature::ReceiversPoints,
            ReceiverKind::PlaneGrid => Feature::ReceiversPlane,
            ReceiverKind::EnvGrid => Feature::ReceiversEnv,
        }
    }
}

/// One kind of per-receiver output.
///
/// ```
/// use alhazen::Output;
/// assert_eq!(Output::PathLength.name(), "path_length");
/// assert_eq!(Output::Normal.stride(), 16);
/// assert!(!Output::Mask.needs_solve());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Output {
    /// Unit normal N (`vec4<f32>`).
    Normal,
    /// Status only (`u32`).
    Mask,
    /// World reflection point C + R·N (`vec4<f32>`).
    Point,
    /// Path length |L − P| + |P − S| in world units (`f32`). For a
    /// directional light the first leg is measured from the wavefront that
    /// touches the sphere (the plane normal to the beam through C + R·u) to
    /// P, R(1 − cos θ), so the length is ≥ 0.
    PathLength,
    /// cos θ, the cosine of the angle of incidence, in [0, 1] (`f32`).
    Incidence,
    /// Reflected irradiance at the receiver (`f32`).
    Irradiance,
}

impl Output {
    /// All outputs, in binding order.
    pub const ALL: [Output; 6] = [
        Output::Normal,
        Output::Mask,
        Output::Point,
        Output::PathLength,
        Output::Incidence,
        Output::Irradiance,
    ];

    /// Bytes per receiver in this output's buffer.
    pub fn stride(self) -> u64 {
        match self {
            Output::Normal | Output::Point => 16,
            _ => 4,
        }
    }

    /// Name, as used in scene files and output file names.
    pub fn name(self) -> &'static str {
        match self {
            Output::Normal => "normal",
            Output::Mask => "mask",
            Output::Point => "point",
            Output::PathLength => "path_length",
            Output::Incidence => "incidence",
            Output::Irradiance => "irradiance",
        }
    }

    /// The name of this output's storage buffer in `kernel.wgsl`
    /// (`out_normal`, …): the kernel's bind-group layout is read from the
    /// compiled module by these names.
    pub fn global_name(self) -> &'static str {
        self.feature().name()
    }

    fn feature(self) -> Feature {
        match self {
            Output::Normal => Feature::OutNormal,
            Output::Mask => Feature::OutMask,
            Output::Point => Feature::OutPoint,
            Output::PathLength => Feature::OutPathLength,
            Output::Incidence => Feature::OutIncidence,
            Output::Irradiance => Feature::OutIrradiance,
        }
    }

    /// True when this output needs N, i.e. a solve.
    pub fn needs_solve(self) -> bool {
        self != Output::Mask
    }

    /// True when this output is a world-space quantity computed from N.
    pub fn needs_world(self) -> bool {
        !matches!(self, Output::Normal | Output::Mask)
    }
}

/// Which kind of light a pipeline is compiled for (the `LIGHT_W` override).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LightKind {
    /// A point light at a finite position.
    #[default]
    Point,
    /// A light at infinity.
    Directional,
}

impl LightKind {
    /// The kind of a sphere-local light.
    pub fn of(light: &LocalLight) -> LightKind {
        if light.is_directional() {
            LightKind::Directional
        } else {
            LightKind::Point
        }
    }

    /// The light's homogeneous w: 1 for a point light, 0 for a directional one.
    pub fn w(self) -> f32 {
        match self {
            LightKind::Point => 1.0,
            LightKind::Directional => 0.0,
        }
    }
}

/// How the kernel finds the root. All but the default exist for the
/// error-against-run-time report. In scene files and on the command line a
/// solver is its [`Solver::name`]: `robust`, `newton-K`, `closed-form`,
/// `f64` or `store-only`.
///
/// ```
/// use alhazen::Solver;
/// assert_eq!(Solver::from_name("newton-3"), Some(Solver::FixedNewton(3)));
/// assert_eq!(Solver::FixedNewton(3).name(), "newton-3");
/// assert_eq!(Solver::from_name("newton-17"), None);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
#[non_exhaustive]
pub enum Solver {
    /// The default: factored residual, bracketed Newton to convergence, f32.
    #[default]
    Robust,
    /// The same residual and guess with exactly this many Newton steps
    /// (1 to 16), clamped to the bracket, no convergence test.
    FixedNewton(u8),
    /// Eberly's scaled quartic solved in closed form (Ferrari) in f32.
    ClosedForm,
    /// The robust method in f64 (needs `Features::SHADER_F64`); f32 in and out.
    F64,
    /// Writes the same outputs without solving anything: the timing floor.
    StoreOnly,
}

/// What a bad solver name is told.
const SOLVER_NAMES: &str = "robust, newton-1 … newton-16, closed-form, f64 or store-only";

impl TryFrom<String> for Solver {
    type Error = String;

    fn try_from(name: String) -> Result<Solver, String> {
        Solver::parse(&name)
    }
}

impl From<Solver> for String {
    fn from(solver: Solver) -> String {
        solver.name()
    }
}

impl Solver {
    /// Name, as used on the command line and in reports.
    pub fn name(self) -> String {
        match self {
            Solver::Robust => "robust".into(),
            Solver::FixedNewton(k) => format!("newton-{k}"),
            Solver::ClosedForm => "closed-form".into(),
            Solver::F64 => "f64".into(),
            Solver::StoreOnly => "store-only".into(),
        }
    }

    /// True for a variant that only times the kernel's memory traffic and
    /// computes no reflection (store-only): the report runs it, `solve` and
    /// `render` refuse it.
    ///
    /// ```
    /// use alhazen::Solver;
    /// assert!(Solver::StoreOnly.is_benchmark_only());
    /// assert!(!Solver::Robust.is_benchmark_only());
    /// ```
    pub fn is_benchmark_only(self) -> bool {
        self == Solver::StoreOnly
    }

    /// Parses a [`Solver::name`].
    pub fn from_name(name: &str) -> Option<Solver> {
        match name {
            "robust" => Some(Solver::Robust),
            "closed-form" => Some(Solver::ClosedForm),
            "f64" => Some(Solver::F64),
            "store-only" => Some(Solver::StoreOnly),
            _ => name
                .strip_prefix("newton-")
                .and_then(|k| k.parse().ok())
                .filter(|&k| (1..=16).contains(&k))
                .map(Solver::FixedNewton),
        }
    }

    /// [`Solver::from_name`] with the message the CLI and scene files give.
    pub fn parse(name: &str) -> Result<Solver, String> {
        Solver::from_name(name).ok_or_else(|| format!("unknown solver '{name}': {SOLVER_NAMES}"))
    }

    fn feature(self) -> Feature {
        match self {
            Solver::Robust => Feature::SolverRobust,
            Solver::FixedNewton(_) => Feature::SolverFixed,
            Solver::ClosedForm => Feature::SolverClosedForm,
            Solver::F64 => Feature::SolverF64,
            Solver::StoreOnly => Feature::StoreOnly,
        }
    }
}

/// Everything that selects a compiled pipeline.
///
/// ```
/// use alhazen::{Output, ReceiverKind, Variant};
/// let v = Variant::new(ReceiverKind::Points, &[Output::Mask, Output::Normal, Output::Mask]).unwrap();
/// assert_eq!(v.outputs, [Output::Normal, Output::Mask]);
/// assert!(v.wgsl().unwrap().contains("fn main("));
/// ```
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Variant {
    /// Where receivers come from.
    pub receivers: ReceiverKind,
    /// Outputs, sorted and without duplicates.
    pub outputs: Vec<Output>,
    /// Point or directional light.
    pub light: LightKind,
    /// Root finder.
    pub solver: Solver,
    /// The scalar of receivers, light, grid and outputs.
    pub precision: Precision,
    /// Grids only: the normal, irradiance and mask maps go to storage
    /// textures of this format instead of buffers ([`Variant::with_textures`]).
    pub textures: Option<MapTextures>,
    /// Normals packed into 4 bytes ([`Variant::with_packed_normals`]).
    pub packed_normals: bool,
}

/// The storage-texture formats of a texture-output variant: texel (col,
/// row) of each map is grid receiver (col, row). The normal is N in rgb
/// (NaN unless lit) with a = 0; the irradiance is in r (0 unless lit), with
/// g = b = 0 and a = 1; the mask is an `r32uint` texture of status codes
/// ([`Status`](crate::Status)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MapTextures {
    /// `rgba16float` normal and irradiance (the format rounds to 11
    /// significant bits; irradiance over 65504 is +inf).
    Rgba16Float,
    /// `rgba32float`: the buffer variant's values bit for bit.
    Rgba32Float,
}

impl MapTextures {
    /// The WGSL name of the float format.
    pub fn name(self) -> &'static str {
        match self {
            MapTextures::Rgba16Float => "rgba16float",
            MapTextures::Rgba32Float => "rgba32float",
        }
    }
}

/// The scalar type of a kernel's inputs and outputs.
///
/// ```
/// use alhazen::Precision;
/// assert_eq!("f64".parse::<Precision>().unwrap(), Precision::F64);
/// assert_eq!(Precision::default().name(), "f32");
/// assert_eq!(Precision::F64.bytes(), 8);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    /// f32 in and out (the default): every solver variant.
    #[default]
    F32,
    /// f64 end to end: receivers read (points) or generated (grids, from
    /// f64 grid parameters and an f64 grid table) in f64, the light prepared in f64, the robust method of
    /// `reflection_f64.wgsl`, and f64 outputs (the mask stays `u32`). Needs
    /// `Features::SHADER_F64`.
    F64,
}

impl Precision {
    /// Both precisions.
    pub const ALL: [Precision; 2] = [Precision::F32, Precision::F64];

    /// The name, as on the command line and in scene files.
    pub fn name(self) -> &'static str {
        match self {
            Precision::F32 => "f32",
            Precision::F64 => "f64",
        }
    }

    /// Bytes of one scalar.
    pub fn bytes(self) -> u64 {
        match self {
            Precision::F32 => 4,
            Precision::F64 => 8,
        }
    }
}

impl std::str::FromStr for Precision {
    type Err = String;

    fn from_str(s: &str) -> Result<Precision, String> {
        Precision::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| format!("unknown precision '{s}': f32 or f64"))
    }
}

impl Variant {
    /// A variant with the given receivers and outputs and the default solver.
    pub fn new(receivers: ReceiverKind, outputs: &[Output]) -> Result<Variant> {
        let mut outputs = outputs.to_vec();
        outputs.sort();
        outputs.dedup();
        if outputs.is_empty() {
            return Err(Error::InvalidInput(
                "a kernel needs at least one output".into(),
            ));
        }
        Ok(Variant {
            receivers,
            outputs,
            light: LightKind::default(),
            solver: Solver::default(),
            precision: Precision::default(),
            textures: None,
            packed_normals: false,
        })
    }

    /// The same variant for another kind of light.
    pub fn with_light(mut self, light: LightKind) -> Variant {
        self.light = light;
        self
    }

    /// The same variant with another solver.
    pub fn with_solver(mut self, solver: Solver) -> Variant {
        self.solver = solver;
        self
    }

    /// The same variant in another precision ([`Precision::F64`]: f64 end
    /// to end, checked by [`Variant::check`]).
    pub fn with_precision(mut self, precision: Precision) -> Variant {
        self.precision = precision;
        self
    }

    /// The same variant writing its maps into storage textures of `format`
    /// (grids, f32, normal, irradiance and mask outputs only; checked by
    /// [`Variant::check`]).
    pub fn with_textures(mut self, format: MapTextures) -> Variant {
        self.textures = Some(format);
        self
    }

    /// The same variant with its normals packed into one `u32` each:
    /// octahedral, 2 × 16-bit snorm (`pack2x16snorm`), decoded by
    /// [`crate::gpu::unpack_normal`]; 0 unless lit. Buffers, f32 only.
    pub fn with_packed_normals(mut self) -> Variant {
        self.packed_normals = true;
        self
    }

    /// Refuses combinations that have no kernel: f64 end to end runs the
    /// robust method only (`robust` or `f64`); textures and packed normals
    /// are f32, and textures hold grid maps of normals, irradiance and
    /// masks only.
    pub fn check(&self) -> Result<()> {
        let name = self.name();
        let refuse = |m: &str| Err(Error::InvalidInput(format!("{name}: {m}")));
        if (self.textures.is_some() || self.packed_normals) && self.precision == Precision::F64 {
            return refuse("texture outputs and packed normals are f32 only");
        }
        if self.textures.is_some() {
            if self.receivers == ReceiverKind::Points {
                return refuse("texture outputs need a grid (texel = grid cell)");
            }
            let texture_maps = [Output::Normal, Output::Irradiance, Output::Mask];
            if self.outputs.iter().any(|o| !texture_maps.contains(o)) {
                return refuse("texture outputs hold only the normal, irradiance and mask maps");
            }
            if self.packed_normals {
                return refuse("packed normals are a buffer layout, not a texture's");
            }
        }
        if self.precision == Precision::F64 && !matches!(self.solver, Solver::Robust | Solver::F64)
        {
            return Err(Error::InvalidInput(format!(
                "precision f64 runs the robust method in f64; solver {} is f32 only",
                self.solver.name()
            )));
        }
        Ok(())
    }

    /// Element stride of an output's buffer in this variant's precision.
    pub fn stride(&self, output: Output) -> u64 {
        if output == Output::Normal && self.packed_normals {
            return 4;
        }
        match (output, self.precision) {
            (Output::Mask, _) | (_, Precision::F32) => output.stride(),
            (_, Precision::F64) => 2 * output.stride(),
        }
    }

    /// Element stride of the `receivers` binding (points): `vec4` of the precision.
    pub fn receiver_stride(&self) -> u64 {
        4 * self.precision.bytes()
    }

    /// True when this variant contains an output.
    pub fn has(&self, output: Output) -> bool {
        self.outputs.contains(&output)
    }

    /// The `//#if` features of this variant's WGSL. The light kind and the
    /// number of Newton steps are not among them: see [`Variant::overrides`].
    pub fn features(&self) -> Features {
        let mut features = Features::default();
        features.insert(self.receivers.feature());
        for o in &self.outputs {
            features.insert(o.feature());
        }
        if self.outputs.iter().any(|o| o.needs_solve()) {
            features.insert(Feature::NeedsSolve);
        }
        if self.outputs.iter().any(|o| o.needs_world()) {
            features.insert(Feature::NeedsWorld);
        }
        if let Some(format) = self.textures {
            features.insert(Feature::Textures);
            if format == MapTextures::Rgba16Float {
                features.insert(Feature::TexturesHalf);
            }
        }
        if self.packed_normals {
            features.insert(Feature::PackedNormal);
        }
        if self.precision == Precision::F64 {
            features.insert(Feature::PrecisionF64);
        } else {
            features.insert(self.solver.feature());
        }
        features
    }

    /// The pipeline-overridable constants of this variant, by WGSL name:
    /// `LIGHT_W` (the light's homogeneous w) and, for `newton-K`,
    /// `FIXED_NEWTON_STEPS`.
    pub fn overrides(&self) -> Vec<(&'static str, f64)> {
        let mut constants = vec![("LIGHT_W", f64::from(self.light.w()))];
        if let Solver::FixedNewton(k) = self.solver {
            constants.push(("FIXED_NEWTON_STEPS", f64::from(k)));
        }
        constants
    }

    /// A short name, used in labels and reports.
    pub fn name(&self) -> String {
        let outputs: Vec<_> = self.outputs.iter().map(|o| o.name()).collect();
        let solver = match self.precision {
            Precision::F32 => self.solver.name(),
            Precision::F64 => "f64 end to end".into(),
        };
        let storage = match (self.textures, self.packed_normals) {
            (Some(format), _) => format!("/{} textures", format.name()),
            (None, true) => "/packed normals".into(),
            (None, false) => String::new(),
        };
        format!(
            "{:?}/{:?}/{}/{}{storage}",
            self.receivers,
            self.light,
            outputs.join("+"),
            solver
        )
    }

    /// The complete WGSL of this variant: `reflection.wgsl`, the solver's
    /// extra file (`variants.wgsl` or `reflection_f64.wgsl`) and
    /// `kernel.wgsl`, each preprocessed for [`Variant::features`].
    pub fn wgsl(&self) -> Result<String> {
        let features = self.features();
        let mut source = preprocess("reflection.wgsl", REFLECTION_WGSL, &features)?;
        let solver = match self.precision {
            Precision::F32 => self.solver,
            Precision::F64 => Solver::F64,
        };
        match solver {
            Solver::FixedNewton(_) | Solver::ClosedForm => {
                source.push('\n');
                source.push_str(&preprocess("variants.wgsl", VARIANTS_WGSL, &features)?);
            }
            Solver::F64 => {
                source.push('\n');
                source.push_str(REFLECTION_F64_WGSL);
            }
            Solver::Robust | Solver::StoreOnly => {}
        }
        source.push('\n');
        source.push_str(&preprocess("kernel.wgsl", KERNEL_WGSL, &features)?);
        Ok(source)
    }
}
