//! [`Image`]: a float image in memory, and the two lookups of the probe
//! code: bilinear in a photo (clamped at its edges) and bilinear in an
//! equirectangular map (wrapping in longitude).

use crate::error::{Error, Result};

/// A float image: `height` rows of `width` pixels of `channels` (3: RGB,
/// 4: RGBA) interleaved samples, top row first, linear values.
///
/// ```
/// use alhazen::probe::Image;
/// let image = Image::new(2, 1, 3, vec![0.0, 0.5, 1.0, 1.0, 0.5, 0.0])?;
/// assert_eq!(image.pixel(1, 0), &[1.0, 0.5, 0.0]);
/// assert!(Image::new(2, 1, 3, vec![0.0; 5]).is_err());
/// # Ok::<(), alhazen::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Samples per pixel: 3 (RGB) or 4 (RGBA).
    pub channels: u32,
    /// `width × height × channels` samples, row by row from the top.
    pub data: Vec<f32>,
}

impl Image {
    /// An image of the given shape; fails unless `channels` is 3 or 4, both
    /// sides are at least 1 and `data` has exactly `width × height ×
    /// channels` samples.
    pub fn new(width: u32, height: u32, channels: u32, data: Vec<f32>) -> Result<Image> {
        if !(3..=4).contains(&channels) {
            return Err(Error::InvalidInput(format!(
                "an image has 3 (RGB) or 4 (RGBA) channels, not {channels}"
            )));
        }
        if width == 0 || height == 0 {
            return Err(Error::InvalidInput(format!(
                "an image of {width} x {height} pixels is empty"
            )));
        }
        let want = width as u64 * height as u64 * channels as u64;
        if data.len() as u64 != want {
            return Err(Error::InvalidInput(format!(
                "a {width} x {height} image of {channels} channels has {want} samples, not {}",
                data.len()
            )));
        }
        Ok(Image {
            width,
            height,
            channels,
            data,
        })
    }

    /// A black image (alpha 0 too, for RGBA).
    pub fn zeros(width: u32, height: u32, channels: u32) -> Result<Image> {
        let n = width as usize * height as usize * channels as usize;
        Image::new(width, height, channels, vec![0.0; n])
    }

    /// The samples of pixel (`x`, `y`), `y` from the top.
    pub fn pixel(&self, x: u32, y: u32) -> &[f32] {
        let c = self.channels as usize;
        let i = (y as usize * self.width as usize + x as usize) * c;
        &self.data[i..i + c]
    }

    /// The first pixel, in reading order, with a sample that is NaN or
    /// infinite: (x, y, channel, value).
    pub fn first_non_finite(&self) -> Option<(u32, u32, u32, f32)> {
        let c = self.channels as usize;
        let i = self.data.iter().position(|v| !v.is_finite())?;
        let p = i / c;
        Some((
            (p % self.width as usize) as u32,
            (p / self.width as usize) as u32,
            (i % c) as u32,
            self.data[i],
        ))
    }

    /// Fails, naming `what` and the pixel, if a sample is NaN or infinite.
    pub fn check_finite(&self, what: &str) -> Result<()> {
        match self.first_non_finite() {
            None => Ok(()),
            Some((x, y, c, v)) => Err(Error::InvalidInput(format!(
                "{what}: pixel ({x}, {y}) (column, row from the top), channel {c}, is {v}; \
                 every sample must be finite (NaN and infinity are refused, not guessed at)"
            ))),
        }
    }

    /// RGB of pixel (`x`, `y`) in f64.
    fn rgb(&self, x: usize, y: usize) -> [f64; 3] {
        let i = (y * self.width as usize + x) * self.channels as usize;
        let d = &self.data[i..i + 3];
        [f64::from(d[0]), f64::from(d[1]), f64::from(d[2])]
    }

    /// Bilinear RGB at the continuous position (`x`, `y`), in pixels with
    /// pixel centres at integers; positions beyond the outer centres take
    /// the edge pixels (clamp to edge).
    pub(crate) fn bilinear_clamped(&self, x: f64, y: f64) -> [f64; 3] {
        let (x0, x1, fx) = clamped_pair(x, self.width);
        let (y0, y1, fy) = clamped_pair(y, self.height);
        blend(
            [self.rgb(x0, y0), self.rgb(x1, y0)],
            [self.rgb(x0, y1), self.rgb(x1, y1)],
            fx,
            fy,
        )
    }

    /// Bilinear RGB at (`x`, `y`) in an equirectangular map: wrapping
    /// across the left and right edges (longitude), clamped at the top and
    /// bottom rows (the poles).
    pub(crate) fn bilinear_wrapped(&self, x: f64, y: f64) -> [f64; 3] {
        let w = self.width as usize;
        let fl = x.floor();
        let fx = x - fl;
        let x0 = (fl as i64).rem_euclid(w as i64) as usize;
        let x1 = (x0 + 1) % w;
        let (y0, y1, fy) = clamped_pair(y, self.height);
        blend(
            [self.rgb(x0, y0), self.rgb(x1, y0)],
            [self.rgb(x0, y1), self.rgb(x1, y1)],
            fx,
            fy,
        )
    }
}

/// The two neighbouring indices of `t` in `0..n` and the weight of the
/// second, clamped to the edge.
fn clamped_pair(t: f64, n: u32) -> (usize, usize, f64) {
    let last = (n - 1) as f64;
    let t = t.clamp(0.0, last);
    let f = t.floor();
    let i0 = f as usize;
    let i1 = (i0 + 1).min(n as usize - 1);
    (i0, i1, t - f)
}

fn blend(top: [[f64; 3]; 2], bottom: [[f64; 3]; 2], fx: f64, fy: f64) -> [f64; 3] {
    std::array::from_fn(|c| {
        let a = top[0][c] + fx * (top[1][c] - top[0][c]);
        let b = bottom[0][c] + fx * (bottom[1][c] - bottom[0][c]);
        a + fy * (b - a)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_is_exact_on_centres_and_clamps_or_wraps_at_the_edges() {
        let img = Image::new(2, 2, 3, (0..12).map(|v| v as f32).collect()).unwrap();
        assert_eq!(img.bilinear_clamped(1.0, 0.0), [3.0, 4.0, 5.0]);
        assert_eq!(img.bilinear_clamped(0.5, 0.0), [1.5, 2.5, 3.5]);
        assert_eq!(img.bilinear_clamped(-3.0, 9.0), [6.0, 7.0, 8.0]);
        // Half-way between the last column and the first.
        assert_eq!(img.bilinear_wrapped(1.5, 0.0), [1.5, 2.5, 3.5]);
        assert_eq!(img.bilinear_wrapped(-0.5, 0.0), [1.5, 2.5, 3.5]);
    }

    #[test]
    fn non_finite_samples_are_found_and_named() {
        let mut img = Image::zeros(3, 2, 4).unwrap();
        assert!(img.check_finite("photo").is_ok());
        img.data[4 * 4 + 2] = f32::NAN;
        assert_eq!(
            img.first_non_finite().map(|p| (p.0, p.1, p.2)),
            Some((1, 1, 2))
        );
        let e = img.check_finite("photo").unwrap_err().to_string();
        assert!(e.contains("pixel (1, 1)") && e.contains("NaN"), "{e}");
    }
}
