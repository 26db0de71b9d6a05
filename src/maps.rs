//! Highlight maps: receiver grids on the host, and the PNG maps drawn from
//! the results.
//!
//! * [`Grid`] turns a plane or environment receiver set of a scene into the
//!   sphere-local f32 parameters of the kernel's grid modes, in f64 on the
//!   host. A grid is processed in [`Band`]s of whole rows, so that memory is
//!   bounded whatever the resolution; a band is the grid's dispatch
//!   started at its first receiver, so banding changes no receiver.
//! * [`receiver_position`] is the f32 CPU twin of the WGSL
//!   `receiver_position`, with the same operations in the same order, so
//!   that the CPU reference is evaluated at exactly the receivers the GPU
//!   solved (a driver that fuses multiply-adds may differ by an ulp).
//! * [`Painter`] gives each receiver its colour in one map; [`Key`] is the
//!   panel beside it (title, what the axes are, colour bar or legend) and
//!   [`MapImage`] lays out one PNG: the map, enlarged by an integer factor
//!   when the grid is small, with the key panel on its right, written row by
//!   row into a `png` stream so that a 16384 × 16384 map never exists in
//!   memory.

use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::io::Write;
use std::ops::Range;

use glam::{DVec3, Vec3};
use serde::Serialize;

use crate::kernel::{KernelParams, ReceiverKind};
use crate::plot::{self, BLACK, Canvas, Rgb, WHITE};
use crate::reference::Reflection;
use crate::scene::{EnvironmentSpec, LocalLight, PlaneSpec, Sphere, Status};

/// Default receivers per band (a band is at least one row): 2¹⁸ keeps the
/// host arrays of a band, for all outputs and the reference, near 50 MiB.
pub const BAND_RECEIVERS: u64 = 1 << 18;

/// A plane or environment grid of receivers, in world coordinates (f64).
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// [`ReceiverKind::PlaneGrid`] or [`ReceiverKind::EnvGrid`].
    pub kind: ReceiverKind,
    /// Columns.
    pub width: u32,
    /// Rows; row 0 is the top row of the map.
    pub height: u32,
    /// Plane: top-left corner of the map. Environment: the centre.
    origin: DVec3,
    /// Plane: step between columns. Environment: longitude 0 × radius.
    axis_u: DVec3,
    /// Plane: step between rows (downwards). Environment: longitude +90° × radius.
    axis_v: DVec3,
    /// Environment: up × radius.
    axis_w: DVec3,
    /// The sphere, for the world-to-local map.
    sphere: Sphere,
}

impl Grid {
    /// The grid of a plane receiver set. Row 0 (the map's top row) runs
    /// along `corner + edge_v`, so that `edge_v` points up in the map.
    pub fn plane(spec: &PlaneSpec, sphere: &Sphere) -> Grid {
        let [width, height] = spec.resolution;
        Grid {
            kind: ReceiverKind::PlaneGrid,
            width,
            height,
            origin: spec.corner + spec.edge_v,
            axis_u: spec.edge_u / width as f64,
            axis_v: -spec.edge_v / height as f64,
            axis_w: DVec3::ZERO,
            sphere: *sphere,
        }
    }

    /// The grid of an environment receiver set.
    pub fn environment(spec: &EnvironmentSpec, sphere: &Sphere) -> Grid {
        let [width, height] = spec.resolution;
        let up = spec.up.normalize();
        let forward = (spec.forward - spec.forward.dot(up) * up).normalize();
        let east = up.cross(forward);
        Grid {
            kind: ReceiverKind::EnvGrid,
            width,
            height,
            origin: spec.centre,
            axis_u: forward * spec.radius,
            axis_v: east * spec.radius,
            axis_w: up * spec.radius,
            sphere: *sphere,
        }
    }

    /// Number of receivers.
    pub fn len(&self) -> u64 {
        self.width as u64 * self.height as u64
    }

    /// True when the grid has no receivers (never, for a validated scene).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Rows per band of at most `band_receivers` receivers, at least one.
    pub fn rows_per_band(&self, band_receivers: u64) -> u32 {
        (band_receivers / self.width.max(1) as u64).clamp(1, self.height.max(1) as u64) as u32
    }

