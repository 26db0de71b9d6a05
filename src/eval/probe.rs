//! The accuracy of the mirror-ball unwrap, measured on synthetic photos:
//! a direction-coded environment (RGB = (d + 1)/2) through [`crate::ball`]
//! at a distance of D radii, then back through [`crate::unwrap`] and
//! through the orthographic unwrap of the common tools, each map pixel
//! decoded to a direction and compared with its own.

use glam::DVec3;
use rayon::prelude::*;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::gpu::GpuSolver;
use crate::math::compare::{ErrorStats, angle_between};
use crate::probe::ball::reflected_ray;
use crate::probe::{BallView, Camera, Image, Photo, map_direction, orthographic_unwrap};
use crate::solve::types::Backend;

/// Pixels of the photo's ball rim left out of the error statistics: map
/// pixels whose photo point is within this of the silhouette.
pub const RIM_PX: f64 = 3.0;

/// The direction-coded environment map of `size`: RGB = (d + 1)/2 of
/// each pixel's direction.
///
/// ```
/// let env = alhazen::eval::probe::direction_coded([8, 4]);
/// let d = alhazen::eval::probe::decode(env.pixel(4, 2));
/// assert!((d - alhazen::probe::map_direction([8, 4], 4, 2)).length() < 1e-6);
/// ```
pub fn direction_coded(size: [u32; 2]) -> Image {
    let [w, h] = size;
    let mut data = vec![0.0f32; w as usize * h as usize * 3];
    data.par_chunks_mut(w as usize * 3)
        .enumerate()
        .for_each(|(j, row)| {
            for (i, px) in row.chunks_mut(3).enumerate() {
                let d = map_direction(size, i as u32, j as u32);
                px.copy_from_slice(&[
                    ((d.x + 1.0) / 2.0) as f32,
                    ((d.y + 1.0) / 2.0) as f32,
                    ((d.z + 1.0) / 2.0) as f32,
                ]);
            }
        });
    Image {
        width: w,
        height: h,
        channels: 3,
        data,
    }
}

/// The direction a direction-coded pixel stands for.
pub fn decode(px: &[f32]) -> DVec3 {
    DVec3::new(
        2.0 * f64::from(px[0]) - 1.0,
        2.0 * f64::from(px[1]) - 1.0,
        2.0 * f64::from(px[2]) - 1.0,
    )
    .normalize()
}

/// One round trip at one distance.
#[derive(Debug, Clone, Serialize)]
pub struct RoundTrip {
    /// Distance of the ball in radii.
    pub distance: f64,
    /// Angular radius α of the ball in degrees.
    pub alpha_deg: f64,
    /// Photo side in pixels (square photos).
    pub photo: u32,
    /// Ball radius in the photo, pixels.
    pub radius_px: f64,
    /// Map size.
    pub map: [u32; 2],
    /// Error of [`crate::unwrap`] (radians) over the map pixels with A = 1
    /// whose photo point is more than [`RIM_PX`] inside the silhouette.
    pub exact: ErrorStats,
    /// Error of [`orthographic_unwrap`] (radians) over the same pixels.
    pub orthographic: ErrorStats,
    /// Map pixels inside the blind cone (within α of the ball's direction)
    /// with A ≠ 0: 0 for a correct unwrap.
    pub seen_in_blind_cone: u64,
    /// Map pixels more than `margin_deg` outside the blind cone with A ≠ 1.
    pub unseen_outside: u64,
    /// The margin of `unseen_outside`, in degrees.
    pub margin_deg: f64,
    /// The backend that solved.
    pub backend: Backend,
}

