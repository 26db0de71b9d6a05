//! The equirectangular (latitude-longitude) environment map: the
//! direction of each pixel and the pixel of each direction, in the map's
//! frame.
//!
//! Pixel (i, j) of a W × H map has longitude φ = 2π(i + 0.5)/W − π and
//! latitude θ = π/2 − π(j + 0.5)/H, and the direction
//! d = (cos θ sin φ, sin θ, −cos θ cos φ): the map's centre is −z, +x is a
//! quarter to its right, +y the top row, and +z the left and right edges.

use glam::{DVec2, DVec3};

use crate::error::{Error, Result};

/// The largest map side accepted.
pub const MAX_MAP_SIDE: u32 = 16384;

/// Fails, naming the size, unless both sides are 2 to [`MAX_MAP_SIDE`].
pub(crate) fn check_size(what: &str, [w, h]: [u32; 2]) -> Result<()> {
    let ok = |s: u32| (2..=MAX_MAP_SIDE).contains(&s);
    if !(ok(w) && ok(h)) {
        return Err(Error::InvalidInput(format!(
            "{what} {w}x{h}: each side must be 2 to {MAX_MAP_SIDE}"
        )));
    }
    Ok(())
}

/// The default map size for a ball of `radius_px` pixels in its photo:
/// 2:1, its width the power of two nearest π times the radius (the map's
/// equator then has about as many pixels as the photo has across the
/// ball's middle), 64 to [`MAX_MAP_SIDE`].
///
/// ```
/// assert_eq!(alhazen::probe::default_map_size(1000.0), [4096, 2048]);
/// assert_eq!(alhazen::probe::default_map_size(1.0), [64, 32]);
/// ```
pub fn default_map_size(radius_px: f64) -> [u32; 2] {
    let target = (std::f64::consts::PI * radius_px).max(64.0);
    let w = 2f64
        .powi(target.log2().round() as i32)
        .min(f64::from(MAX_MAP_SIDE)) as u32;
    [w, w / 2]
}

/// The unit direction of pixel (`i`, `j`) of a map of `size` = [W, H], in
/// the map's frame.
///
/// ```
/// use alhazen::probe::{map_direction, map_position};
/// use alhazen::glam::DVec3;
/// // Right of and below the map's centre (−z): +x, −y.
/// let d = map_direction([4, 2], 2, 1);
/// assert!(d.z < -0.4 && d.x > 0.0 && d.y < 0.0);
/// // The left edge looks back along +z.
/// assert!(map_direction([64, 32], 0, 16).z > 0.99);
/// let p = map_position([4, 2], d);
/// assert!((p.x - 2.0).abs() < 1e-12 && (p.y - 1.0).abs() < 1e-12);
/// ```
pub fn map_direction([w, h]: [u32; 2], i: u32, j: u32) -> DVec3 {
    let phi =
        2.0 * std::f64::consts::PI * (f64::from(i) + 0.5) / f64::from(w) - std::f64::consts::PI;
    let theta =
        std::f64::consts::FRAC_PI_2 - std::f64::consts::PI * (f64::from(j) + 0.5) / f64::from(h);
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = phi.sin_cos();
    DVec3::new(ct * sp, st, -ct * cp)
}

/// Where the direction `d` (map frame, any length > 0) falls in a map of
/// `size`: continuous pixel coordinates with pixel centres at integers,
/// the inverse of [`map_direction`].
pub fn map_position([w, h]: [u32; 2], d: DVec3) -> DVec2 {
    let d = d.normalize();
    let phi = d.x.atan2(-d.z);
    let theta = d.y.clamp(-1.0, 1.0).asin();
    DVec2::new(
        (phi + std::f64::consts::PI) / (2.0 * std::f64::consts::PI) * f64::from(w) - 0.5,
        (std::f64::consts::FRAC_PI_2 - theta) / std::f64::consts::PI * f64::from(h) - 0.5,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn directions_and_positions_are_inverse_and_follow_the_convention() {
        let size = [64, 32];
        for (i, j) in [(0, 0), (31, 15), (63, 31), (10, 20)] {
            let p = map_position(size, map_direction(size, i, j));
            assert!((p - DVec2::new(f64::from(i), f64::from(j))).length() < 1e-9);
        }
        // φ = 90° is +x; the top rows look up.
        let right = map_direction([4, 2], 3, 0);
        assert!(right.x > 0.0 && right.y > 0.0);
        assert!(check_size("--size", [1, 8]).is_err());
        assert!(check_size("--size", [MAX_MAP_SIDE + 1, 8]).is_err());
    }
}
