//! The stress suite: both solvers against the ground truth on stiff and
//! extreme cases, each point judged relative to its own conditioning.
//!
//! # The measure
//!
//! For a receiver that the truth calls lit, the error of a solver is the
//! angle between its N and the truth's. What a solver can be asked for
//! depends on how much N moves when the inputs move by one rounding unit, so
//! each lit point gets a conditioning κ: the largest angle by which the
//! truth's N moves when S or L moves by 2⁻²⁴ of its own length, radially or
//! along either tangent, either sign (12 perturbed truth solves; a
//! directional light is turned by 2⁻²⁴ rad along either tangent instead).
//! The tolerances are
//!
//! * `max(1e-6 rad, 8κ)` for the f32 GPU kernel, and
//! * `max(1e-12 rad, 8κ·2⁻²⁹)` for the f64 reference, where 2⁻²⁹ rescales κ
//!   from f32 to f64 rounding.
//!
//! A solver may call a receiver something other than the truth only in the
//! boundary band: where the truth's own status changes under the same
//! perturbations scaled up to 64 rounding units (anywhere along them, see
//! [`condition`]).
//!
//! The inputs of every case are rounded to f32 first and those rounded
//! values are the exact inputs of the truth, of the kernel and (widened) of
//! the reference, so that input rounding is not counted as error.
//!
//! # The suite
//!
//! [`suite`] builds [`Category::ALL`]: far lights up to 1e36 radii, lights
//! and receivers hugging the surface, receivers nearly (anti)parallel to the
//! light, receivers at the terminator, far receivers, spheres far from the
//! world origin with radii 1e-3 … 1e3, directional lights and random scenes;
//! each with points over the whole lit range and on both sides of its
//! boundaries. [`run`] measures it; [`run_scenes`] measures any other scenes
//! with the same rules.

use std::f64::consts::{FRAC_PI_2, PI, TAU};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime};

use glam::{DVec3, DVec4};
use rayon::prelude::*;
use serde::Serialize;

use crate::compare::{ErrorStats, angle_between};
use crate::error::{Error, Result};
use crate::gpu::GpuSolver;
use crate::io::write_atomic;
use crate::kernel::Solver;
use crate::plot::{LogLogChart, PALETTE, Series, SeriesStyle};
use crate::reference;
use crate::scene::{Light, LocalLight, Setup, Sphere, Status};
use crate::truth::{self, Truth};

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
max(1e-6, 8 kappa) for gpu f32, max(1e-12, 8 kappa 2^-29) for cpu f64; mismatches: \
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
pub struct Scene {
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

/// The two solvers the suite measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Candidate {
    /// The default WGSL kernel, f32 on the GPU.
    Gpu,
    /// The CPU f64 reference.
    Reference,
}