    /// The bands covering the grid, top to bottom, each of at most
    /// `band_receivers` receivers (and at least one row).
    pub fn band_rows(&self, band_receivers: u64) -> impl Iterator<Item = Range<u32>> + '_ {
        let step = self.rows_per_band(band_receivers);
        (0..self.height)
            .step_by(step as usize)
            .map(move |r| r..(r + step).min(self.height))
    }

    /// Longitude of column `col` (radians, −π..π, cell centres).
    pub fn longitude(&self, col: u32) -> f64 {
        -PI + (col as f64 + 0.5) * (2.0 * PI / self.width as f64)
    }

    /// Latitude of row `row` (radians, π/2 at the top, cell centres).
    pub fn latitude(&self, row: u32) -> f64 {
        PI / 2.0 - (row as f64 + 0.5) * (PI / self.height as f64)
    }

    /// For an environment grid, the fractional (column, row) where the
    /// direction `dir` (from the centre) falls; `None` for a plane grid.
    pub fn direction_position(&self, dir: DVec3) -> Option<(f64, f64)> {
        if self.kind != ReceiverKind::EnvGrid || dir.length() == 0.0 {
            return None;
        }
        let d = dir.normalize();
        let lon = d.dot(self.axis_v).atan2(d.dot(self.axis_u));
        let lat = (d.dot(self.axis_w.normalize())).clamp(-1.0, 1.0).asin();
        Some((
            (lon + PI) / (2.0 * PI) * self.width as f64,
            (PI / 2.0 - lat) / PI * self.height as f64,
        ))
    }

    /// The exact world position of receiver (`col`, `row`), in f64. The
    /// receivers solved are this position rounded through the f32
    /// sphere-local parameters (see [`Band::positions`]).
    pub fn world_position(&self, col: u32, row: u32) -> DVec3 {
        match self.kind {
            ReceiverKind::EnvGrid => {
                let (lon, lat) = (self.longitude(col), self.latitude(row));
                self.origin
                    + lat.cos() * (lon.cos() * self.axis_u + lon.sin() * self.axis_v)
                    + lat.sin() * self.axis_w
            }
            _ => self.origin + (col as f64 + 0.5) * self.axis_u + (row as f64 + 0.5) * self.axis_v,
        }
    }

    /// The band of rows `rows`: the grid's kernel geometry and table, in
    /// sphere-local f32, with `first` at the band's first receiver. The
    /// receivers are those of a dispatch over the whole grid, bit for bit,
    /// however the grid is cut into bands.
    pub fn band(&self, rows: Range<u32>) -> Band {
        let r = self.sphere.radius;
        let f32x4 = |v: DVec3, w: f32| {
            let v = v.as_vec3();
            [v.x, v.y, v.z, w]
        };
        let mut geometry = KernelParams {
            width: self.width,
            first: rows.start,
            origin: f32x4(self.sphere.to_local(self.origin), 1.0),
            axis_u: f32x4(self.axis_u / r, 0.0),
            axis_v: f32x4(self.axis_v / r, 0.0),
            ..bytemuck::Zeroable::zeroed()
        };
        let mut table = Vec::new();
        if self.kind == ReceiverKind::EnvGrid {
            geometry.axis_w = f32x4(self.axis_w / r, 0.0);
            // Every column's longitude, then every row's latitude: W + H
            // entries, at most 256 KiB.
            let cos_sin = |a: f64| [a.cos() as f32, a.sin() as f32];
            table.extend((0..self.width).map(|c| cos_sin(self.longitude(c))));
            table.extend((0..self.height).map(|row| cos_sin(self.latitude(row))));
        }
        Band {
            kind: self.kind,
            first_row: rows.start,
            rows: rows.end - rows.start,
            width: self.width,
            geometry,
            table,
            points: Vec::new(),
        }
    }
}

/// A band of receivers: whole rows of a grid, or a chunk of a points set.
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// Where the receivers come from.
    pub kind: ReceiverKind,
    /// Grid: index of the band's first row. Points: index of the first point.
    pub first_row: u32,
    /// Grid: rows in the band. Points: 1.
    pub rows: u32,
    /// Grid: columns. Points: the number of points.
    pub width: u32,
    /// Kernel parameters with the grid geometry (`origin`, `axis_*`,
    /// `width`) and `first` (the band's first row in the grid) set,
    /// and the light, sphere and count not.
    pub geometry: KernelParams,
    /// Environment grids: (cos, sin) of each column's longitude, then of
    /// each row's latitude (binding 1).
    pub table: Vec<[f32; 2]>,
    /// Points: sphere-local receivers (binding 1).
    pub points: Vec<[f32; 4]>,
}

impl Band {
    /// A band of sphere-local points (see [`crate::kernel::pack_receivers`]).
    pub fn points(points: Vec<[f32; 4]>, first: u32) -> Band {
        Band {
            kind: ReceiverKind::Points,
            first_row: first,
            rows: 1,
            width: points.len() as u32,
            geometry: bytemuck::Zeroable::zeroed(),
            table: Vec::new(),
            points,
        }
    }

