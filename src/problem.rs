//! The problem's value types: the sphere, the light, what a receiver sees,
//! and the map from world to sphere-local coordinates.
//!
//! Every solver in the crate works on the unit sphere at the origin. The
//! world-to-local map `(X - C) / R` is done here, on the host, in f64, so that
//! a sphere far from the origin costs no accuracy on the GPU. This module
//! depends on nothing but the error type; everything else stands on it.

use glam::{DVec3, DVec4, Vec3};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// What a receiver sees of the sphere.
///
/// ```
/// use alhazen::Status;
/// assert_eq!(Status::try_from(1u32).unwrap(), Status::Shadowed);
/// assert!(Status::try_from(7u32).is_err());
/// assert_eq!(Status::Inside.code(), 2);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[repr(u8)]
pub enum Status {
    /// The receiver sees the light reflected at exactly one point.
    Lit = 0,
    /// The receiver is in the sphere's shadow: no point of the sphere is seen
    /// by both the light and the receiver.
    Shadowed = 1,
    /// The receiver is inside the sphere or on its surface.
    Inside = 2,
}

impl Status {
    /// All statuses, in code order.
    pub const ALL: [Status; 3] = [Status::Lit, Status::Shadowed, Status::Inside];

    /// Decodes the `u32` code written by the kernel and the `u8` of `.npz`
    /// files; `None` for any other value. [`Status::try_from`] is the same
    /// with an error that says which code it was.
    pub fn from_code(code: u32) -> Option<Status> {
        match code {
            0 => Some(Status::Lit),
            1 => Some(Status::Shadowed),
            2 => Some(Status::Inside),
            _ => None,
        }
    }

    /// The status of a receiver that is `inside` the sphere (or on it) or,
    /// when not, `shadowed` from the light: inside takes precedence, as in
    /// the kernel.
    ///
    /// ```
    /// use alhazen::Status;
    /// assert_eq!(Status::of(true, true), Status::Inside);
    /// assert_eq!(Status::of(false, true), Status::Shadowed);
    /// assert_eq!(Status::of(false, false), Status::Lit);
    /// ```
    pub fn of(inside: bool, shadowed: bool) -> Status {
        if inside {
            Status::Inside
        } else if shadowed {
            Status::Shadowed
        } else {
            Status::Lit
        }
    }

    /// The code written by the kernel and to `.npz` files.
    pub fn code(self) -> u8 {
        self as u8
    }

    /// Lower-case name, as used in summaries.
    pub fn name(self) -> &'static str {
        match self {
            Status::Lit => "lit",
            Status::Shadowed => "shadowed",
            Status::Inside => "inside",
        }
    }
}

impl TryFrom<u32> for Status {
    type Error = Error;

    /// The one checked decoding of a status code: every status read back
    /// from the GPU goes through it.
    fn try_from(code: u32) -> Result<Status> {
        Status::from_code(code).ok_or(Error::BadStatus(code))
    }
}

/// Receivers per status.
///
/// ```
/// use alhazen::{Status, StatusCounts};
/// let counts: StatusCounts = [Status::Lit, Status::Lit, Status::Inside].into_iter().collect();
/// assert_eq!((counts.lit, counts.shadowed, counts.inside), (2, 0, 1));
/// assert_eq!(counts.total(), 3);
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct StatusCounts {
    /// Lit receivers.
    pub lit: u64,
    /// Shadowed receivers.
    pub shadowed: u64,
    /// Receivers inside the sphere.
    pub inside: u64,
}

impl StatusCounts {
    /// Counts one receiver.
    pub fn add(&mut self, s: Status) {
        match s {
            Status::Lit => self.lit += 1,
            Status::Shadowed => self.shadowed += 1,
            Status::Inside => self.inside += 1,
        }
    }

    /// Counts receivers by their status codes (as the kernel and the
    /// `.npz` write them); a code that is no [`Status`] is not counted.
    ///
    /// ```
    /// let mut counts = alhazen::StatusCounts::default();
    /// counts.add_codes(&[0, 0, 2]);
    /// assert_eq!((counts.lit, counts.inside), (2, 1));
    /// ```
    pub fn add_codes(&mut self, codes: &[u8]) {
        for s in codes.iter().filter_map(|&c| Status::from_code(c.into())) {
            self.add(s);
        }
    }

    /// All receivers counted.
    pub fn total(&self) -> u64 {
        self.lit + self.shadowed + self.inside
    }
}