impl Candidate {
    /// Name, as printed in the table.
    pub fn name(self) -> &'static str {
        match self {
            Candidate::Gpu => "gpu f32",
            Candidate::Reference => "cpu f64",
        }
    }

    /// The angular tolerance at a point of conditioning `kappa`.
    pub fn tolerance(self, kappa: f64) -> f64 {
        match self {
            Candidate::Gpu => GPU_TOLERANCE_FLOOR_RAD.max(KAPPA_FACTOR * kappa),
            Candidate::Reference => {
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
            "{} scene {}: S {:?} light {:?}: truth {}, kappa {:.2e}{}; gpu {}; cpu {}",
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
            outcome(Some(&self.reference)),
        )
    }

    /// The outcome of one candidate, if it ran.
    pub fn outcome(&self, candidate: Candidate) -> Option<&Outcome> {
        match candidate {
            Candidate::Gpu => self.gpu.as_ref(),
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

/// Everything [`run`] measured.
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

impl StressReport {
    /// True when every row passed.
    pub fn passed(&self) -> bool {
        self.rows.iter().all(|r| r.passed)
    }

    /// Points where some solver failed.
    pub fn failures(&self) -> Vec<&PointResult> {
        self.points
            .iter()
            .filter(|p| !p.reference.ok || p.gpu.is_some_and(|g| !g.ok))
            .collect()
    }

    /// The table, one row per category and solver, as printed by `alhazen stress`.
    pub fn table(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "{:<22} {:<8} {:>6} {:>5} {:>10} {:>8} {:>10} {:>11} {:>4}",
            "category",
            "solver",
            "points",
            "lit",
            "max error",
            "max/tol",
            "p99 error",
            "mismatches",
            "pass"
        );
        for r in &self.rows {
            let mismatches = if r.mismatches_outside_band > 0 {
                format!("{}({}!)", r.mismatches, r.mismatches_outside_band)
            } else {
                r.mismatches.to_string()
            };
            // Three decimals say nothing about the f64 reference's ratios.
            let ratio = if r.max_ratio < 1e-3 {
                format!("{:.1e}", r.max_ratio)
            } else {
                format!("{:.3}", r.max_ratio)
            };
            let _ = writeln!(
                out,
                "{:<22} {:<8} {:>6} {:>5} {:>10.2e} {:>8} {:>10.2e} {:>11} {:>4}",
                r.category.map_or("all", Category::name),
                r.candidate.name(),
                r.points,
                r.lit,
                r.max_error,
                ratio,
                r.p99_error,
                mismatches,
                if r.passed { "ok" } else { "FAIL" }
            );
        }
        out
    }

    /// Error against κ for both solvers, with their tolerance lines.
    pub fn chart(&self) -> LogLogChart {
        let mut series = Vec::new();
        let kappas: Vec<f64> = self
            .points
            .iter()
            .map(|p| p.kappa)
            .filter(|k| k.is_finite() && *k > 0.0)
            .collect();
        let lo = kappas.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = kappas.iter().copied().fold(0.0, f64::max);
        for (i, candidate) in [Candidate::Gpu, Candidate::Reference]
            .into_iter()
            .enumerate()
        {
            let points: Vec<(f64, f64)> = self
                .points
                .iter()
                .filter_map(|p| {
                    let o = p.outcome(candidate)?;
                    o.error
                        .is_finite()
                        .then(|| (p.kappa, o.error.max(CHART_ERROR_FLOOR_RAD)))
                })
                .collect();
            if points.is_empty() {
                continue;
            }
            series.push(Series {
                name: format!("{} error", candidate.name()),
                colour: PALETTE[2 * i],
                points,
                style: SeriesStyle::Markers,
            });
            if lo <= hi {
                let line = (0..=64)
                    .map(|j| {
                        let k = lo * (hi / lo).powf(j as f64 / 64.0);
                        (k, candidate.tolerance(k))
                    })
                    .collect();
                series.push(Series {
                    name: format!("{} tolerance", candidate.name()),
                    colour: PALETTE[2 * i + 1],
                    points: line,
                    style: SeriesStyle::Line,
                });
            }
        }
        LogLogChart {
            title: "alhazen stress: angular error against conditioning".into(),
            subtitle: format!(
                "{}, {}",
                self.date,
                self.adapter.as_deref().unwrap_or("no GPU")
            ),
            x_label: format!(
                "kappa (rad per 2^-24 input move); errors below {CHART_ERROR_FLOOR_RAD:e} drawn at it"
            ),
            // Short: the label shares the top left corner with the subtitle.
            y_label: "rad".into(),
            series,
        }
    }
}

/// Small deterministic generator (SplitMix64): the suite is the same on
/// every machine and every run.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.f64()
    }

    /// Log-uniform in [lo, hi].
    fn log_range(&mut self, lo: f64, hi: f64) -> f64 {
        (lo.ln() + (hi.ln() - lo.ln()) * self.f64()).exp()
    }

    /// Uniform on the unit sphere.
    fn direction(&mut self) -> DVec3 {
        let z = self.range(-1.0, 1.0);
        let a = self.range(0.0, TAU);
        let r = (1.0 - z * z).sqrt();
        DVec3::new(r * a.cos(), r * a.sin(), z)
    }

    /// A random orthonormal frame.
    fn frame(&mut self) -> Frame {
        let e1 = self.direction();
        let (a, b) = e1.any_orthonormal_pair();
        let t = self.range(0.0, TAU);
        Frame {
            e1,
            e2: t.cos() * a + t.sin() * b,
        }
    }
}

