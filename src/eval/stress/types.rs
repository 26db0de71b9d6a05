//! The stress suite's constants and result types.

use std::time::Duration;

use glam::{DVec3, DVec4};
use serde::Serialize;

use crate::math::truth::Truth;
use crate::problem::{LocalLight, Sphere, Status};

/// One f32 rounding unit, 2⁻²⁴: the size of the perturbations behind κ.
pub const F32_ROUNDING_UNIT: f64 = 5.960_464_477_539_063e-8;

/// The GPU kernel's tolerance never goes below this, however well
/// conditioned the point: about 17 f32 rounding units of angle.
pub const GPU_TOLERANCE_FLOOR_RAD: f64 = 1e-6;

/// The f64 reference's tolerance never goes below this.
pub const REFERENCE_TOLERANCE_FLOOR_RAD: f64 = 1e-12;

/// Tolerances allow this many times the conditioning.
pub const KAPPA_FACTOR: f64 = 8.0;

/// 2⁻²⁹ = 2⁻⁵³ / 2⁻²⁴: κ measured with f32 rounding units, rescaled to f64.
pub const F64_PER_F32_ROUNDING: f64 = 1.862_645_149_230_957e-9;

/// Rounding units of the perturbations that define the status band.
pub const STATUS_BAND_ROUNDING_UNITS: f64 = 64.0;

/// One line on what the table's columns measure, printed above it.
pub const TOLERANCE_NOTE: &str = "columns: error = angle to the double-double truth; tol = \
max(1e-6, 8 kappa) for gpu f32, max(1e-12, 8 kappa 2^-29) for gpu f64 end to end and cpu f64; mismatches: \
status differs from the truth (allowed only in the 64-ulp boundary band, else counted in '!')";

/// Errors below this are drawn at this value on the log-log chart.
pub const CHART_ERROR_FLOOR_RAD: f64 = 1e-17;

/// A family of stress cases.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Category {
    /// |L| = 1e2 … 1e9 radii and beyond (1e12 … 1e36), where Eberly's
    /// unscaled coefficients (|L|⁴ and more) overflow f32.
    FarLight,
    /// |L| = 1 + 1e-2 … 1 + 2⁻¹⁶, and 1 + 2⁻²⁰.
    LightNearSurface,
    /// |S| = 1 + 2⁻⁸ … 1 + 2⁻²², and as far inside.
    ReceiverNearSurface,
    /// S at 1e-3 … 1e-9 rad (and 1e-15, 1e-30) from the light's axis, either
    /// side, on the light side and behind the sphere, and exactly on the
    /// axis (0 and π).
    NearAxis,
    /// S at ±1e-2 … ±1e-7 rad from the shadow boundary.
    NearTerminator,
    /// |S| = 1e3 … 1e8, and 1e12 … 1e30.
    FarReceiver,
    /// Spheres 1e4 … 1e6 from the world origin, radii 1e-3 … 1e3, mapped to
    /// sphere-local coordinates in f64 by [`Sphere::to_local`].
    WorldSpheres,
    /// Lights at infinity.
    Directional,
    /// Random lights and receivers over all scales.
    Random,
}

impl Category {
    /// Every category, in table order.
    pub const ALL: [Category; 9] = [
        Category::FarLight,
        Category::LightNearSurface,
        Category::ReceiverNearSurface,
        Category::NearAxis,
        Category::NearTerminator,
        Category::FarReceiver,
        Category::WorldSpheres,
        Category::Directional,
        Category::Random,
    ];

    /// Short name, as printed in the table.
    pub fn name(self) -> &'static str {
        match self {
            Category::FarLight => "far light",
            Category::LightNearSurface => "light near surface",
            Category::ReceiverNearSurface => "receiver near surface",
            Category::NearAxis => "near the axis",
            Category::NearTerminator => "near the terminator",
            Category::FarReceiver => "far receiver",
            Category::WorldSpheres => "world spheres",
            Category::Directional => "directional light",
            Category::Random => "random",
        }
    }
}

/// One light and its receivers, sphere-local and rounded to f32.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    /// The family this scene belongs to.
    pub category: Category,
    /// The light, f32-rounded, widened to f64.
    pub light: LocalLight,
    /// Receivers, f32-rounded, widened to f64.
    pub receivers: Vec<DVec3>,
    /// The world sphere the scene was built in, when not the unit sphere.
    pub world: Option<Sphere>,
}

/// The truth at one receiver with its conditioning.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Conditioned {
    /// The ground truth.
    pub truth: Truth,
    /// Largest move of N under the 2⁻²⁴ perturbations, radians; NaN unless lit.
    pub kappa: f64,
    /// The truth's status changes under some perturbation of up to 64
    /// rounding units: the solvers may disagree with it here.
    pub in_status_band: bool,
}

/// The solvers the suite measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Candidate {
    /// The default WGSL kernel, f32 on the GPU.
    Gpu,
    /// The WGSL kernel f64 end to end on the GPU (where the adapter has
    /// `SHADER_F64`): judged with the f64 tolerance.
    GpuF64,
    /// The CPU f64 reference.
    Reference,
}