impl FromIterator<Status> for StatusCounts {
    fn from_iter<I: IntoIterator<Item = Status>>(statuses: I) -> StatusCounts {
        let mut counts = StatusCounts::default();
        statuses.into_iter().for_each(|s| counts.add(s));
        counts
    }
}

/// A point for a message: each coordinate in shortest round-trip form
/// (at most 17 significant digits), in exponent notation when that is
/// shorter, so that 1e-200 prints as `1e-200`, not as 200 digits.
pub(crate) fn short(p: DVec3) -> String {
    format!(
        "({}, {}, {})",
        short_f64(p.x),
        short_f64(p.y),
        short_f64(p.z)
    )
}

pub(crate) use crate::error::short_f64;

/// A sphere in world coordinates.
///
/// ```
/// use alhazen::Sphere;
/// use glam::DVec3;
/// let sphere = Sphere::new(DVec3::new(10.0, 0.0, 0.0), 2.0).unwrap();
/// assert_eq!(sphere.to_local(DVec3::new(14.0, 0.0, 4.0)), DVec3::new(2.0, 0.0, 2.0));
/// assert!(Sphere::new(DVec3::ZERO, 0.0).is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sphere {
    /// Centre C.
    pub centre: DVec3,
    /// Radius R > 0.
    pub radius: f64,
}

impl Default for Sphere {
    fn default() -> Self {
        Sphere::UNIT
    }
}

impl Sphere {
    /// The unit sphere at the origin.
    pub const UNIT: Sphere = Sphere {
        centre: DVec3::ZERO,
        radius: 1.0,
    };

    /// A validated sphere: finite centre, finite radius > 0.
    pub fn new(centre: DVec3, radius: f64) -> Result<Sphere> {
        let sphere = Sphere { centre, radius };
        sphere.validate()?;
        Ok(sphere)
    }

    /// Checks that the centre is finite and the radius is finite and > 0.
    pub fn validate(&self) -> Result<()> {
        if !self.centre.is_finite() {
            return Err(Error::InvalidInput(format!(
                "sphere centre {} is not finite",
                short(self.centre)
            )));
        }
        if !(self.radius.is_finite() && self.radius > 0.0) {
            return Err(Error::InvalidInput(format!(
                "sphere radius {} must be finite and > 0",
                short_f64(self.radius)
            )));
        }
        Ok(())
    }

    /// Sphere-local coordinates `(p - C) / R` of a world point, in f64.
    pub fn to_local(&self, p: DVec3) -> DVec3 {
        (p - self.centre) / self.radius
    }

    /// World point `C + R n` of a sphere-local point.
    pub fn to_world(&self, n: DVec3) -> DVec3 {
        self.centre + self.radius * n
    }

    /// The typed form of [`Sphere::to_local`]: what the kernel's receivers
    /// take ([`crate::gpu::pack_receivers`]).
    ///
    /// ```
    /// use alhazen::{Sphere, WorldPoint};
    /// use glam::DVec3;
    /// let sphere = Sphere::new(DVec3::new(10.0, 0.0, 0.0), 2.0).unwrap();
    /// let local = sphere.local(WorldPoint(DVec3::new(14.0, 0.0, 4.0)));
    /// assert_eq!(local.get(), DVec3::new(2.0, 0.0, 2.0));
    /// assert_eq!(sphere.world(local), WorldPoint(DVec3::new(14.0, 0.0, 4.0)));
    /// ```
    pub fn local(&self, p: WorldPoint) -> LocalPoint {
        LocalPoint(self.to_local(p.0))
    }

    /// The typed form of [`Sphere::to_world`].
    pub fn world(&self, p: LocalPoint) -> WorldPoint {
        WorldPoint(self.to_world(p.0))
    }
}

/// A point in world coordinates. The sphere-local form that the kernel
/// takes is a different type, [`LocalPoint`], made by [`Sphere::local`], so
/// that passing world coordinates where local ones are needed does not
/// compile:
///
/// ```compile_fail
/// use alhazen::gpu::pack_receivers;
/// use alhazen::WorldPoint;
/// use glam::DVec3;
/// pack_receivers(&[WorldPoint(DVec3::new(14.0, 0.0, 4.0))], alhazen::Precision::F32); // error: expected LocalPoint
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct WorldPoint(pub DVec3);