/// Two orthonormal vectors: the light along `e1`, receivers in the plane
/// of `e1` and `e2`.
#[derive(Debug, Clone, Copy)]
struct Frame {
    e1: DVec3,
    e2: DVec3,
}

impl Frame {
    /// The point at distance `d` and angle `sigma` from e1.
    fn at(&self, d: f64, sigma: f64) -> DVec3 {
        d * (sigma.cos() * self.e1 + sigma.sin() * self.e2)
    }
}

fn rounded(v: DVec3) -> DVec3 {
    v.as_vec3().as_dvec3()
}

fn point_light(l: DVec3) -> LocalLight {
    LocalLight(rounded(l).extend(1.0))
}

fn directional_light(d: DVec3) -> LocalLight {
    LocalLight(rounded(d.normalize()).extend(0.0))
}

/// acos(1/d) without the cancellation of acos near 1.
fn cap_angle(d: f64) -> f64 {
    ((d - 1.0) * (d + 1.0)).sqrt().atan()
}

/// Half-angle of the cap the light sees: π/2 at infinity.
fn light_cap(dl: Option<f64>) -> f64 {
    dl.map_or(FRAC_PI_2, cap_angle)
}

/// σ across the lit range [0, extent) (both ends approached), and past it.
fn spread(rng: &mut Rng, extent: f64) -> Vec<f64> {
    const FRACTIONS: [f64; 10] = [0.0, 0.02, 0.2, 0.4, 0.6, 0.8, 0.95, 0.999, 1.001, 1.05];
    let mut sigmas: Vec<f64> = FRACTIONS.iter().map(|f| f * extent).collect();
    sigmas.push(rng.range(0.0, extent));
    sigmas.push(rng.range(0.0, extent));
    sigmas.push(rng.range(extent, PI.max(extent)));
    sigmas.into_iter().filter(|s| *s <= PI).collect()
}

/// Signed permutations of the axes, so that exact constructions are not
/// all along x.
fn permute(v: DVec3, i: usize) -> DVec3 {
    let p = match i % 6 {
        0 => v,
        1 => DVec3::new(v.z, v.x, v.y),
        2 => DVec3::new(v.y, v.z, v.x),
        3 => DVec3::new(v.y, v.x, v.z),
        4 => DVec3::new(v.x, v.z, v.y),
        _ => DVec3::new(v.z, v.y, v.x),
    };
    let signs = [
        DVec3::ONE,
        DVec3::new(-1.0, 1.0, -1.0),
        DVec3::new(1.0, -1.0, 1.0),
    ];
    p * signs[(i / 6 + i) % 3]
}

/// A scene of a light in `frame` at `dl` (None: directional) with
/// receivers at the given (distance, σ) pairs.
fn frame_scene(
    category: Category,
    frame: Frame,
    dl: Option<f64>,
    receivers: impl IntoIterator<Item = (f64, f64)>,
) -> Scene {
    let light = match dl {
        Some(d) => point_light(d * frame.e1),
        None => directional_light(frame.e1),
    };
    Scene {
        category,
        light,
        receivers: receivers
            .into_iter()
            .map(|(d, sigma)| rounded(frame.at(d, sigma)))
            .collect(),
        world: None,
    }
}

/// Receivers at distance `ds` spread over the lit range of a light at `dl`.
fn spread_at(rng: &mut Rng, dl: Option<f64>, ds: f64) -> Vec<(f64, f64)> {
    let extent = light_cap(dl) + cap_angle(ds);
    spread(rng, extent).into_iter().map(|s| (ds, s)).collect()
}

fn far_light(rng: &mut Rng) -> Vec<Scene> {
    [
        1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e12, 1e20, 1e30, 1e36,
    ]
    .into_iter()
    .map(|dl| {
        let frame = rng.frame();
        let mut receivers = Vec::new();
        for _ in 0..2 {
            let ds = rng.log_range(1.001, 1e4);
            receivers.extend(spread_at(rng, Some(dl), ds));
        }
        frame_scene(Category::FarLight, frame, Some(dl), receivers)
    })
    .collect()
}

