//! The colour of every receiver in every map: what each [`Painter`] shows,
//! its colours and its colour-bar [`Scale`].

use glam::DVec3;

use crate::math::reference::Reflection;
use crate::problem::Status;
use crate::render::canvas::Rgb;
use crate::render::key::{Key, Legend};
use crate::render::scale::{BACKGROUND, Colormap, Scale, gradient_colour};
use crate::solve::BandResults;

/// Results of one band for one light: the backend's, and for the error map
/// the CPU reference at the same receivers with the angle between the two.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LightResults {
    /// The backend's results.
    pub band: BandResults,
    /// The CPU reference at the same receivers (error map only).
    pub reference: Vec<Reflection>,
    /// Angle between the normal and the reference's, NaN unless both lit
    /// ([`crate::math::compare::pair_error`]).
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

/// The angular errors that the error map's colour bar spans, in radians:
/// fixed, so that error maps of different scenes compare.
pub const ERROR_RANGE: (f64, f64) = (1e-9, 1e-3);

/// Normal map colour: N·0.5 + 0.5 as RGB.
pub fn normal_colour(n: DVec3) -> Rgb {
    if !n.is_finite() {
        return NO_REFLECTION;
    }
    // Rounds half up (the same as `round` here, where x * 0.5 + 0.5 ≥ 0 for
    // a unit normal) without the libm call that `round` is on baseline x86-64.
    let c = |x: f64| ((x * 0.5 + 0.5) * 255.0 + 0.5).clamp(0.0, 255.0) as u8;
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

/// What the path-length map shows; for a light at infinity the first leg
/// starts at the wavefront that touches the sphere (`Output::PathLength`).
const PATH_LENGTH_LINES: [&str; 4] = [
    "|L - P| + |P - S|",
    "light at infinity: from",
    "the wavefront touching",
    "the sphere",
];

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
        let lit = |r: &BandResults| r.status[i] == Status::Lit;
        match *self {
            Painter::Normal(l) => normal_colour(results[l].band.normal[i]),
            Painter::Mask(l) => mask_colour(results[l].band.status[i]),
            Painter::PathLength(l, scale) => {
                let r = &results[l].band;
                if lit(r) && r.path_length[i].is_finite() {
                    gradient_colour(Colormap::Viridis, scale.position(r.path_length[i]))
                } else {
                    NO_LIGHT
                }
            }
            Painter::Incidence(l) => {
                let r = &results[l].band;
                if lit(r) && r.cos_incidence[i].is_finite() {
                    let degrees = r.cos_incidence[i].clamp(-1.0, 1.0).acos().to_degrees();
                    gradient_colour(Colormap::Cividis, degrees / 90.0)
                } else {
                    NO_LIGHT
                }
            }
            Painter::Irradiance(l, scale) => {
                irradiance_colour(results[l].band.irradiance[i], scale)
            }
            Painter::TotalIrradiance(scale) => {
                irradiance_colour(results.iter().map(|r| r.band.irradiance[i]).sum(), scale)
            }
            Painter::Error(l) => {
                let r = &results[l];
                let reference = r.reference[i].status;
                if r.band.status[i] != reference {
                    STATUS_DIFFERS
                } else if reference != Status::Lit {
                    NOT_COMPARED
                } else {
                    let (lo, hi) = ERROR_RANGE;
                    // An exact match (error 0) takes the bottom colour.
                    let t = Scale::Log { lo, hi }.position(r.error[i].max(lo));
                    gradient_colour(Colormap::Viridis, t)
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
                lines.extend(PATH_LENGTH_LINES.map(String::from));
                Legend::Bar {
                    gradient: Colormap::Viridis,
                    scale,
                    label: "length, linear".into(),
                    extras: vec![(NO_LIGHT, "no reflection".into())],
                }
            }
            Painter::Incidence(_) => Legend::Bar {
                gradient: Colormap::Cividis,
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
                    gradient: Colormap::Inferno,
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
                    gradient: Colormap::Viridis,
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
        gradient_colour(Colormap::Inferno, scale.position(e))
    } else {
        NO_LIGHT
    }
}