    /// Receivers in the band.
    pub fn len(&self) -> usize {
        match self.kind {
            ReceiverKind::Points => self.points.len(),
            _ => self.rows as usize * self.width as usize,
        }
    }

    /// True when the band has no receivers.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The kernel parameters of this band for one light.
    pub fn params(&self, light: &LocalLight, sphere: &Sphere, intensity: f64) -> KernelParams {
        let base = KernelParams::points(light, sphere, intensity as f32, 0);
        KernelParams {
            origin: self.geometry.origin,
            axis_u: self.geometry.axis_u,
            axis_v: self.geometry.axis_v,
            axis_w: self.geometry.axis_w,
            width: self.geometry.width,
            first: self.geometry.first,
            ..base
        }
    }

    /// The sphere-local f32 position of every receiver of the band, as the
    /// kernel computes it ([`receiver_position`]), in band order.
    pub fn positions(&self) -> Vec<Vec3> {
        (0..self.len() as u32)
            .map(|i| receiver_position(self.kind, &self.geometry, &self.table, &self.points, i))
            .collect()
    }
}

/// The f32 twin of `receiver_position` in `shaders/kernel.wgsl`: the
/// sphere-local position of receiver `i` of a dispatch with `params`
/// (grids: column `i % width` of row `params.first + i / width`, as the
/// shader's row-wise dispatch numbers them). Keep the two in
/// sync, operation for operation. `table` is binding 1 of an environment
/// grid, `points` binding 1 of a points dispatch.
pub fn receiver_position(
    kind: ReceiverKind,
    params: &KernelParams,
    table: &[[f32; 2]],
    points: &[[f32; 4]],
    i: u32,
) -> Vec3 {
    let v = |a: [f32; 4]| Vec3::new(a[0], a[1], a[2]);
    match kind {
        ReceiverKind::Points => v(points[i as usize]),
        ReceiverKind::PlaneGrid => {
            let col = (i % params.width) as f32 + 0.5;
            let row = (params.first + i / params.width) as f32 + 0.5;
            v(params.origin) + col * v(params.axis_u) + row * v(params.axis_v)
        }
        ReceiverKind::EnvGrid => {
            let lon = table[(i % params.width) as usize];
            let lat = table[(params.width + params.first + i / params.width) as usize];
            let horizontal = lon[0] * v(params.axis_u) + lon[1] * v(params.axis_v);
            v(params.origin) + lat[0] * horizontal + lat[1] * v(params.axis_w)
        }
    }
}

// ---------------------------------------------------------------------------
// Results and colours

/// Results of one band for one light, from either backend, in f64 (an f32
/// GPU value widens exactly). Vectors of outputs not computed are empty.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LightResults {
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
    /// The CPU reference at the same receivers (for the error map).
    pub reference: Vec<Reflection>,
    /// Angle between the normal and the reference's, NaN unless both lit.
    pub error: Vec<f64>,
}

/// Normal map colour of "no reflection" (shadowed or inside): no unit
/// normal maps to black.
pub const NO_REFLECTION: Rgb = [0, 0, 0];
/// Mask colour of lit receivers.
pub const LIT: Rgb = [250, 212, 72];
/// Mask colour of shadowed receivers.
pub const SHADOWED: Rgb = [44, 62, 120];
/// Mask colour of receivers inside the sphere.
pub const INSIDE: Rgb = [196, 58, 58];
/// Scalar maps: no reflected light reaches the receiver. A light grey that
/// none of the colormaps used (inferno, viridis, cividis) contains.
pub const NO_LIGHT: Rgb = [214, 214, 214];
/// Error map: both results agree that there is no reflection.
pub const NOT_COMPARED: Rgb = NO_LIGHT;
/// Error map: the GPU's status differs from the reference's.
pub const STATUS_DIFFERS: Rgb = [255, 0, 204];
/// Background of the padding and the key panel.
pub const BACKGROUND: Rgb = WHITE;

/// The angular errors that the error map's colour bar spans, in radians:
/// fixed, so that error maps of different scenes compare.
pub const ERROR_RANGE: (f64, f64) = (1e-9, 1e-3);

/// Normal map colour: N·0.5 + 0.5 as RGB.
pub fn normal_colour(n: DVec3) -> Rgb {
    if !n.is_finite() {
        return NO_REFLECTION;
    }
    let c = |x: f64| ((x * 0.5 + 0.5) * 255.0).round().clamp(0.0, 255.0) as u8;
    [c(n.x), c(n.y), c(n.z)]
}