fn light_near_surface(rng: &mut Rng) -> Vec<Scene> {
    [1e-2, 1e-3, 1e-4, 1e-5, 2f64.powi(-16), 2f64.powi(-20)]
        .into_iter()
        .map(|h| {
            let frame = rng.frame();
            let dl = Some(1.0 + h);
            let mut receivers = Vec::new();
            for _ in 0..4 {
                let ds = rng.log_range(1.001, 1e3);
                receivers.extend(spread_at(rng, dl, ds));
            }
            frame_scene(Category::LightNearSurface, frame, dl, receivers)
        })
        .collect()
}

fn receiver_near_surface(rng: &mut Rng) -> Vec<Scene> {
    (8..=22)
        .map(|k| {
            let h = 2f64.powi(-k);
            let frame = rng.frame();
            let dl = (k % 5 != 0).then(|| rng.log_range(1.01, 100.0));
            let mut receivers = spread_at(rng, dl, 1.0 + h);
            // The other side of the surface.
            for _ in 0..3 {
                let sigma = rng.range(0.0, PI);
                receivers.push((1.0 - h, sigma));
            }
            frame_scene(Category::ReceiverNearSurface, frame, dl, receivers)
        })
        .collect()
}

fn near_axis(rng: &mut Rng) -> Vec<Scene> {
    // (light distance, receiver distance); None: directional.
    let combos: [(Option<f64>, f64); 8] = [
        (Some(3.0), 1.5),
        (Some(3.0), 40.0),
        (Some(1.01), 2.0),
        (Some(100.0), 1.001),
        (Some(1e6), 5.0),
        (Some(2.0), 1e5),
        (None, 1.5),
        (None, 1e3),
    ];
    let angles = [1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-15, 1e-30];
    combos
        .into_iter()
        .enumerate()
        .map(|(i, (dl, ds))| {
            let mut receivers = Vec::new();
            // Lights off the axes (odd i): L in the xy plane, S a
            // power-of-two multiple of it plus an offset along z, so that
            // the angle survives rounding. On an axis (even i): L along x, S
            // offset in a random direction of the yz plane.
            let l = if i % 2 == 1 {
                let a = rng.range(0.0, TAU);
                rounded(DVec3::new(a.cos(), a.sin(), 0.0) * dl.unwrap_or(1.0))
            } else {
                rounded(DVec3::X * dl.unwrap_or(1.0))
            };
            let k = 2f64.powf((ds / l.length()).log2().ceil());
            let base = k * l;
            for side in [1.0, -1.0] {
                receivers.push(side * base);
                for &eps in &angles {
                    let offsets: &[f64] = if side > 0.0 { &[1.0, -1.0] } else { &[1.0] };
                    for &o in offsets {
                        let s = if i % 2 == 1 {
                            side * base + DVec3::Z * (o * eps * base.length())
                        } else {
                            let b = rng.range(0.0, TAU);
                            let r = base.length();
                            DVec3::new(
                                side * r * eps.cos(),
                                o * r * eps.sin() * b.cos(),
                                o * r * eps.sin() * b.sin(),
                            )
                        };
                        receivers.push(s);
                    }
                }
            }
            let light = match dl {
                Some(_) => LocalLight(permute(l, i).extend(1.0)),
                None => LocalLight(permute(l, i).extend(0.0)),
            };
            Scene {
                category: Category::NearAxis,
                light,
                receivers: receivers
                    .into_iter()
                    .map(|s| rounded(permute(s, i)))
                    .collect(),
                world: None,
            }
        })
        .collect()
}

fn near_terminator(rng: &mut Rng) -> Vec<Scene> {
    let deltas = [1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7];
    (0..24)
        .map(|i| {
            let frame = rng.frame();
            let dl = (i % 6 != 5).then(|| rng.log_range(1.001, 1e4));
            let ds = rng.log_range(1.001, 1e4);
            let edge = light_cap(dl) + cap_angle(ds);
            let receivers: Vec<(f64, f64)> = deltas
                .iter()
                .flat_map(|&d| [edge - d, edge + d])
                .filter(|s| *s <= PI)
                .map(|s| (ds, s))
                .collect();
            frame_scene(Category::NearTerminator, frame, dl, receivers)
        })
        .collect()
}

