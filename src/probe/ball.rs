//! The inverse of the unwrap, and the shortcut it replaces: [`ball`], a
//! synthetic photo of a perfect chrome ball in an environment map, and
//! [`orthographic_unwrap`], the unwrap of the common tools, which take the
//! camera to be infinitely far away.

use glam::DVec3;
use rayon::prelude::*;

use crate::error::Result;
use crate::probe::camera::Camera;
use crate::probe::image::Image;
use crate::probe::map::{check_size, map_direction, map_position};
use crate::probe::silhouette::{BallView, Silhouette};
use crate::probe::unwrap::check_photo;

/// The first point where the unit ray `ray` from the origin meets the unit
/// sphere centred at `centre`, if it does.
pub(crate) fn first_hit(ray: DVec3, centre: DVec3) -> Option<DVec3> {
    let b = ray.dot(centre);
    let c = centre.length_squared() - 1.0;
    let disc = b * b - c;
    if disc < 0.0 || b <= 0.0 {
        return None;
    }
    // The near root, without the cancellation of b − √disc.
    let t = c / (b + disc.sqrt());
    Some(t * ray)
}

/// The direction the unit ray `ray` from the origin leaves in after its
/// mirror reflection off the unit sphere centred at `centre`, if it meets
/// it.
pub(crate) fn reflected_ray(ray: DVec3, centre: DVec3) -> Option<DVec3> {
    let n = first_hit(ray, centre)? - centre;
    Some(ray - 2.0 * ray.dot(n) * n)
}

/// A photo of a perfect mirrored ball seen as `view` by `camera`, in the
/// equirectangular map `env` (RGB or RGBA, linear; `camera.rotation` is
/// the camera's orientation in the map's frame).
///
/// Per photo pixel: the ray through its centre, the first point where it
/// meets the sphere, the reflected direction, and a bilinear lookup of the
/// map there, wrapping in longitude. Pixels off the ball are (0, 0, 0, 0);
/// on it A = 1. One ray per pixel, so the outline is not antialiased.
///
/// ```
/// use alhazen::probe::{BallView, Camera, Image};
/// let env = Image::new(4, 2, 3, vec![1.0; 24])?;
/// let camera = Camera::new(64, 64, 120.0)?;
/// let photo = alhazen::ball(&env, &BallView::on_axis(4.0)?, &camera)?;
/// assert_eq!(photo.pixel(32, 32), &[1.0, 1.0, 1.0, 1.0]);
/// assert_eq!(photo.pixel(0, 0), &[0.0, 0.0, 0.0, 0.0]);
/// # Ok::<(), alhazen::Error>(())
/// ```
pub fn ball(env: &Image, view: &BallView, camera: &Camera) -> Result<Image> {
    check_size("environment map", [env.width, env.height])?;
    env.check_finite("environment map")?;
    // Refuses a ball that is not wholly in front of the camera.
    view.silhouette(camera)?;
    let centre = view.direction * view.distance();
    let size = [env.width, env.height];
    let (w, h) = (camera.width as usize, camera.height as usize);
    let mut data = vec![0.0f32; w * h * 4];
    data.par_chunks_mut(w * 4).enumerate().for_each(|(j, row)| {
        for (i, pixel) in row.chunks_mut(4).enumerate() {
            let ray = camera.ray(i as f64 + 0.5, j as f64 + 0.5);
            let Some(reflected) = reflected_ray(ray, centre) else {
                continue;
            };
            let at = map_position(size, camera.rotation * reflected);
            let rgb = env.bilinear_wrapped(at.x, at.y);
            pixel.copy_from_slice(&[rgb[0] as f32, rgb[1] as f32, rgb[2] as f32, 1.0]);
        }
    });
    Image::new(camera.width, camera.height, 4, data)
}

/// The unwrap of HDRShop, Nuke's SphericalTransform, Blender and the
/// other common tools: the camera infinitely far away (θ = 2 asin(ρ/r)),
/// so that the ball's normal for the direction d is (d + z)/|d + z| and
/// its point the silhouette's centre plus r times that normal's x and y.
/// For comparison with [`crate::unwrap`]; one bilinear tap per map pixel,
/// on the CPU. A = 1 wherever the point lies on the photo, which is every
/// direction but −z exactly; the directions of the true blind cone get
/// the colours of the rim.
///
/// ```
/// use alhazen::probe::{Camera, Image, Silhouette, orthographic_unwrap};
/// let photo = Image::new(64, 64, 3, vec![0.25; 64 * 64 * 3])?;
/// let camera = Camera::new(64, 64, 200.0)?;
/// let ball = Silhouette::Circle { centre: [32.0, 32.0], radius: 30.0 };
/// let map = orthographic_unwrap(&photo, &camera, &ball, [16, 8])?;
/// assert_eq!(map.pixel(0, 4), &[0.25, 0.25, 0.25, 1.0]);
/// # Ok::<(), alhazen::Error>(())
/// ```
pub fn orthographic_unwrap(
    photo: &Image,
    camera: &Camera,
    ball: &Silhouette,
    size: [u32; 2],
) -> Result<Image> {
    check_size("map size", size)?;
    check_photo(photo, camera, "photo")?;
    ball.check(camera)?;
    let (centre, r) = (ball.centre(), ball.minor());
    let [w, h] = size;
    let to_camera = camera.rotation.transpose();
    let mut data = vec![0.0f32; w as usize * h as usize * 4];
    data.par_chunks_mut(w as usize * 4)
        .enumerate()
        .for_each(|(j, row)| {
            for (i, pixel) in row.chunks_mut(4).enumerate() {
                let d = to_camera * map_direction(size, i as u32, j as u32);
                let half = d + DVec3::Z;
                if half.length() < 1e-12 {
                    continue;
                }
                let n = half.normalize();
                let p = glam::DVec2::new(centre.x + r * n.x, centre.y - r * n.y);
                if !camera.contains(p) {
                    continue;
                }
                let rgb = photo.bilinear_clamped(p.x - 0.5, p.y - 0.5);
                pixel.copy_from_slice(&[rgb[0] as f32, rgb[1] as f32, rgb[2] as f32, 1.0]);
            }
        });
    Image::new(w, h, 4, data)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rays_meet_the_sphere_at_its_near_side() {
        let centre = DVec3::new(0.0, 0.0, -4.0);
        let p = first_hit(DVec3::NEG_Z, centre).unwrap();
        assert!((p - DVec3::new(0.0, 0.0, -3.0)).length() < 1e-15);
        assert!(first_hit(DVec3::X, centre).is_none());
        assert!(first_hit(DVec3::Z, centre).is_none());
    }
}