/// Mask colour of a status.
pub fn mask_colour(status: Status) -> Rgb {
    match status {
        Status::Lit => LIT,
        Status::Shadowed => SHADOWED,
        Status::Inside => INSIDE,
    }
}

fn gradient_colour(gradient: colorous::Gradient, t: f64) -> Rgb {
    let c = gradient.eval_continuous(if t.is_finite() { t } else { 0.0 });
    [c.r, c.g, c.b]
}

/// How values map to positions 0..1 along a colour bar.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "scale", rename_all = "snake_case")]
pub enum Scale {
    /// log10(v) from `lo` to `hi` (both > 0).
    Log {
        /// Value at the bottom of the bar.
        lo: f64,
        /// Value at the top.
        hi: f64,
    },
    /// v from `lo` to `hi`.
    Linear {
        /// Value at the bottom of the bar.
        lo: f64,
        /// Value at the top.
        hi: f64,
    },
}

impl Scale {
    /// Position of `v` along the bar, clamped to 0..1.
    pub fn position(&self, v: f64) -> f64 {
        let t = match *self {
            Scale::Log { lo, hi } => (v.log10() - lo.log10()) / (hi.log10() - lo.log10()),
            Scale::Linear { lo, hi } => (v - lo) / (hi - lo),
        };
        if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) }
    }

    /// A log scale for positive `samples`: from the 2nd percentile (at most
    /// six decades below the top) to the largest, widened to 1-2-5 values.
    pub fn log_from_samples(samples: &[f64]) -> Scale {
        let mut v: Vec<f64> = samples
            .iter()
            .copied()
            .filter(|x| x.is_finite() && *x > 0.0)
            .collect();
        if v.is_empty() {
            return Scale::Log { lo: 1e-3, hi: 1.0 };
        }
        v.sort_by(f64::total_cmp);
        let hi = v[v.len() - 1];
        let lo = v[(v.len() - 1) / 50].max(hi * 1e-6);
        let (lo, hi) = (nice_below(lo), nice_above(hi));
        let lo = if lo < hi { lo } else { hi / 10.0 };
        Scale::Log { lo, hi }
    }

    /// A linear scale for finite `samples`, widened to round values.
    pub fn linear_from_samples(samples: &[f64]) -> Scale {
        let finite = samples.iter().copied().filter(|x| x.is_finite());
        let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
        if !(lo.is_finite() && hi.is_finite()) {
            return Scale::Linear { lo: 0.0, hi: 1.0 };
        }
        let step = nice_step(((hi - lo) / 5.0).max(hi.abs() * 1e-6).max(1e-12));
        let (lo, hi) = ((lo / step).floor() * step, (hi / step).ceil() * step);
        let hi = if hi > lo { hi } else { lo + step };
        Scale::Linear { lo, hi }
    }

    /// Tick labels and their positions: decades (and 2, 5 when the range
    /// is narrow) or round steps, plus the two ends.
    pub fn ticks(&self) -> Vec<(String, f64)> {
        let mut values = Vec::new();
        match *self {
            Scale::Log { lo, hi } => {
                let (a, b) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
                let decades = b - a;
                let step = (decades / 8).max(1);
                let mantissas: &[f64] = if decades <= 2 {
                    &[1.0, 2.0, 5.0]
                } else {
                    &[1.0]
                };
                for e in (a..=b).step_by(step as usize) {
                    for m in mantissas {
                        values.push(m * 10f64.powi(e));
                    }
                }
            }
            Scale::Linear { lo, hi } => {
                let step = nice_step((hi - lo) / 5.0);
                let mut k = (lo / step).ceil();
                while k * step <= hi + step * 1e-9 {
                    values.push(k * step);
                    k += 1.0;
                }
            }
        }
        let (lo, hi) = match *self {
            Scale::Log { lo, hi } | Scale::Linear { lo, hi } => (lo, hi),
        };
        let mut ticks: Vec<(String, f64)> = vec![(plot::format_tick(lo), 0.0)];
        for v in values {
            let t = self.position(v);
            if v > lo && v < hi && ticks.iter().all(|(_, u)| (t - u).abs() > 0.06) {
                ticks.push((plot::format_tick(v), t));
            }
        }
        ticks.retain(|(_, t)| (1.0 - t).abs() > 0.06);
        ticks.push((plot::format_tick(hi), 1.0));
        ticks
    }
}

/// 1, 2 or 5 × 10ᵏ, the smallest at or above `v` (> 0).
fn nice_above(v: f64) -> f64 {
    let e = 10f64.powf(v.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * e)
        .find(|&x| x >= v * (1.0 - 1e-12))
        .unwrap_or(10.0 * e)
}