fn far_receiver(rng: &mut Rng) -> Vec<Scene> {
    let mut scenes = Vec::new();
    for ds in [1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e12, 1e20, 1e30] {
        for j in 0..3 {
            let frame = rng.frame();
            let dl = (j != 2).then(|| rng.log_range(1.01, 1e4));
            let receivers = spread_at(rng, dl, ds);
            scenes.push(frame_scene(Category::FarReceiver, frame, dl, receivers));
        }
    }
    scenes
}

fn world_spheres(rng: &mut Rng) -> Result<Vec<Scene>> {
    let centres = [
        DVec3::new(1.0e6, -2.5e5, 3.3e4),
        DVec3::new(-7.1e3, 4.2e2, 9.9e3),
    ];
    let mut scenes = Vec::new();
    for centre in centres {
        for e in -3..=3 {
            let sphere = Sphere::new(centre, 10f64.powi(e))?;
            let frame = rng.frame();
            let dl = rng.log_range(1.05, 1e3);
            let world_light = sphere.to_world(dl * frame.e1);
            let light = Setup::new(sphere, Light::Point(world_light))?
                .local_light()?
                .rounded_to_f32();
            let mut receivers = Vec::new();
            for _ in 0..2 {
                let ds = rng.log_range(1.01, 1e4);
                for (d, sigma) in spread_at(rng, Some(dl), ds) {
                    let world = sphere.to_world(frame.at(d, sigma));
                    receivers.push(rounded(sphere.to_local(world)));
                }
            }
            scenes.push(Scene {
                category: Category::WorldSpheres,
                light,
                receivers,
                world: Some(sphere),
            });
        }
    }
    Ok(scenes)
}

fn directional(rng: &mut Rng) -> Vec<Scene> {
    (0..10)
        .map(|_| {
            let frame = rng.frame();
            let ds = rng.log_range(1.001, 1e6);
            let mut receivers = spread_at(rng, None, ds);
            let hugging = 1.0 + 2f64.powi(-(rng.range(8.0, 21.0) as i32));
            receivers.extend(spread_at(rng, None, hugging));
            frame_scene(Category::Directional, frame, None, receivers)
        })
        .collect()
}

fn random(rng: &mut Rng) -> Vec<Scene> {
    (0..24)
        .map(|i| {
            let light = if i % 4 == 3 {
                directional_light(rng.direction())
            } else {
                point_light(rng.direction() * rng.log_range(1.0 + 2f64.powi(-14), 1e4))
            };
            let receivers = (0..10)
                .map(|_| rounded(rng.direction() * rng.log_range(1.0 + 2f64.powi(-20), 1e4)))
                .collect();
            Scene {
                category: Category::Random,
                light,
                receivers,
                world: None,
            }
        })
        .collect()
}

/// The stress suite: every category of [`Category::ALL`], deterministic.
pub fn suite() -> Result<Vec<Scene>> {
    let mut rng = Rng(0x5eed_a1ba_2e4e);
    let mut scenes = far_light(&mut rng);
    scenes.extend(light_near_surface(&mut rng));
    scenes.extend(receiver_near_surface(&mut rng));
    scenes.extend(near_axis(&mut rng));
    scenes.extend(near_terminator(&mut rng));
    scenes.extend(far_receiver(&mut rng));
    scenes.extend(world_spheres(&mut rng)?);
    scenes.extend(directional(&mut rng));
    scenes.extend(random(&mut rng));
    Ok(scenes)
}

/// Signed angle of S from the terminator, σ − α_l − α_s, in f64 (negative on
/// the lit side). For reports and coverage checks; the truth decides the
/// status itself.
pub fn terminator_margin(s: DVec3, light: &LocalLight) -> f64 {
    let sigma = angle_between(s, light.xyz());
    let cap = |v: DVec3| reference::norm2_minus_one(v).max(0.0).sqrt().atan();
    let alpha_l = if light.is_directional() {
        FRAC_PI_2
    } else {
        cap(light.xyz())
    };
    sigma - alpha_l - cap(s)
}

/// Radial, in-plane tangent and plane-normal unit vectors of `x` in the
/// plane of S and L (any orthonormal pair when S ∥ L).
fn perturbation_axes(x: DVec3, plane_normal: Option<DVec3>) -> [DVec3; 3] {
    let r = x.normalize();
    let n = plane_normal.unwrap_or_else(|| r.any_orthogonal_vector().normalize());
    [r, n.cross(r).normalize(), n]
}

