//! [`Camera`]: the pinhole of a photo, its rays and projections, and its
//! orientation in the environment map's frame.

use glam::{DMat3, DVec2, DVec3};

use crate::error::{Error, Result};

/// A pinhole camera at the origin looking along −z, x to the right and y
/// up, with a photo of `width × height` pixels.
///
/// Pixel (column i, row j) has its centre at image coordinates (u, v) =
/// (i + 0.5, j + 0.5), u to the right and v down; the principal point is
/// (W/2, H/2) and `focal` the focal length in pixels. The ray through
/// (u, v) has the direction (u − W/2, H/2 − v, −f), normalised.
///
/// `rotation` turns directions of the camera's frame into the map's frame
/// (the camera's orientation in the world of the environment map); the
/// identity puts the map's centre straight ahead.
///
/// ```
/// use alhazen::probe::Camera;
/// use alhazen::glam::DVec3;
/// let camera = Camera::from_fov(2000, 1000, 90.0)?;
/// assert!((camera.focal - 1000.0).abs() < 1e-9);
/// assert!((camera.ray(1000.0, 500.0) - DVec3::NEG_Z).length() < 1e-15);
/// let p = camera.project(DVec3::new(1.0, 1.0, -2.0)).unwrap();
/// assert!((p - alhazen::glam::DVec2::new(1500.0, 0.0)).length() < 1e-9);
/// # Ok::<(), alhazen::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Photo columns.
    pub width: u32,
    /// Photo rows.
    pub height: u32,
    /// Focal length in pixels.
    pub focal: f64,
    /// Camera frame to map frame.
    pub rotation: DMat3,
}

impl Camera {
    /// A camera of focal length `focal` pixels; fails unless `focal` is
    /// finite and > 0 and both sides are at least 1 pixel.
    pub fn new(width: u32, height: u32, focal: f64) -> Result<Camera> {
        if width == 0 || height == 0 {
            return Err(Error::InvalidInput(format!(
                "a photo of {width} x {height} pixels is empty"
            )));
        }
        if !(focal.is_finite() && focal > 0.0) {
            return Err(Error::InvalidInput(format!(
                "focal length {focal} px: must be finite and > 0"
            )));
        }
        Ok(Camera {
            width,
            height,
            focal,
            rotation: DMat3::IDENTITY,
        })
    }

    /// A camera whose horizontal field of view is `fov_deg` degrees:
    /// f = (W/2) / tan(fov/2). Fails unless 0 < fov < 180.
    pub fn from_fov(width: u32, height: u32, fov_deg: f64) -> Result<Camera> {
        if !(fov_deg.is_finite() && fov_deg > 0.0 && fov_deg < 180.0) {
            return Err(Error::InvalidInput(format!(
                "field of view {fov_deg}°: must be > 0 and < 180"
            )));
        }
        Camera::new(
            width,
            height,
            f64::from(width) / 2.0 / (fov_deg.to_radians() / 2.0).tan(),
        )
    }

    /// The same camera turned by `rotation` (camera frame to map frame).
    pub fn with_rotation(mut self, rotation: DMat3) -> Camera {
        self.rotation = rotation;
        self
    }

    /// The principal point (W/2, H/2).
    pub fn principal_point(&self) -> DVec2 {
        DVec2::new(f64::from(self.width), f64::from(self.height)) / 2.0
    }

    /// The unit direction of the ray through image point (`u`, `v`), in
    /// the camera's frame.
    pub fn ray(&self, u: f64, v: f64) -> DVec3 {
        let c = self.principal_point();
        DVec3::new(u - c.x, c.y - v, -self.focal).normalize()
    }

    /// The image point (u, v) of the camera-frame point `p`, or `None`
    /// when `p` is not in front of the camera (z ≥ 0).
    pub fn project(&self, p: DVec3) -> Option<DVec2> {
        if p.z >= 0.0 {
            return None;
        }
        let c = self.principal_point();
        let k = self.focal / -p.z;
        Some(DVec2::new(c.x + k * p.x, c.y - k * p.y))
    }

    /// True when (`u`, `v`) lies on the photo: 0 ≤ u ≤ W and 0 ≤ v ≤ H.
    pub fn contains(&self, p: DVec2) -> bool {
        (0.0..=f64::from(self.width)).contains(&p.x)
            && (0.0..=f64::from(self.height)).contains(&p.y)
    }
}

/// The orientation of a camera in the map's frame from yaw, pitch and roll
/// in degrees: R = R_y(yaw) R_x(pitch) R_z(roll), right-handed, y up. A
/// positive yaw turns the camera to the left (its −z towards −x), a
/// positive pitch up, a positive roll counter-clockwise as seen from
/// behind the camera.
///
/// ```
/// use alhazen::probe::rotation_from_angles;
/// use alhazen::glam::DVec3;
/// let r = rotation_from_angles(90.0, 0.0, 0.0)?;
/// assert!((r * DVec3::NEG_Z - DVec3::NEG_X).length() < 1e-15);
/// # Ok::<(), alhazen::Error>(())
/// ```
pub fn rotation_from_angles(yaw_deg: f64, pitch_deg: f64, roll_deg: f64) -> Result<DMat3> {
    for (name, v) in [("yaw", yaw_deg), ("pitch", pitch_deg), ("roll", roll_deg)] {
        if !v.is_finite() {
            return Err(Error::InvalidInput(format!("{name} {v}: must be finite")));
        }
    }
    Ok(DMat3::from_rotation_y(yaw_deg.to_radians())
        * DMat3::from_rotation_x(pitch_deg.to_radians())
        * DMat3::from_rotation_z(roll_deg.to_radians()))
}

/// The orientation of a camera in the map's frame from the map's up
/// direction seen in the camera's frame (e.g. from a level): the map's
/// y axis is `up`, and its centre the camera's view direction (−z) made
/// perpendicular to `up`. Fails for a zero or non-finite `up`, or one
/// along the view direction.
///
/// ```
/// use alhazen::probe::rotation_from_up;
/// use alhazen::glam::DVec3;
/// // A camera pitched down by 30° sees the map's up tilted towards it.
/// let up = DVec3::new(0.0, 30f64.to_radians().cos(), 30f64.to_radians().sin());
/// let r = rotation_from_up(up)?;
/// assert!((r * up - DVec3::Y).length() < 1e-15);
/// # Ok::<(), alhazen::Error>(())
/// ```
pub fn rotation_from_up(up: DVec3) -> Result<DMat3> {
    if !up.is_finite() || up.length() == 0.0 {
        return Err(Error::InvalidInput(format!(
            "up {up}: must be finite and non-zero"
        )));
    }
    let y = up.normalize();
    let ahead = DVec3::NEG_Z - DVec3::NEG_Z.dot(y) * y;
    if ahead.length() < 1e-9 {
        return Err(Error::InvalidInput(format!(
            "up {up} is along the view direction, which leaves the map's centre undefined"
        )));
    }
    // The map's axes in the camera's frame: x right, y up, z backwards.
    let z = -ahead.normalize();
    let x = y.cross(z);
    // Columns are the map's axes in camera coordinates (map to camera);
    // its transpose is camera to map.
    Ok(DMat3::from_cols(x, y, z).transpose())
}