/// The round trip of a direction-coded `env` through a square photo of
/// `photo` pixels of a ball on the optical axis at `distance` radii, its
/// radius 48 % of the side, unwrapped into a map of `map`.
pub fn round_trip(
    env: &Image,
    distance: f64,
    photo: u32,
    map: [u32; 2],
    backend: Backend,
    gpu: Option<&mut GpuSolver>,
) -> Result<RoundTrip> {
    let view = BallView::on_axis(distance)?;
    let radius_px = 0.48 * f64::from(photo);
    let camera = Camera::new(photo, photo, radius_px / view.angular_radius.tan())?;
    let image = crate::ball(env, &view, &camera)?;
    let ball = view.silhouette(&camera)?;
    let photos = [Photo {
        image: &image,
        camera,
        ball,
    }];
    let exact = crate::unwrap(&photos, map, backend, gpu)?;
    let ortho = orthographic_unwrap(&image, &camera, &ball, map)?;
    // The photo point of a map direction on this axial ball sits at a
    // radius that grows with the direction's angle from the camera (+z):
    // the pixels more than RIM_PX inside are those within the angle that
    // the photo point RIM_PX inside the rim reflects to.
    let centre = DVec3::NEG_Z * view.distance();
    let edge = camera.ray(
        f64::from(photo) / 2.0 + radius_px - RIM_PX,
        f64::from(photo) / 2.0,
    );
    let limit = reflected_ray(edge, centre)
        .ok_or_else(|| {
            Error::InvalidInput(format!(
                "a {photo} px photo leaves no pixel {RIM_PX} px inside the rim"
            ))
        })?
        .angle_between(DVec3::Z);
    let alpha = view.angular_radius;
    let margin = 2.0 * std::f64::consts::PI / f64::from(map[0]) * 2.0;
    let [w, h] = map;
    let mut exact_err = Vec::new();
    let mut ortho_err = Vec::new();
    let (mut seen_blind, mut unseen) = (0u64, 0u64);
    for j in 0..h {
        for i in 0..w {
            let d = map_direction(map, i, j);
            let from_ball_axis = d.angle_between(DVec3::NEG_Z);
            let px = exact.map.pixel(i, j);
            if from_ball_axis < alpha && px[3] != 0.0 {
                seen_blind += 1;
            }
            if from_ball_axis > alpha + margin && px[3] != 1.0 {
                unseen += 1;
            }
            if px[3] == 1.0 && d.angle_between(DVec3::Z) < limit {
                exact_err.push(angle_between(decode(px), d));
                ortho_err.push(angle_between(decode(ortho.pixel(i, j)), d));
            }
        }
    }
    Ok(RoundTrip {
        distance,
        alpha_deg: alpha.to_degrees(),
        photo,
        radius_px,
        map,
        exact: ErrorStats::from_values(&exact_err),
        orthographic: ErrorStats::from_values(&ortho_err),
        seen_in_blind_cone: seen_blind,
        unseen_outside: unseen,
        margin_deg: margin.to_degrees(),
        backend: exact.backend,
    })
}

/// The error of the circle approximation off the optical axis: a ball at
/// angle `off_axis_deg` from the axis (along +x), `view`'s angular radius,
/// whose exact outline is an ellipse, read instead as the circle a user
/// would mark (the ellipse's centre, radius (a + b)/2).
#[derive(Debug, Clone, Serialize)]
pub struct CircleApproximation {
    /// Angle of the ball's centre from the optical axis, degrees.
    pub off_axis_deg: f64,
    /// The exact outline's semi-axes, pixels.
    pub semi_axes: [f64; 2],
    /// [`crate::probe::Silhouette::mismatch`] of the circle, pixels.
    pub mismatch_px: f64,
    /// The angle between the directions the circle's sphere and the exact
    /// sphere give each photo pixel that shows the ball more than
    /// [`RIM_PX`] inside its outline (radians).
    pub error: ErrorStats,
}

/// The reflected direction of the ray through `(u, v)` on the unit
/// sphere of `view`, if the ray meets it.
fn reflected(camera: &Camera, view: &BallView, u: f64, v: f64) -> Option<DVec3> {
    reflected_ray(camera.ray(u, v), view.direction * view.distance())
}

/// [`CircleApproximation`] in `camera`'s photo for a ball of angular
/// radius `alpha_deg` at `off_axis_deg` from the axis.
pub fn circle_approximation(
    camera: &Camera,
    alpha_deg: f64,
    off_axis_deg: f64,
) -> Result<CircleApproximation> {
    let b = off_axis_deg.to_radians();
    let view = BallView {
        direction: DVec3::new(b.sin(), 0.0, -b.cos()),
        angular_radius: alpha_deg.to_radians(),
    };
    let exact = view.silhouette(camera)?;
    let (major, minor) = (exact.major(), exact.minor());
    let circle = crate::probe::Silhouette::Circle {
        centre: exact.centre().to_array(),
        radius: (major + minor) / 2.0,
    };
    let approx = circle.view(camera)?;
    let c = exact.centre();
    let reach = major.ceil() as i64 + 2;
    let mut errors = Vec::new();
    for dj in -reach..=reach {
        for di in -reach..=reach {
            let (u, v) = (
                (c.x + di as f64).floor() + 0.5,
                (c.y + dj as f64).floor() + 0.5,
            );
            let inside = [(RIM_PX, 0.0), (-RIM_PX, 0.0), (0.0, RIM_PX), (0.0, -RIM_PX)]
                .iter()
                .all(|(du, dv)| reflected(camera, &view, u + du, v + dv).is_some());
            if !inside {
                continue;
            }
            if let (Some(d), Some(a)) = (
                reflected(camera, &view, u, v),
                reflected(camera, &approx, u, v),
            ) {
                errors.push(angle_between(d, a));
            }
        }
    }
    Ok(CircleApproximation {
        off_axis_deg,
        semi_axes: [major, minor],
        mismatch_px: circle.mismatch(camera)?,
        error: ErrorStats::from_values(&errors),
    })
}