/// The 12 (10 for a directional light) inputs at `scale` rounding units
/// from (s, light).
fn perturbations(s: DVec3, light: &LocalLight, scale: f64) -> Vec<(DVec3, LocalLight)> {
    let l = light.xyz();
    let n = s.cross(l);
    let n = (n.length() > 0.0).then(|| n.normalize());
    let eps = scale * F32_ROUNDING_UNIT;
    let mut out = Vec::with_capacity(12);
    for axis in perturbation_axes(s, n) {
        for sign in [1.0, -1.0] {
            out.push((s + sign * eps * s.length() * axis, *light));
        }
    }
    let light_axes = perturbation_axes(l, n);
    // Lengthening a direction changes nothing: only turn it.
    let first = usize::from(light.is_directional());
    for axis in &light_axes[first..] {
        for sign in [1.0, -1.0] {
            let moved = l + sign * eps * l.length() * *axis;
            out.push((s, LocalLight(moved.extend(light.0.w))));
        }
    }
    out
}

/// The truth's status at perturbed inputs; `None` when the perturbation
/// has pushed the light onto or into the sphere, where the problem itself
/// ends (a boundary like any other).
fn perturbed_status(s: DVec3, light: &LocalLight) -> Result<Option<Status>> {
    match truth::status(s, light) {
        Ok(status) => Ok(Some(status)),
        Err(Error::LightInsideSphere { .. }) => Ok(None),
        Err(e) => Err(e),
    }
}

/// True when turning S or the light by `scale` rounding units within their
/// plane can carry S through the point exactly behind the sphere (σ = π),
/// which is in the shadow whatever the distances.
fn turns_past_the_antipode(s: DVec3, light: &LocalLight, scale: f64) -> bool {
    let sigma = angle_between(s, light.xyz());
    PI - sigma <= (scale * F32_ROUNDING_UNIT).atan()
}

/// The truth at `s` with its conditioning κ and boundary band (see the
/// module docs).
///
/// The band is where the truth's status changes somewhere along the
/// perturbations of up to 64 rounding units, not only at their ends. Along
/// each of them σ and the distances change monotonically, so the status can
/// change at most once, except where an in-plane turn carries S through the
/// antipode σ = π: there a lit S, far from both the sphere and the axis
/// behind it in absolute terms, can still be a fraction of a rounding unit
/// of angle away from the shadow on the axis (a receiver 1e20 radii away and
/// 1e12 radii off the axis is lit, but a turn of 2⁻²⁶ rad puts it in the
/// shadow). Both are checked.
pub fn condition(s: DVec3, light: &LocalLight) -> Result<Conditioned> {
    let truth = truth::solve(s, light)?;
    let mut in_status_band = truth.status == Status::Lit
        && turns_past_the_antipode(s, light, STATUS_BAND_ROUNDING_UNITS);
    for scale in [STATUS_BAND_ROUNDING_UNITS, 1.0] {
        for (ps, pl) in perturbations(s, light, scale) {
            in_status_band |= perturbed_status(ps, &pl)? != Some(truth.status);
        }
    }
    let mut kappa = f64::NAN;
    if truth.status == Status::Lit {
        kappa = 0.0;
        for (ps, pl) in perturbations(s, light, 1.0) {
            // Perturbations that leave the lit region have no N to compare.
            if perturbed_status(ps, &pl)? == Some(Status::Lit) {
                let moved = truth::solve(ps, &pl)?;
                kappa = kappa.max(angle_between(moved.normal, truth.normal));
            }
        }
    }
    Ok(Conditioned {
        truth,
        kappa,
        in_status_band,
    })
}

/// Judges one solver's answer at a point against the truth.
pub fn judge(candidate: Candidate, c: &Conditioned, status: Status, normal: DVec3) -> Outcome {
    let tolerance = candidate.tolerance(if c.kappa.is_nan() { 0.0 } else { c.kappa });
    if status != c.truth.status {
        return Outcome {
            status,
            error: f64::NAN,
            tolerance,
            ok: c.in_status_band,
        };
    }
    if status != Status::Lit {
        return Outcome {
            status,
            error: f64::NAN,
            tolerance,
            ok: true,
        };
    }
    let error = angle_between(normal, c.truth.normal);
    // A NaN normal for a lit point is the worst error there is.
    let error = if error.is_nan() { f64::INFINITY } else { error };
    Outcome {
        status,
        error,
        tolerance,
        ok: error <= tolerance,
    }
}

