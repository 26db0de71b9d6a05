//! Scene description and validation: the sphere, the light, and the mapping
//! from world coordinates to sphere-local coordinates.
//!
//! Every solver in the crate works on the unit sphere at the origin. The
//! world-to-local map `(X - C) / R` is done here, on the host, in f64, so that
//! a sphere far from the origin costs no accuracy on the GPU.

use glam::{DVec3, DVec4};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// What a receiver sees of the sphere.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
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

    /// Decodes the `u8`/`u32` code written by the kernel and to `.npz` files.
    pub fn from_code(code: u32) -> Option<Status> {
        match code {
            0 => Some(Status::Lit),
            1 => Some(Status::Shadowed),
            2 => Some(Status::Inside),
            _ => None,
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

/// A sphere in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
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
                self.centre
            )));
        }
        if !(self.radius.is_finite() && self.radius > 0.0) {
            return Err(Error::InvalidInput(format!(
                "sphere radius {} must be finite and > 0",
                self.radius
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
        let v = self.0.as_vec4();
        [v.x, v.y, v.z, v.w]
    }

    /// The f32-rounded light widened back to f64: the exact input the kernel sees.
    pub fn rounded_to_f32(&self) -> LocalLight {
        LocalLight(self.0.as_vec4().as_dvec4())
    }
}

/// A validated sphere and light: the fixed part of a reflection problem.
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
                        "light position {p} is not finite"
                    )));
                }
                let local = self.sphere.to_local(p);
                let distance = local.length();
                if distance.is_nan() || distance <= 1.0 {
                    return Err(Error::LightInsideSphere { distance });
                }
                if !local.as_vec3().is_finite() {
                    return Err(Error::InvalidInput(format!(
                        "light position {p} is too far from the sphere for f32 \
                         ({distance:e} radii); use a directional light"
                    )));
                }
                Ok(LocalLight(local.extend(1.0)))
            }
            Light::Directional(d) => {
                if !d.is_finite() {
                    return Err(Error::InvalidInput(format!(
                        "light direction {d} is not finite"
                    )));
                }
                let len = d.length();
                if len == 0.0 || !len.is_finite() {
                    return Err(Error::InvalidInput(format!(
                        "light direction {d} has zero or non-finite length"
                    )));
                }
                Ok(LocalLight((d / len).extend(0.0)))
            }
        }
    }
}