/// 1, 2 or 5 × 10ᵏ, the largest at or below `v` (> 0).
fn nice_below(v: f64) -> f64 {
    let e = 10f64.powf(v.log10().floor());
    [5.0, 2.0, 1.0]
        .iter()
        .map(|m| m * e)
        .find(|&x| x <= v * (1.0 + 1e-12))
        .unwrap_or(e)
}

/// A round step (1, 2 or 5 × 10ᵏ) close to `v`.
fn nice_step(v: f64) -> f64 {
    if !(v.is_finite() && v > 0.0) {
        return 1.0;
    }
    nice_above(v)
}

/// What one map shows, and for which light.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Painter {
    /// N·0.5 + 0.5 as RGB for one light.
    Normal(usize),
    /// Lit, shadowed, inside for one light.
    Mask(usize),
    /// Path length, linear.
    PathLength(usize, Scale),
    /// Angle of incidence in degrees, 0 to 90.
    Incidence(usize),
    /// Irradiance of one light, log scale.
    Irradiance(usize, Scale),
    /// Irradiance summed over all lights, log scale.
    TotalIrradiance(Scale),
    /// GPU-vs-CPU angular error for one light, log scale.
    Error(usize),
}

impl Painter {
    /// The light this map belongs to; `None` for the total irradiance.
    pub fn light(&self) -> Option<usize> {
        match *self {
            Painter::Normal(l)
            | Painter::Mask(l)
            | Painter::PathLength(l, _)
            | Painter::Incidence(l)
            | Painter::Irradiance(l, _)
            | Painter::Error(l) => Some(l),
            Painter::TotalIrradiance(_) => None,
        }
    }

    /// The output name the map is named after.
    pub fn output_name(&self) -> &'static str {
        match self {
            Painter::Normal(_) => "normal",
            Painter::Mask(_) => "mask",
            Painter::PathLength(..) => "path_length",
            Painter::Incidence(_) => "incidence",
            Painter::Irradiance(..) | Painter::TotalIrradiance(_) => "irradiance",
            Painter::Error(_) => "error",
        }
    }

    /// The colour of receiver `i` of a band, given every light's results.
    pub fn colour(&self, results: &[LightResults], i: usize) -> Rgb {
        let lit = |r: &LightResults| r.status[i] == Status::Lit;
        match *self {
            Painter::Normal(l) => normal_colour(results[l].normal[i]),
            Painter::Mask(l) => mask_colour(results[l].status[i]),
            Painter::PathLength(l, scale) => {
                let r = &results[l];
                if lit(r) && r.path_length[i].is_finite() {
                    gradient_colour(colorous::VIRIDIS, scale.position(r.path_length[i]))
                } else {
                    NO_LIGHT
                }
            }
            Painter::Incidence(l) => {
                let r = &results[l];
                if lit(r) && r.cos_incidence[i].is_finite() {
                    let degrees = r.cos_incidence[i].clamp(-1.0, 1.0).acos().to_degrees();
                    gradient_colour(colorous::CIVIDIS, degrees / 90.0)
                } else {
                    NO_LIGHT
                }
            }
            Painter::Irradiance(l, scale) => irradiance_colour(results[l].irradiance[i], scale),
            Painter::TotalIrradiance(scale) => {
                irradiance_colour(results.iter().map(|r| r.irradiance[i]).sum(), scale)
            }
            Painter::Error(l) => {
                let r = &results[l];
                let reference = r.reference[i].status;
                if r.status[i] != reference {
                    STATUS_DIFFERS
                } else if reference != Status::Lit {
                    NOT_COMPARED
                } else {
                    let (lo, hi) = ERROR_RANGE;
                    // An exact match (error 0) takes the bottom colour.
                    let t = Scale::Log { lo, hi }.position(r.error[i].max(lo));
                    gradient_colour(colorous::VIRIDIS, t)
                }
            }
        }
    }

    /// The key panel of this map. `lines` describe the receivers and the
    /// light; the painter adds what its colours mean.
    pub fn key(&self, mut lines: Vec<String>) -> Key {
        let title = match self {
            Painter::PathLength(..) => "path length".to_string(),
            Painter::TotalIrradiance(_) => "irradiance".to_string(),
            _ => self.output_name().to_string(),
        };
        let legend = match *self {
            Painter::Normal(_) => {
                lines.push("RGB = (N + 1) / 2,".into());
                lines.push("N: the sphere's normal".into());
                lines.push("at the reflection point".into());
                let axis = |v: DVec3, name: &str| (normal_colour(v), name.to_string());
                Legend::Swatches(vec![
                    axis(DVec3::X, "N = +x"),
                    axis(-DVec3::X, "N = -x"),
                    axis(DVec3::Y, "N = +y"),
                    axis(-DVec3::Y, "N = -y"),
                    axis(DVec3::Z, "N = +z"),
                    axis(-DVec3::Z, "N = -z"),
                    (NO_REFLECTION, "no reflection".into()),
                ])
            }
            Painter::Mask(_) => Legend::Swatches(vec![
                (LIT, "lit: sees the".into()),
                (BACKGROUND, "  reflected light".into()),
                (SHADOWED, "shadowed: in the".into()),
                (BACKGROUND, "  sphere's shadow".into()),
                (INSIDE, "inside the sphere".into()),
            ]),
            Painter::PathLength(_, scale) => {
                lines.push("|L - P| + |P - S|".into());
                Legend::Bar {
                    gradient: colorous::VIRIDIS,
                    scale,
                    label: "length, linear".into(),
                    extras: vec![(NO_LIGHT, "no reflection".into())],
                }
            }
            Painter::Incidence(_) => Legend::Bar {
                gradient: colorous::CIVIDIS,
                scale: Scale::Linear { lo: 0.0, hi: 90.0 },
                label: "angle, degrees".into(),
                extras: vec![(NO_LIGHT, "no reflection".into())],
            },
            Painter::Irradiance(_, scale) | Painter::TotalIrradiance(scale) => {
                lines.push("reflected light, normal".into());
                lines.push("to the ray; a perfect".into());
                lines.push("mirror".into());
                if matches!(self, Painter::TotalIrradiance(_)) {
                    lines.push("sum over all lights".into());
                }
                Legend::Bar {
                    gradient: colorous::INFERNO,
                    scale,
                    label: "power/area, log".into(),
                    extras: vec![(NO_LIGHT, "no reflected light".into())],
                }
            }
            Painter::Error(_) => {
                lines.push("angle between N from".into());
                lines.push("the GPU (f32) and from".into());
                lines.push("the CPU reference (f64)".into());
                let (lo, hi) = ERROR_RANGE;
                Legend::Bar {
                    gradient: colorous::VIRIDIS,
                    scale: Scale::Log { lo, hi },
                    label: "radians, log".into(),
                    extras: vec![
                        (STATUS_DIFFERS, "status differs".into()),
                        (NOT_COMPARED, "no reflection".into()),
                    ],
                }
            }
        };
        Key {
            title,
            lines,
            legend,
        }
    }
}