/// The default kernel on the GPU for sphere-local receivers: the same
/// variant and packing as `alhazen solve`.
pub fn gpu_solve(
    gpu: &mut GpuSolver,
    local: &[DVec3],
    light: &LocalLight,
) -> Result<Vec<(DVec3, Status)>> {
    gpu_solve_with(gpu, local, light, Solver::Robust)
}

/// [`gpu_solve`] with another solver variant.
pub fn gpu_solve_with(
    gpu: &mut GpuSolver,
    local: &[DVec3],
    light: &LocalLight,
    solver: Solver,
) -> Result<Vec<(DVec3, Status)>> {
    let data = gpu.solve_points(local, light, &Sphere::UNIT, solver)?;
    data.normal
        .iter()
        .zip(&data.mask)
        .map(|(n, &m)| {
            let status = Status::from_code(m)
                .ok_or_else(|| Error::Gpu(format!("the kernel wrote status code {m}")))?;
            Ok((DVec3::new(n[0] as f64, n[1] as f64, n[2] as f64), status))
        })
        .collect()
}

fn row_for(
    points: &[&PointResult],
    category: Option<Category>,
    candidate: Candidate,
) -> Option<CategoryRow> {
    let outcomes: Vec<(&PointResult, &Outcome)> = points
        .iter()
        .filter_map(|p| Some((*p, p.outcome(candidate)?)))
        .collect();
    if outcomes.is_empty() {
        return None;
    }
    let errors: Vec<f64> = outcomes
        .iter()
        .filter(|(_, o)| !o.error.is_nan())
        .map(|(_, o)| o.error)
        .collect();
    let stats = ErrorStats::from_values(&errors);
    let max_ratio = outcomes
        .iter()
        .filter(|(_, o)| !o.error.is_nan())
        .map(|(_, o)| o.error / o.tolerance)
        .fold(0.0, f64::max);
    let mismatches = outcomes
        .iter()
        .filter(|(p, o)| o.status != p.status)
        .count();
    let mismatches_outside_band = outcomes
        .iter()
        .filter(|(p, o)| o.status != p.status && !p.in_status_band)
        .count();
    Some(CategoryRow {
        category,
        candidate,
        points: outcomes.len(),
        lit: outcomes
            .iter()
            .filter(|(p, _)| p.status == Status::Lit)
            .count(),
        max_error: stats.max,
        max_ratio,
        p99_error: stats.p99,
        mismatches,
        mismatches_outside_band,
        passed: outcomes.iter().all(|(_, o)| o.ok),
    })
}