/// A point in sphere-local coordinates `(X − C) / R`: the sphere is the unit
/// sphere at the origin. Made from a world point by [`Sphere::local`] (in
/// f64), or from coordinates already local by [`LocalPoint::from_local`].
///
/// ```
/// use alhazen::LocalPoint;
/// use glam::DVec3;
/// let p = LocalPoint::from_local(DVec3::new(0.0, 0.0, 3.0));
/// assert_eq!(p.get().z, 3.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LocalPoint(DVec3);

impl LocalPoint {
    /// Coordinates that are already sphere-local (for the unit sphere at the
    /// origin world and local coordinates agree; for any other sphere use
    /// [`Sphere::local`]).
    pub fn from_local(local: DVec3) -> LocalPoint {
        LocalPoint(local)
    }

    /// The sphere-local coordinates.
    pub fn get(self) -> DVec3 {
        self.0
    }
}

/// |v| without the overflow (or underflow) of squaring its components:
/// 1e300 for (1e300, 0, 0), where `length` gives infinity.
pub(crate) fn length_without_overflow(v: DVec3) -> f64 {
    let m = v.abs().max_element();
    if m == 0.0 || !m.is_finite() {
        return m;
    }
    m * (v / m).length()
}

/// The farthest a sphere-local point may be from the centre, in radii, to be
/// sent to the f32 kernel: far inside f32's range, so that a grid generated
/// in the shader from such points cannot overflow either.
pub(crate) const MAX_F32_LOCAL_RADII: f64 = 1e30;

/// A sphere-local point that the f32 kernel cannot take (see [`local_f32`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BeyondF32 {
    /// Its distance from the centre, in radii.
    pub radii: f64,
}

impl std::fmt::Display for BeyondF32 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "is {:.3e} radii from the sphere, beyond f32 range (at most {MAX_F32_LOCAL_RADII:e})",
            self.radii
        )
    }
}

/// The one range check of sphere-local receivers for the f32 kernel: the
/// point rounded to f32, or how far out it is.
pub(crate) fn local_f32(local: DVec3) -> std::result::Result<Vec3, BeyondF32> {
    // |v| ≤ √3 max|vᵢ| < 2 max|vᵢ|: within the range without the length.
    if local.is_finite() && local.abs().max_element() <= MAX_F32_LOCAL_RADII / 2.0 {
        return Ok(local.as_vec3());
    }
    let radii = length_without_overflow(local);
    let rounded = local.as_vec3();
    if rounded.is_finite() && radii <= MAX_F32_LOCAL_RADII {
        Ok(rounded)
    } else {
        Err(BeyondF32 { radii })
    }
}

/// The farthest a sphere-local receiver is sent to the f64 kernel as it is,
/// in radii: the kernel does not rescale (WGSL has no bit casts of f64), and
/// the squares of a receiver this far stay well within f64's range.
pub(crate) const MAX_F64_LOCAL_RADII: f64 = 1e150;

/// A finite sphere-local receiver as the f64 kernel takes it: as it is up
/// to [`MAX_F64_LOCAL_RADII`], else moved along its direction to that
/// distance. There its reflection differs from the one at its true distance
/// by about 1e-150 rad (the terms in 1/|S|), far below f64's rounding, so
/// the f64 kernel takes receivers at any finite distance, as the CPU does.
pub(crate) fn local_f64(local: DVec3) -> DVec3 {
    let radii = length_without_overflow(local);
    if radii <= MAX_F64_LOCAL_RADII {
        local
    } else {
        local * (MAX_F64_LOCAL_RADII / radii)
    }
}

/// A light in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Light {
    /// A point light at this position.
    Point(DVec3),
    /// A light at infinity in this direction (from the scene towards the light).
    Directional(DVec3),
}

/// A light in sphere-local homogeneous form: `w = 1` for a point light at
/// `xyz`, `w = 0` for a directional light towards unit `xyz`. This is the form
/// that the WGSL `reflection_point` takes.
///
/// ```
/// use alhazen::LocalLight;
/// use glam::DVec4;
/// let sun = LocalLight(DVec4::new(0.0, 0.6, 0.8, 0.0));
/// assert!(sun.is_directional());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalLight(pub DVec4);

impl LocalLight {
    /// True for a light at infinity.
    pub fn is_directional(&self) -> bool {
        self.0.w == 0.0
    }

    /// Position (point light) or unit direction (directional light).
    pub fn xyz(&self) -> DVec3 {
        self.0.truncate()
    }

    /// The same light rounded to f32, as the GPU kernel receives it.
    pub fn to_f32(&self) -> [f32; 4] {
        self.0.as_vec4().to_array()
    }

