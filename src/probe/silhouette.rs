//! The ball in a photo: its silhouette ([`Silhouette`], a circle or an
//! ellipse in pixels) and what it says about the sphere ([`BallView`]: the
//! direction of its centre and its angular radius α), both ways.
//!
//! The cone of rays tangent to a sphere is circular, of half-angle α
//! around the direction of the centre, at angle β from the optical axis.
//! It meets the image plane in an ellipse whose major axis is radial (it
//! points at the principal point) and ends where the two extreme rays of
//! the cone, at β − α and β + α, cross the plane: at f tan(β − α) and
//! f tan(β + α) from the principal point. Its minor semi-axis is
//! f sin α / √(cos²α − sin²β). So the two ends of the radial axis give the
//! sphere exactly: the centre's direction bisects their rays, and α is
//! half the angle between them. A circle is read the same way, with its
//! radius along the radial line; on the optical axis that is
//! tan α = r / f.

use glam::{DVec2, DVec3};

use crate::error::{Error, Result};
use crate::probe::camera::Camera;
use crate::problem::Sphere;

/// The outline of the ball in a photo, in image coordinates (pixels; u to
/// the right, v down, see [`Camera`]).
///
/// ```
/// use alhazen::probe::{Camera, Silhouette};
/// let camera = Camera::new(2000, 2000, 3873.0)?;
/// let ball = Silhouette::Circle { centre: [1000.0, 1000.0], radius: 1000.0 };
/// let view = ball.view(&camera)?;
/// // On the optical axis, tan α = r / f.
/// assert!((view.angular_radius.tan() - 1000.0 / 3873.0).abs() < 1e-12);
/// assert!((view.distance() - 4.0).abs() < 1e-3);
/// # Ok::<(), alhazen::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Silhouette {
    /// A circle: exact on the optical axis, an approximation off it.
    Circle {
        /// Centre (u, v).
        centre: [f64; 2],
        /// Radius in pixels.
        radius: f64,
    },
    /// An ellipse: exact anywhere in the photo.
    Ellipse {
        /// Centre (u, v).
        centre: [f64; 2],
        /// The semi-axis along `angle_deg`, then the one across it, in pixels.
        semi_axes: [f64; 2],
        /// Direction of the first semi-axis in degrees from the +u axis
        /// towards +v (clockwise on the screen, as image tools measure it).
        angle_deg: f64,
    },
}

/// The sphere as the camera sees it: the unit direction of its centre in
/// the camera's frame, and its angular radius α (sin α = R / d). Only
/// directions matter, so the radius R does not.
///
/// ```
/// use alhazen::probe::{BallView, Camera, Silhouette};
/// let view = BallView::on_axis(10.0)?;
/// assert!((view.angular_radius.to_degrees() - 5.739).abs() < 1e-3);
/// // Its silhouette in a photo, and back.
/// let camera = Camera::new(1000, 1000, 2000.0)?;
/// let back = view.silhouette(&camera)?.view(&camera)?;
/// assert!((back.angular_radius - view.angular_radius).abs() < 1e-12);
/// # Ok::<(), alhazen::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BallView {
    /// Unit direction from the camera to the sphere's centre.
    pub direction: DVec3,
    /// Angular radius α in radians, 0 < α < π/2.
    pub angular_radius: f64,
}

impl BallView {
    /// A ball on the optical axis at `distance` radii from the camera
    /// (> 1, finite).
    pub fn on_axis(distance: f64) -> Result<BallView> {
        if !(distance.is_finite() && distance > 1.0) {
            return Err(Error::InvalidInput(format!(
                "distance {distance} radii: must be finite and > 1 (the camera outside the ball)"
            )));
        }
        Ok(BallView {
            direction: DVec3::NEG_Z,
            angular_radius: (1.0 / distance).asin(),
        })
    }

    /// The distance of the centre in radii, 1 / sin α.
    pub fn distance(&self) -> f64 {
        1.0 / self.angular_radius.sin()
    }

    /// The sphere of radius 1 at its place in the camera's frame.
    pub fn sphere(&self) -> Result<Sphere> {
        Sphere::new(self.direction * self.distance(), 1.0)
    }

    /// The angle β between the centre's direction and the optical axis.
    fn off_axis(&self) -> f64 {
        self.direction.angle_between(DVec3::NEG_Z)
    }