/// Measures `scenes` with the suite's rules: the truth and κ on all cores,
/// the f64 reference, and the GPU kernel when `gpu` is given.
pub fn run_scenes(scenes: &[Scene], gpu: Option<&mut GpuSolver>) -> Result<StressReport> {
    let mut times = StageTimes::default();
    let flat: Vec<(usize, DVec3)> = scenes
        .iter()
        .enumerate()
        .flat_map(|(i, sc)| sc.receivers.iter().map(move |&s| (i, s)))
        .collect();

    let start = Instant::now();
    let conditioned: Vec<Conditioned> = flat
        .par_iter()
        .map(|&(i, s)| condition(s, &scenes[i].light))
        .collect::<Result<_>>()?;
    times.truth = start.elapsed();

    let start = Instant::now();
    let references: Vec<reference::Reflection> = flat
        .par_iter()
        .map(|&(i, s)| reference::reflection_point(s, &scenes[i].light))
        .collect();
    times.reference = start.elapsed();

    let start = Instant::now();
    let mut gpu_results: Option<Vec<(DVec3, Status)>> = None;
    let adapter = gpu.as_ref().map(|g| g.context.describe());
    if let Some(gpu) = gpu {
        let mut all = Vec::with_capacity(flat.len());
        for scene in scenes {
            all.extend(gpu_solve(gpu, &scene.receivers, &scene.light)?);
        }
        gpu_results = Some(all);
    }
    times.gpu = start.elapsed();

    let points: Vec<PointResult> = flat
        .iter()
        .enumerate()
        .map(|(j, &(i, s))| {
            let c = &conditioned[j];
            let light = &scenes[i].light;
            let r = &references[j];
            PointResult {
                category: scenes[i].category,
                scene: i,
                s,
                light: light.0,
                status: c.truth.status,
                terminator_margin: terminator_margin(s, light),
                kappa: c.kappa,
                truth_bracket: c.truth.bracket,
                in_status_band: c.in_status_band,
                gpu: gpu_results
                    .as_ref()
                    .map(|g| judge(Candidate::Gpu, c, g[j].1, g[j].0)),
                reference: judge(Candidate::Reference, c, r.status, r.normal),
            }
        })
        .collect();

    let mut rows = Vec::new();
    let mut categories: Vec<Category> = scenes.iter().map(|s| s.category).collect();
    categories.sort();
    categories.dedup();
    for candidate in [Candidate::Gpu, Candidate::Reference] {
        for &category in &categories {
            let in_category: Vec<&PointResult> =
                points.iter().filter(|p| p.category == category).collect();
            rows.extend(row_for(&in_category, Some(category), candidate));
        }
        let all: Vec<&PointResult> = points.iter().collect();
        rows.extend(row_for(&all, None, candidate));
    }
    Ok(StressReport {
        adapter,
        date: crate::report::utc_date(SystemTime::now()),
        rows,
        points,
        times,
    })
}

/// What `alhazen stress` writes besides the table.
#[derive(Debug, Serialize)]
struct JsonReport<'a> {
    date: &'a str,
    adapter: Option<&'a str>,
    passed: bool,
    rows: &'a [CategoryRow],
    times: StageTimes,
    failures: Vec<&'a PointResult>,
}

/// File name of the error-against-κ chart in the output directory.
pub const CHART_FILE: &str = "stress_error_vs_kappa.png";

/// File name of the JSON summary (rows, times, failing points).
pub const JSON_FILE: &str = "stress.json";

impl StressReport {
    /// Writes the chart ([`CHART_FILE`]) and the JSON summary
    /// ([`JSON_FILE`]) into `dir`, creating it; returns their paths.
    pub fn write_outputs(&self, dir: &Path) -> Result<Vec<PathBuf>> {
        std::fs::create_dir_all(dir).map_err(|source| Error::Write {
            path: dir.to_path_buf(),
            source,
        })?;
        let chart = dir.join(CHART_FILE);
        self.chart().render(1000, 640).save_png(&chart)?;
        let json = dir.join(JSON_FILE);
        let summary = JsonReport {
            date: &self.date,
            adapter: self.adapter.as_deref(),
            passed: self.passed(),
            rows: &self.rows,
            times: self.times,
            failures: self.failures(),
        };
        write_atomic(&json, |w| {
            serde_json::to_writer_pretty(&mut *w, &summary).map_err(std::io::Error::other)?;
            w.write_all(b"\n")
        })?;
        Ok(vec![chart, json])
    }
}

/// Builds and measures the whole suite ([`suite`], then [`run_scenes`]).
pub fn run(gpu: Option<&mut GpuSolver>) -> Result<StressReport> {
    run_scenes(&suite()?, gpu)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tolerances_have_their_floors_and_slopes() {
        assert_eq!(Candidate::Gpu.tolerance(0.0), GPU_TOLERANCE_FLOOR_RAD);
        assert_eq!(Candidate::Gpu.tolerance(1e-3), 8e-3);
        assert_eq!(
            Candidate::Reference.tolerance(0.0),
            REFERENCE_TOLERANCE_FLOOR_RAD
        );
        let k = 1.0;
        assert_eq!(Candidate::Reference.tolerance(k), 8.0 * 2f64.powi(-29));
        assert_eq!(F32_ROUNDING_UNIT, 2f64.powi(-24));
        assert_eq!(F64_PER_F32_ROUNDING, 2f64.powi(-29));
    }
}