fn irradiance_colour(e: f64, scale: Scale) -> Rgb {
    if e > 0.0 && e.is_finite() {
        gradient_colour(colorous::INFERNO, scale.position(e))
    } else {
        NO_LIGHT
    }
}

// ---------------------------------------------------------------------------
// Key panel and image layout

/// The key panel beside a map.
#[derive(Debug, Clone)]
pub struct Key {
    /// Large title: what the map shows.
    pub title: String,
    /// Short lines: the receivers, the light, how to read the map.
    pub lines: Vec<String>,
    /// Colour bar or swatches.
    pub legend: Legend,
}

/// How a key explains the colours.
#[derive(Debug, Clone)]
pub enum Legend {
    /// A vertical colour bar with ticks, and swatches for special colours.
    Bar {
        /// The colormap.
        gradient: colorous::Gradient,
        /// Values along the bar.
        scale: Scale,
        /// Label above the bar.
        label: String,
        /// Special colours and their meaning.
        extras: Vec<(Rgb, String)>,
    },
    /// Colour swatches with labels.
    Swatches(Vec<(Rgb, String)>),
}

/// Width of the key panel, in panel pixels (before its scale).
pub const PANEL_WIDTH: u32 = 216;
/// Smallest height of the key panel, in panel pixels.
pub const PANEL_MIN_HEIGHT: u32 = 320;
/// Small grids are enlarged until the map is at least this tall...
pub const MIN_MAP_HEIGHT: u32 = 320;
/// ...unless that would make it wider than this.
pub const MAX_ENLARGED_WIDTH: u32 = 4096;
/// One key-panel pixel becomes `scale` × `scale` image pixels, with
/// `scale` = max(1, map height / this): the key grows with the map.
pub const PANEL_SCALE_HEIGHT: u32 = 1024;

/// Characters of text that fit on one line of the key panel.
const PANEL_CHARS: usize = ((PANEL_WIDTH - 16) / 8) as usize;