    /// The exact silhouette in `camera`'s photo: an ellipse (a circle on
    /// the optical axis). Fails when the sphere is not wholly in front of
    /// the camera (β + α ≥ 90°), where the outline is no ellipse.
    pub fn silhouette(&self, camera: &Camera) -> Result<Silhouette> {
        let (alpha, beta) = (self.angular_radius, self.off_axis());
        if self.direction.z >= 0.0 || beta + alpha >= std::f64::consts::FRAC_PI_2 {
            return Err(Error::InvalidInput(format!(
                "the ball ({:.2}° off the axis, {:.2}° in radius) is not wholly in front of the camera",
                beta.to_degrees(),
                alpha.to_degrees()
            )));
        }
        let f = camera.focal;
        let pp = camera.principal_point();
        let (near, far) = (f * (beta - alpha).tan(), f * (beta + alpha).tan());
        let b = f * alpha.sin() / (alpha.cos().powi(2) - beta.sin().powi(2)).sqrt();
        let radial = DVec2::new(self.direction.x, -self.direction.y);
        if radial.length() == 0.0 {
            return Ok(Silhouette::Circle {
                centre: pp.to_array(),
                radius: far,
            });
        }
        let e = radial.normalize();
        let centre = pp + e * ((near + far) / 2.0);
        Ok(Silhouette::Ellipse {
            centre: centre.to_array(),
            semi_axes: [(far - near) / 2.0, b],
            angle_deg: e.y.atan2(e.x).to_degrees(),
        })
    }
}

impl Silhouette {
    /// The centre (u, v).
    pub fn centre(&self) -> DVec2 {
        match *self {
            Silhouette::Circle { centre, .. } | Silhouette::Ellipse { centre, .. } => {
                DVec2::from_array(centre)
            }
        }
    }

    /// The largest semi-axis (the radius of a circle).
    pub fn major(&self) -> f64 {
        match *self {
            Silhouette::Circle { radius, .. } => radius,
            Silhouette::Ellipse { semi_axes, .. } => semi_axes[0].max(semi_axes[1]),
        }
    }

    /// The smallest semi-axis (the radius of a circle).
    pub fn minor(&self) -> f64 {
        match *self {
            Silhouette::Circle { radius, .. } => radius,
            Silhouette::Ellipse { semi_axes, .. } => semi_axes[0].min(semi_axes[1]),
        }
    }

    /// Fails, naming the value, unless the silhouette is a usable ball in
    /// `camera`'s photo: finite, radii > 0, its centre on the photo, and no
    /// larger than the photo (a diameter at most the photo's longer side).
    /// A ball that crosses the photo's edge is accepted: the directions it
    /// shows outside the photo are left out of the map (A = 0).
    pub fn check(&self, camera: &Camera) -> Result<()> {
        let values: Vec<f64> = match *self {
            Silhouette::Circle { centre, radius } => vec![centre[0], centre[1], radius],
            Silhouette::Ellipse {
                centre,
                semi_axes,
                angle_deg,
            } => vec![centre[0], centre[1], semi_axes[0], semi_axes[1], angle_deg],
        };
        if values.iter().any(|v| !v.is_finite()) {
            return Err(Error::InvalidInput(format!(
                "ball silhouette {values:?}: every value must be finite"
            )));
        }
        if self.minor() <= 0.0 {
            return Err(Error::InvalidInput(format!(
                "ball radius {} px: must be > 0",
                self.minor()
            )));
        }
        let c = self.centre();
        if !camera.contains(c) {
            return Err(Error::InvalidInput(format!(
                "ball centre ({}, {}) is outside the {} x {} photo",
                c.x, c.y, camera.width, camera.height
            )));
        }
        let longest = f64::from(camera.width.max(camera.height));
        if 2.0 * self.major() > longest {
            return Err(Error::InvalidInput(format!(
                "ball radius {} px: its silhouette is larger than the {} x {} photo",
                self.major(),
                camera.width,
                camera.height
            )));
        }
        Ok(())
    }

