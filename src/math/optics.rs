//! Geometrical optics of the reflected beam, on the CPU in f64: the world
//! reflection point, the path length, the angle of incidence and the
//! irradiance at the receiver. This is the twin of the `needs_world` block
//! of `shaders/kernel.wgsl` (keep the two in sync); the CPU backend of
//! `alhazen render` and the tests use it.
//!
//! # Irradiance
//!
//! A point source of intensity I at distance d₁ from the reflection point P
//! sends a beam whose wavefront at P has both principal radii d₁. A convex
//! mirror of radius R hit at incidence θ spreads it further: by Coddington's
//! equations the reflected wavefront has radii ρₜ (in the plane of
//! incidence) and ρₛ (across it) with
//!
//! ```text
//! 1/ρₜ = 1/d₁ + 2/(R cos θ),    1/ρₛ = 1/d₁ + 2 cos θ / R,
//! ```
//!
//! so the irradiance at S, a distance d₂ from P along the reflected ray and
//! measured normal to it, is
//!
//! ```text
//! E = I/d₁² · ρₜ ρₛ / ((ρₜ + d₂)(ρₛ + d₂)) = E₀ / ((1 + d₂/ρₜ)(1 + d₂/ρₛ)).
//! ```
//!
//! A flat mirror (R → ∞) gives I/(d₁ + d₂)². A directional light is the limit
//! d₁ → ∞ with E₀ the irradiance of the incoming beam. The ratios d₂/ρ do not
//! depend on the unit of length, so they are formed in sphere-local units
//! (R = 1) and only E₀ = I/(R d₁)² needs the world radius. The mirror is
//! taken as perfect (reflectance 1).
//!
//! At exact grazing (cos θ = 0) the tangential radius ρₜ is 0 and the beam
//! is spread over an infinite angle: the irradiance is defined as 0 there,
//! and is computed without dividing by cos θ (see [`spreading`]), so it is
//! ≥ 0 for every lit receiver, on the CPU and in the kernel alike.

use glam::DVec3;

use crate::math::reference::Reflection;
use crate::problem::{LocalLight, Sphere, Status};

/// The world-space quantities of one lit receiver; NaN (irradiance 0) when
/// it is not lit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Optics {
    /// World reflection point C + R·N.
    pub point: DVec3,
    /// World path length |L − P| + |P − S|. For a directional light the
    /// first leg is measured from the wavefront that touches the sphere (the
    /// plane normal to the beam through C + R·u, u towards the light) to P:
    /// R(1 − cos θ) + |P − S|, ≥ 0, as in the kernel. Differences between
    /// receivers are the true differences of optical path.
    pub path_length: f64,
    /// cos θ, θ the angle of incidence, clamped to [0, 1] (0 at grazing).
    pub cos_incidence: f64,
    /// Irradiance at S normal to the reflected ray.
    pub irradiance: f64,
}

impl Optics {
    /// The values of a receiver that sees no reflection.
    pub const NONE: Optics = Optics {
        point: DVec3::NAN,
        path_length: f64::NAN,
        cos_incidence: f64::NAN,
        irradiance: 0.0,
    };
}

/// The irradiance factor 1 / ((1 + d₂/ρₜ)(1 + d₂/ρₛ)) in sphere-local units:
/// `inv_d1` = 1/d₁ (0 for a directional light), `d2`, and cos θ.
///
/// The tangential factor is multiplied through by cos θ, so that nothing
/// divides by it: cos θ / ((cos θ (1 + d₂/d₁) + 2 d₂)(1 + d₂ (1/d₁ + 2 cos θ))).
/// For `d2` > 0 (every lit receiver) and cos θ ≥ 0 it is ≥ 0, and exactly 0
/// at grazing (cos θ = 0, where the reflected beam is spread over an
/// infinite angle), as in the kernel.
///
/// ```
/// use alhazen::math::optics::spreading;
/// assert_eq!(spreading(0.25, 3.0, 0.0), 0.0);
/// assert!((spreading(0.0, 1e-9, 0.5) - 1.0).abs() < 1e-8);
/// ```
pub fn spreading(inv_d1: f64, d2: f64, cos_incidence: f64) -> f64 {
    let tangential = cos_incidence * (1.0 + d2 * inv_d1) + 2.0 * d2;
    let sagittal = 1.0 + d2 * (inv_d1 + 2.0 * cos_incidence);
    cos_incidence / tangential / sagittal
}

/// The optics of a receiver at sphere-local `s` with its reflection, for a
/// light of `intensity` (see `SceneLight::intensity` in a scene).
///
/// cos θ is clamped to [0, 1] (exactly 0 at grazing), and for a directional
/// light the path starts at the wavefront that touches the sphere (see
/// [`Optics::path_length`]), as in the kernel.
///
/// ```
/// use alhazen::math::optics::optics;
/// use alhazen::{LocalLight, math::reference, Sphere};
/// use glam::{DVec3, DVec4};
/// let sun = LocalLight(DVec4::new(0.0, 0.0, 1.0, 0.0));
/// let s = DVec3::new(0.0, 0.0, 3.0);
/// let o = optics(s, &sun, &reference::reflection_point(s, &sun), &Sphere::UNIT, 1.0);
/// // Straight back up the beam: no first leg, 2 radii to the receiver.
/// assert!((o.path_length - 2.0).abs() < 1e-15 && o.cos_incidence == 1.0);
/// ```
pub fn optics(
    s: DVec3,
    light: &LocalLight,
    reflection: &Reflection,
    sphere: &Sphere,
    intensity: f64,
) -> Optics {
    if reflection.status != Status::Lit {
        return Optics::NONE;
    }
    let n = reflection.normal;
    let d2 = (s - n).length();
    let (d1, cos_raw, inv_d1, e0) = if light.is_directional() {
        let cos_raw = n.dot(light.xyz().normalize());
        (1.0 - cos_raw.clamp(0.0, 1.0), cos_raw, 0.0, intensity)
    } else {
        let to_light = light.xyz() - n;
        let d1 = to_light.length();
        let e0 = intensity / (sphere.radius * d1).powi(2);
        (d1, n.dot(to_light) / d1, 1.0 / d1, e0)
    };
    let cos_incidence = cos_raw.clamp(0.0, 1.0);
    Optics {
        point: sphere.to_world(n),
        path_length: sphere.radius * (d1 + d2),
        cos_incidence,
        irradiance: e0 * spreading(inv_d1, d2, cos_incidence),
    }
}