/// The geometry of one map image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Layout {
    /// Grid columns.
    pub grid_width: u32,
    /// Grid rows.
    pub grid_height: u32,
    /// Each receiver is drawn as `zoom` × `zoom` pixels.
    pub zoom: u32,
    /// Each key-panel pixel is drawn as `panel_scale` × `panel_scale` pixels.
    pub panel_scale: u32,
    /// Width of the map part: `grid_width × zoom`.
    pub map_width: u32,
    /// Height of the map part: `grid_height × zoom`.
    pub map_height: u32,
    /// Image width: map and panel.
    pub width: u32,
    /// Image height: the taller of the map and the panel.
    pub height: u32,
}

impl Layout {
    /// The layout of a map of `grid_width` × `grid_height` receivers.
    pub fn new(grid_width: u32, grid_height: u32) -> Layout {
        let (w, h) = (grid_width.max(1), grid_height.max(1));
        let zoom = MIN_MAP_HEIGHT
            .div_ceil(h)
            .min((MAX_ENLARGED_WIDTH / w).max(1))
            .max(1);
        let (map_width, map_height) = (w * zoom, h * zoom);
        let panel_scale = (map_height / PANEL_SCALE_HEIGHT).max(1);
        Layout {
            grid_width: w,
            grid_height: h,
            zoom,
            panel_scale,
            map_width,
            map_height,
            width: map_width + PANEL_WIDTH * panel_scale,
            height: map_height.max(PANEL_MIN_HEIGHT * panel_scale),
        }
    }

    /// The PNG encoder for this layout: 8-bit RGB.
    pub fn encoder<W: Write>(&self, w: W) -> png::Encoder<'static, W> {
        let mut encoder = png::Encoder::new(w, self.width, self.height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_compression(png::Compression::Fast);
        encoder
    }
}