    /// The sphere this silhouette shows in `camera`'s photo, read off the
    /// two ends of its radial axis (see the module docs); fails as
    /// [`Silhouette::check`] does.
    pub fn view(&self, camera: &Camera) -> Result<BallView> {
        self.check(camera)?;
        let c = self.centre();
        let offset = c - camera.principal_point();
        // Along the radial line (any line through the centre on the axis).
        let e = if offset.length() > 1e-12 * camera.focal {
            offset.normalize()
        } else {
            DVec2::X
        };
        let a = self.major();
        let (p, q) = (c - a * e, c + a * e);
        let (r1, r2) = (camera.ray(p.x, p.y), camera.ray(q.x, q.y));
        Ok(BallView {
            direction: (r1 + r2).normalize(),
            angular_radius: r1.angle_between(r2) / 2.0,
        })
    }

    /// How far this silhouette is from the exact outline of the sphere it
    /// gives ([`Silhouette::view`]), in pixels: the largest difference of
    /// the centres, the semi-axes, and the axis direction at the rim. 0
    /// for an exact ellipse; for a circle off the axis, the error of the
    /// circle approximation.
    pub fn mismatch(&self, camera: &Camera) -> Result<f64> {
        let exact = self.view(camera)?.silhouette(camera)?;
        let mut worst = (self.centre() - exact.centre())
            .length()
            .max((self.major() - exact.major()).abs())
            .max((self.minor() - exact.minor()).abs());
        if let (
            Silhouette::Ellipse {
                semi_axes: [a, b],
                angle_deg,
                ..
            },
            Silhouette::Ellipse {
                angle_deg: exact_angle,
                ..
            },
        ) = (*self, exact)
        {
            // The given major axis against the radial one, at the rim.
            let major_angle = if a >= b { angle_deg } else { angle_deg + 90.0 };
            let turn = (major_angle - exact_angle).to_radians();
            let off = turn.sin().abs() * (a - b).abs();
            worst = worst.max(off);
        }
        Ok(worst)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_exact_ellipse_gives_back_its_sphere_anywhere_in_the_photo() {
        let camera = Camera::new(6000, 4000, 3000.0).unwrap();
        for (dx, dy) in [(0.0, 0.0), (0.3, 0.0), (-0.2, 0.25), (0.4, -0.35)] {
            let view = BallView {
                direction: DVec3::new(dx, dy, -1.0).normalize(),
                angular_radius: 6f64.to_radians(),
            };
            let sil = view.silhouette(&camera).unwrap();
            let back = sil.view(&camera).unwrap();
            assert!(
                back.direction.angle_between(view.direction) < 1e-12,
                "{dx} {dy}"
            );
            assert!((back.angular_radius - view.angular_radius).abs() < 1e-12);
            assert!(sil.mismatch(&camera).unwrap() < 1e-6);
        }
    }

    #[test]
    fn the_circle_approximation_off_the_axis_is_reported() {
        let camera = Camera::new(6000, 4000, 3000.0).unwrap();
        let view = BallView {
            direction: DVec3::new(0.5, 0.0, -1.0).normalize(),
            angular_radius: 6f64.to_radians(),
        };
        let Silhouette::Ellipse {
            centre, semi_axes, ..
        } = view.silhouette(&camera).unwrap()
        else {
            panic!("off the axis the outline is an ellipse");
        };
        assert!(semi_axes[0] > semi_axes[1] * 1.05);
        let circle = Silhouette::Circle {
            centre,
            radius: semi_axes[1],
        };
        let m = circle.mismatch(&camera).unwrap();
        assert!(m > 5.0, "{m}");
    }

    #[test]
    fn bad_silhouettes_are_refused_with_the_value() {
        let camera = Camera::new(400, 300, 500.0).unwrap();
        let circle = |u: f64, v: f64, r: f64| Silhouette::Circle {
            centre: [u, v],
            radius: r,
        };
        let msg = |s: Silhouette| s.view(&camera).unwrap_err().to_string();
        assert!(msg(circle(200.0, 150.0, 0.0)).contains("must be > 0"));
        assert!(msg(circle(200.0, 150.0, -3.0)).contains("must be > 0"));
        assert!(msg(circle(500.0, 150.0, 50.0)).contains("outside"));
        assert!(msg(circle(200.0, 150.0, 201.0)).contains("larger than"));
        assert!(msg(circle(f64::NAN, 150.0, 20.0)).contains("finite"));
        assert!(circle(200.0, 150.0, 120.0).view(&camera).is_ok());
    }
}