impl Candidate {
    /// Name, as printed in the table.
    pub fn name(self) -> &'static str {
        match self {
            Candidate::Gpu => "gpu f32",
            Candidate::GpuF64 => "gpu f64 end to end",
            Candidate::Reference => "cpu f64",
        }
    }

    /// The angular tolerance at a point of conditioning `kappa`.
    pub fn tolerance(self, kappa: f64) -> f64 {
        match self {
            Candidate::Gpu => GPU_TOLERANCE_FLOOR_RAD.max(KAPPA_FACTOR * kappa),
            Candidate::Reference | Candidate::GpuF64 => {
                REFERENCE_TOLERANCE_FLOOR_RAD.max(KAPPA_FACTOR * kappa * F64_PER_F32_ROUNDING)
            }
        }
    }
}

/// What one solver did at one point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Outcome {
    /// The solver's status.
    pub status: Status,
    /// Angle to the truth's N; NaN unless both call the point lit.
    pub error: f64,
    /// The point's tolerance for this solver.
    pub tolerance: f64,
    /// Within tolerance, and any status mismatch is in the boundary band.
    pub ok: bool,
}

/// One point of the suite, measured.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PointResult {
    /// Its category.
    pub category: Category,
    /// Index of its scene in the suite.
    pub scene: usize,
    /// Sphere-local receiver (f32 values).
    pub s: DVec3,
    /// Sphere-local light, homogeneous (f32 values).
    pub light: DVec4,
    /// The truth's status.
    pub status: Status,
    /// Signed angle from the terminator, σ − α_l − α_s (negative: lit side).
    pub terminator_margin: f64,
    /// Conditioning κ; NaN unless lit.
    pub kappa: f64,
    /// Relative width of the truth's certified τ bracket; NaN unless lit.
    pub truth_bracket: f64,
    /// In the boundary band.
    pub in_status_band: bool,
    /// The GPU kernel, when it ran.
    pub gpu: Option<Outcome>,
    /// The GPU kernel f64 end to end, when the adapter has `SHADER_F64`.
    pub gpu_f64: Option<Outcome>,
    /// The f64 reference.
    pub reference: Outcome,
}

impl PointResult {
    /// One line with the inputs and what each solver did, for failure lists.
    pub fn describe(&self) -> String {
        let outcome = |o: Option<&Outcome>| match o {
            None => "-".to_string(),
            Some(o) if o.error.is_nan() => {
                format!("{} ({})", o.status.name(), if o.ok { "ok" } else { "FAIL" })
            }
            Some(o) => format!(
                "{:.2e} rad of {:.2e} ({})",
                o.error,
                o.tolerance,
                if o.ok { "ok" } else { "FAIL" }
            ),
        };
        format!(
            "{} scene {}: S {:?} light {:?}: truth {}, kappa {:.2e}{}; gpu {}; gpu f64 {}; cpu {}",
            self.category.name(),
            self.scene,
            self.s.to_array(),
            self.light.to_array(),
            self.status.name(),
            self.kappa,
            if self.in_status_band {
                " (boundary band)"
            } else {
                ""
            },
            outcome(self.gpu.as_ref()),
            outcome(self.gpu_f64.as_ref()),
            outcome(Some(&self.reference)),
        )
    }

    /// The outcome of one candidate, if it ran.
    pub fn outcome(&self, candidate: Candidate) -> Option<&Outcome> {
        match candidate {
            Candidate::Gpu => self.gpu.as_ref(),
            Candidate::GpuF64 => self.gpu_f64.as_ref(),
            Candidate::Reference => Some(&self.reference),
        }
    }
}

/// One row of the table: one category, one solver.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CategoryRow {
    /// The category; `None` for the row over all categories.
    pub category: Option<Category>,
    /// The solver.
    pub candidate: Candidate,
    /// Points in the category.
    pub points: usize,
    /// Points the truth calls lit.
    pub lit: usize,
    /// Largest error over points that both call lit.
    pub max_error: f64,
    /// Largest error / tolerance.
    pub max_ratio: f64,
    /// 99th percentile of the error.
    pub p99_error: f64,
    /// Status mismatches with the truth.
    pub mismatches: usize,
    /// Of those, outside the boundary band (failures).
    pub mismatches_outside_band: usize,
    /// Every point within tolerance and no mismatch outside the band.
    pub passed: bool,
}

/// Wall-clock time spent in each stage.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct StageTimes {
    /// Truth and conditioning (13 double-double solves per lit point).
    pub truth: Duration,
    /// The f64 reference.
    pub reference: Duration,
    /// The GPU kernel, uploads and readbacks included.
    pub gpu: Duration,
}

/// Everything [`crate::eval::stress::run`] measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StressReport {
    /// The GPU adapter, when the GPU ran.
    pub adapter: Option<String>,
    /// UTC date of the run, YYYY-MM-DD.
    pub date: String,
    /// One row per category and solver, then one per solver over all.
    pub rows: Vec<CategoryRow>,
    /// Every point.
    #[serde(skip)]
    pub points: Vec<PointResult>,
    /// Time per stage.
    pub times: StageTimes,
}