/// Splits `text` into lines of at most `width` characters at spaces,
/// keeping a line that fits (and its indentation) as it is.
fn wrap(text: &str, width: usize) -> Vec<String> {
    if text.len() <= width {
        return vec![text.to_string()];
    }
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in text.split(' ').filter(|w| !w.is_empty()) {
        if !line.is_empty() && line.len() + 1 + word.len() > width {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
}

impl Key {
    /// Draws the panel at its base scale: [`PANEL_WIDTH`] × `height`.
    pub fn draw(&self, height: u32) -> Canvas {
        let mut c = Canvas::new(PANEL_WIDTH, height, BACKGROUND);
        let h = height as i64;
        c.line(0, 0, 0, h - 1, [200, 200, 200]);
        let x = 10;
        let title_scale = if Canvas::text_width(&self.title, 2) <= PANEL_WIDTH as i64 - 2 * x {
            2
        } else {
            1
        };
        c.text(x, 10, &self.title, BLACK, title_scale);
        let mut y = 12 + 8 * title_scale + 10;
        for line in self.lines.iter().flat_map(|l| wrap(l, PANEL_CHARS)) {
            c.text(x, y, &line, [60, 60, 60], 1);
            y += 11;
        }
        y += 8;
        match &self.legend {
            Legend::Swatches(items) => {
                for (colour, label) in items {
                    if *colour != BACKGROUND {
                        c.fill_rect(x, y, 14, 10, *colour);
                        c.stroke_rect(x, y, 14, 10, [90, 90, 90]);
                    }
                    c.text(x + 20, y + 1, label, BLACK, 1);
                    y += 15;
                }
            }
            Legend::Bar {
                gradient,
                scale,
                label,
                extras,
            } => {
                let extras_height = 15 * extras.len() as i64;
                let top = y + 16;
                let bottom = h - 12 - extras_height - 6;
                let bar_height = (bottom - top).max(20);
                let gradient = *gradient;
                plot::colour_bar(
                    &mut c,
                    (x + 2, top, 22, bar_height),
                    &|t| gradient_colour(gradient, t),
                    &scale.ticks(),
                    label,
                );
                let mut ey = top + bar_height + 10;
                for (colour, text) in extras {
                    c.fill_rect(x, ey, 14, 10, *colour);
                    c.stroke_rect(x, ey, 14, 10, [90, 90, 90]);
                    c.text(x + 20, ey + 1, text, BLACK, 1);
                    ey += 15;
                }
            }
        }
        c
    }
}

/// One map image being streamed: its layout, its drawn key panel and the
/// row it is at. Rows go to any `Write` (a `png::StreamWriter`).
#[derive(Debug, Clone)]
pub struct MapImage {
    /// The layout.
    pub layout: Layout,
    panel: Canvas,
    /// Marker pixels over the map, by image row: (x, colour).
    overlay: BTreeMap<u32, Vec<(u32, Rgb)>>,
    next_grid_row: u32,
    row: Vec<u8>,
}

impl MapImage {
    /// A map with this layout and key.
    pub fn new(layout: Layout, key: &Key) -> MapImage {
        let panel = key.draw(layout.height.div_ceil(layout.panel_scale));
        MapImage {
            layout,
            panel,
            overlay: BTreeMap::new(),
            next_grid_row: 0,
            row: Vec::with_capacity(layout.width as usize * 3),
        }
    }

    /// Marks grid position (`col`, `row`) (fractional, in receivers) with a
    /// cross and a label, drawn over the map in black and white so that it
    /// shows on any colour. Call before writing rows.
    pub fn mark(&mut self, col: f64, row: f64, label: &str) {
        const SENTINEL: Rgb = [1, 2, 3];
        let s = self.layout.panel_scale as i64;
        let zoom = self.layout.zoom as f64;
        let (x0, y0) = ((col * zoom).round() as i64, (row * zoom).round() as i64);
        // The cross stays on the point; the label goes to whichever side
        // keeps it inside the map.
        let label_width = Canvas::text_width(label, 1);
        let (cx, cy) = (label_width + 12, 20i64);
        let mut c = Canvas::new(2 * cx as u32 + 1, 2 * cy as u32 + 1, SENTINEL);
        for d in -1..=1 {
            c.line(cx - 7, cy + d, cx + 7, cy + d, BLACK);
            c.line(cx + d, cy - 7, cx + d, cy + 7, BLACK);
        }
        c.line(cx - 6, cy, cx + 6, cy, WHITE);
        c.line(cx, cy - 6, cx, cy + 6, WHITE);
        let right = x0 + (11 + label_width) * s < self.layout.map_width as i64;
        let below = y0 < 10 * s;
        let tx = if right {
            cx + 11
        } else {
            cx - 11 - label_width
        };
        let ty = if below { cy + 8 } else { cy - 3 };
        for (dx, dy) in [(-1, 0), (1, 0), (0, -1), (0, 1)] {
            c.text(tx + dx, ty + dy, label, BLACK, 1);
        }
        c.text(tx, ty, label, WHITE, 1);
        for (i, &px) in c.pixels.iter().enumerate() {
            if px == SENTINEL {
                continue;
            }
            let (u, v) = ((i % c.width as usize) as i64, (i / c.width as usize) as i64);
            for (a, b) in (0..s).flat_map(|a| (0..s).map(move |b| (a, b))) {
                let x = x0 + (u - cx) * s + a;
                let y = y0 + (v - cy) * s + b;
                if (0..self.layout.map_width as i64).contains(&x)
                    && (0..self.layout.map_height as i64).contains(&y)
                {
                    self.overlay
                        .entry(y as u32)
                        .or_default()
                        .push((x as u32, px));
                }
            }
        }
    }

    fn apply_overlay(&mut self, y: u32) {
        if let Some(pixels) = self.overlay.get(&y) {
            for &(x, c) in pixels {
                let i = x as usize * 3;
                self.row[i..i + 3].copy_from_slice(&c);
            }
        }
    }

    fn push_panel_row(&mut self, y: u32) {
        let s = self.layout.panel_scale;
        let base = (y / s) as usize * self.panel.width as usize;
        for px in &self.panel.pixels[base..base + self.panel.width as usize] {
            for _ in 0..s {
                self.row.extend_from_slice(px);
            }
        }
    }

    /// Writes the image rows of the next grid row, given the colour of each
    /// of its receivers.
    pub fn write_grid_row(&mut self, out: &mut impl Write, colours: &[Rgb]) -> std::io::Result<()> {
        let zoom = self.layout.zoom;
        for k in 0..zoom {
            self.row.clear();
            for c in colours {
                for _ in 0..zoom {
                    self.row.extend_from_slice(c);
                }
            }
            let y = self.next_grid_row * zoom + k;
            self.apply_overlay(y);
            self.push_panel_row(y);
            out.write_all(&self.row)?;
        }
        self.next_grid_row += 1;
        Ok(())
    }

    /// Writes the rows below the map, where the key panel is taller.
    pub fn finish(&mut self, out: &mut impl Write) -> std::io::Result<()> {
        for y in self.layout.map_height..self.layout.height {
            self.row.clear();
            for _ in 0..self.layout.map_width {
                self.row.extend_from_slice(&BACKGROUND);
            }
            self.push_panel_row(y);
            out.write_all(&self.row)?;
        }
        Ok(())
    }
}
