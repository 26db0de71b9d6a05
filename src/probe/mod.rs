//! Mirror-ball light probes: a photo of a chrome ball, taken from a finite
//! distance, unwrapped exactly into an environment map
//! ([`crate::unwrap`]), and the inverse, a synthetic photo of a ball in a
//! map ([`crate::ball`]).
//!
//! Each direction d of the map is a light at infinity, the camera is the
//! receiver, and the reflection point on the ball is the pixel of the
//! photo that shows d. The common tools take the camera to be infinitely
//! far away ([`orthographic_unwrap`]), which is wrong by up to α, the
//! angular radius of the ball seen from the camera (sin α = R/d): 11.5° at
//! 5 radii. Here the kernel solves each direction's reflection point for
//! the camera where it is.
//!
//! # Conventions
//!
//! * **Camera** ([`Camera`]): a pinhole at the origin looking along −z,
//!   x right, y up. Pixel (i, j) of a W × H photo has its centre at
//!   (u, v) = (i + 0.5, j + 0.5), u right and v down; the principal point is
//!   (W/2, H/2); the ray through (u, v) is (u − W/2, H/2 − v, −f),
//!   normalised; a horizontal field of view gives f = (W/2)/tan(fov/2).
//! * **Ball** ([`Silhouette`], [`BallView`]): its outline in the photo, a
//!   circle (exact on the optical axis: tan α = r/f, d/R = 1/sin α) or an
//!   ellipse (exact anywhere).
//! * **Map** ([`map_direction`], [`map_position`]): equirectangular,
//!   pixel (i, j) of W × H at longitude φ = 2π(i + 0.5)/W − π and latitude
//!   θ = π/2 − π(j + 0.5)/H, direction d = (cos θ sin φ, sin θ,
//!   −cos θ cos φ) in the map's frame. With the identity orientation the
//!   map's centre is the view direction, behind the ball, and the camera's
//!   own direction is at the left and right edges. A camera's
//!   [`Camera::rotation`] ([`rotation_from_angles`], [`rotation_from_up`])
//!   turns its frame into the map's.
//! * **Images** ([`Image`]): f32, linear, RGB or RGBA, top row first.
//!
//! With the `render` feature, `read_image` and `write_image` read photos
//! and maps from EXR, Radiance `.hdr`, PNG, JPEG and TIFF files and write
//! EXR, `.hdr` and PNG previews.

pub(crate) mod ball;
pub(crate) mod camera;
pub(crate) mod detect;
#[cfg(feature = "render")]
pub(crate) mod files;
pub(crate) mod image;
pub(crate) mod map;
pub(crate) mod silhouette;
pub(crate) mod unwrap;

pub use ball::orthographic_unwrap;
pub use camera::{Camera, rotation_from_angles, rotation_from_up};
pub use detect::{Detected, INLIER_PX, detect};
#[cfg(feature = "render")]
pub use files::{ImageFormat, read_image, write_image};
pub use image::Image;
pub use map::{MAX_MAP_SIDE, default_map_size, map_direction, map_position};
pub use silhouette::{BallView, Silhouette};
pub use unwrap::{FAR, MAX_TAPS, Photo, Unwrapped, unwrap_in};