    /// The f32-rounded light widened back to f64: the exact input the kernel sees.
    pub fn rounded_to_f32(&self) -> LocalLight {
        LocalLight(self.0.as_vec4().as_dvec4())
    }
}

/// A validated sphere and light: the fixed part of a reflection problem.
///
/// ```
/// use alhazen::{Light, Setup, Sphere};
/// use glam::DVec3;
/// let setup = Setup::new(Sphere::UNIT, Light::Point(DVec3::new(0.0, 0.0, 3.0))).unwrap();
/// assert_eq!(setup.local_light().unwrap().xyz(), DVec3::new(0.0, 0.0, 3.0));
/// assert!(Setup::new(Sphere::UNIT, Light::Point(DVec3::new(0.0, 0.0, 0.5))).is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setup {
    /// The sphere.
    pub sphere: Sphere,
    /// The light.
    pub light: Light,
}

impl Setup {
    /// Validates a sphere and light: finite values, R > 0, a point light
    /// strictly outside the sphere, a non-zero direction.
    pub fn new(sphere: Sphere, light: Light) -> Result<Setup> {
        sphere.validate()?;
        let setup = Setup { sphere, light };
        setup.local_light()?;
        Ok(setup)
    }

    /// The light in sphere-local homogeneous form, computed in f64.
    pub fn local_light(&self) -> Result<LocalLight> {
        match self.light {
            Light::Point(p) => {
                if !p.is_finite() {
                    return Err(Error::InvalidInput(format!(
                        "light position {} is not finite",
                        short(p)
                    )));
                }
                let local = self.sphere.to_local(p);
                let distance = length_without_overflow(local);
                if distance.is_nan() || distance <= 1.0 {
                    return Err(Error::LightInsideSphere { distance });
                }
                if !local.as_vec3().is_finite() {
                    return Err(Error::InvalidInput(format!(
                        "light position {} is too far from the sphere for f32 \
                         ({distance:e} radii); use a directional light",
                        short(p)
                    )));
                }
                Ok(LocalLight(local.extend(1.0)))
            }
            Light::Directional(d) => {
                if !d.is_finite() {
                    return Err(Error::InvalidInput(format!(
                        "light direction {} is not finite",
                        short(d)
                    )));
                }
                // Scaled by its largest component first, so that the
                // length neither under- nor overflows: (1e-200, 0, 1e-200),
                // (5e-324, 0, 0) and (1e200, 1e200, 0) are valid directions.
                let largest = d.abs().max_element();
                if largest == 0.0 {
                    return Err(Error::InvalidInput(
                        "light direction (0, 0, 0) is zero".into(),
                    ));
                }
                Ok(LocalLight((d / largest).normalize().extend(0.0)))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_prints_exponents_when_shorter() {
        use glam::DVec3;
        assert_eq!(short(DVec3::new(1e-200, 0.5, -3.0)), "(1e-200, 0.5, -3)");
    }

    #[test]
    fn length_does_not_overflow() {
        use glam::DVec3;
        assert_eq!(length_without_overflow(DVec3::new(1e300, 0.0, 0.0)), 1e300);
        assert_eq!(
            length_without_overflow(DVec3::new(3e-200, 4e-200, 0.0)),
            5e-200
        );
        assert_eq!(length_without_overflow(DVec3::ZERO), 0.0);
    }

    #[test]
    fn local_f32_refuses_what_f32_cannot_hold() {
        use glam::DVec3;
        assert!(local_f32(DVec3::new(2.0, 0.0, 2.0)).is_ok());
        assert!(local_f32(DVec3::new(1e31, 0.0, 0.0)).is_err());
        // The range is on the length, not on each coordinate.
        assert!(local_f32(DVec3::splat(5.7e29)).is_ok());
        assert!(local_f32(DVec3::splat(5.8e29)).is_err());
        assert!(local_f32(DVec3::new(-1e30, 0.0, 0.0)).is_ok());
        assert!(local_f32(DVec3::new(f64::NAN, 0.0, 0.0)).is_err());
    }

    #[test]
    fn local_f64_keeps_receivers_within_its_range_and_moves_the_others_along_their_direction() {
        use glam::DVec3;
        let near = DVec3::new(3e149, -4e149, 0.0);
        assert_eq!(local_f64(near), near);
        let far = DVec3::new(3e300, -4e300, 0.0);
        let moved = local_f64(far);
        assert!((moved.length() - MAX_F64_LOCAL_RADII).abs() < 1e136);
        assert!((moved.normalize() - far / 5e300).length() < 1e-15);
    }
}
