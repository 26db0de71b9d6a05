//! Photos and environment maps as files, through the `image` crate:
//! [`read_image`] takes EXR and Radiance `.hdr` as linear and PNG, JPEG and
//! TIFF of integer samples as sRGB (linearised); [`write_image`] writes
//! 32-bit float EXR (RGBA or RGB), `.hdr` (RGB) or an 8-bit PNG preview,
//! atomically.

use std::io::{BufReader, Seek, Write};
use std::path::Path;
use std::sync::Arc;

use image::{DynamicImage, ExtendedColorType, ImageEncoder, ImageReader};

use crate::error::{Error, Result};
use crate::io::{LiveFiles, write_atomic};
use crate::probe::image::Image;

/// The most bytes a decoded input may take (the `image` crate's limit on
/// one allocation): 4 GiB, a 16384 × 16384 RGBA f32 image.
const MAX_DECODED: u64 = 4 << 30;

/// The sRGB transfer function, inverted: an encoded value in [0, 1] to
/// linear light.
fn srgb_to_linear(v: f32) -> f32 {
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear light to sRGB-encoded [0, 1], clamped.
fn linear_to_srgb(v: f32) -> f32 {
    let v = v.clamp(0.0, 1.0);
    if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// Reads a photo or an environment map. Float samples (EXR, `.hdr`, float
/// TIFF) are taken as linear and kept as they are; integer samples (PNG,
/// JPEG, 8- and 16-bit TIFF) as sRGB, linearised. Grey images become RGB;
/// an alpha channel is kept (and, for integer images, scaled to [0, 1]
/// without the sRGB curve). Errors name the file: a missing, unreadable,
/// corrupt or unsupported one is [`Error::BadFile`].
///
/// ```no_run
/// let photo = alhazen::probe::read_image("ball.exr".as_ref())?;
/// println!("{} x {}", photo.width, photo.height);
/// # Ok::<(), alhazen::Error>(())
/// ```
pub fn read_image(path: &Path) -> Result<Image> {
    let bad = |m: String| Error::bad_file(path, m);
    let file = std::fs::File::open(path).map_err(|e| bad(crate::error::io_message(&e)))?;
    let mut reader = ImageReader::new(BufReader::new(file))
        .with_guessed_format()
        .map_err(|e| bad(crate::error::io_message(&e)))?;
    if reader.format().is_none() {
        return Err(bad(
            "not an image this reads (EXR, Radiance .hdr, PNG, JPEG or TIFF)".into(),
        ));
    }
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(MAX_DECODED);
    reader.limits(limits);
    let decoded = reader
        .decode()
        .map_err(|e| bad(format!("cannot decode it: {e}")))?;
    let linear = matches!(
        decoded,
        DynamicImage::ImageRgb32F(_) | DynamicImage::ImageRgba32F(_)
    );
    let alpha = decoded.color().has_alpha();
    let (w, h) = (decoded.width(), decoded.height());
    let (channels, mut data) = if alpha {
        (4, decoded.into_rgba32f().into_raw())
    } else {
        (3, decoded.into_rgb32f().into_raw())
    };
    if !linear {
        for (k, v) in data.iter_mut().enumerate() {
            if !(alpha && k % 4 == 3) {
                *v = srgb_to_linear(*v);
            }
        }
    }
    Image::new(w, h, channels, data).map_err(|e| bad(e.to_string()))
}

/// The file kinds [`write_image`] writes, from the extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageFormat {
    /// OpenEXR, 32-bit float channels, linear (RGBA, or RGB for an RGB image).
    Exr,
    /// Radiance RGBE, RGB only (alpha is dropped), linear.
    Hdr,
    /// An 8-bit sRGB PNG with alpha: a preview, clamped to [0, 1].
    PngPreview,
}

impl ImageFormat {
    /// The format of `path`'s extension (`.exr`, `.hdr`, `.png`, any case).
    pub fn of(path: &Path) -> Result<ImageFormat> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("exr") => Ok(ImageFormat::Exr),
            Some("hdr") => Ok(ImageFormat::Hdr),
            Some("png") => Ok(ImageFormat::PngPreview),
            _ => Err(Error::InvalidInput(format!(
                "{}: the output must end in .exr, .hdr or (a preview) .png",
                path.display()
            ))),
        }
    }
}

/// Writes `image` to `path` in the format of its extension
/// ([`ImageFormat::of`]), atomically: a temporary file beside it, listed
/// in `live`, renamed over it when complete.
///
/// ```no_run
/// use alhazen::probe::{Image, write_image};
/// let map = Image::zeros(64, 32, 4)?;
/// write_image("env.exr".as_ref(), &map, &Default::default())?;
/// # Ok::<(), alhazen::Error>(())
/// ```
pub fn write_image(path: &Path, image: &Image, live: &Arc<LiveFiles>) -> Result<()> {
    let format = ImageFormat::of(path)?;
    let encoded = encode(format, image);
    write_atomic(path, live, |w| w.write_all(&encoded?))
}

/// The bytes of `image` in `format`, encoded in memory (so that a failing
/// encoder leaves no temporary file behind).
fn encode(format: ImageFormat, image: &Image) -> std::io::Result<Vec<u8>> {
    let (w, h) = (image.width, image.height);
    let mut out = std::io::Cursor::new(Vec::new());
    let io = std::io::Error::other;
    match format {
        ImageFormat::Exr => {
            let colour = if image.channels == 4 {
                ExtendedColorType::Rgba32F
            } else {
                ExtendedColorType::Rgb32F
            };
            image::codecs::openexr::OpenExrEncoder::new(&mut out)
                .write_image(bytemuck::cast_slice(&image.data), w, h, colour)
                .map_err(io)?;
        }
        ImageFormat::Hdr => {
            let c = image.channels as usize;
            let rgb: Vec<image::Rgb<f32>> = image
                .data
                .chunks(c)
                .map(|p| image::Rgb([p[0].max(0.0), p[1].max(0.0), p[2].max(0.0)]))
                .collect();
            image::codecs::hdr::HdrEncoder::new(&mut out)
                .encode(&rgb, w as usize, h as usize)
                .map_err(io)?;
        }
        ImageFormat::PngPreview => {
            let c = image.channels as usize;
            let rgba: Vec<u8> = image
                .data
                .chunks(c)
                .flat_map(|p| {
                    let a = if c == 4 { p[3].clamp(0.0, 1.0) } else { 1.0 };
                    [
                        linear_to_srgb(p[0]),
                        linear_to_srgb(p[1]),
                        linear_to_srgb(p[2]),
                        a,
                    ]
                })
                .map(|v| (v * 255.0).round() as u8)
                .collect();
            image::codecs::png::PngEncoder::new(&mut out)
                .write_image(&rgba, w, h, ExtendedColorType::Rgba8)
                .map_err(io)?;
        }
    }
    out.rewind()?;
    Ok(out.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_srgb_curves_are_inverse() {
        for v in [0.0f32, 0.002, 0.04, 0.2, 0.5, 1.0] {
            assert!((linear_to_srgb(srgb_to_linear(v)) - v).abs() < 1e-6, "{v}");
        }
        assert!((linear_to_srgb(7.0) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn integer_images_are_srgb_and_float_tiff_is_linear() {
        let dir = tempfile::tempdir().unwrap();
        // 16-bit TIFF: sRGB, linearised; 0.5 encoded is 0.214 linear.
        let half = u16::MAX / 2 + 1;
        let tiff = dir.path().join("a.tiff");
        image::ImageBuffer::<image::Rgb<u16>, _>::from_pixel(4, 2, image::Rgb([half, 0, u16::MAX]))
            .save(&tiff)
            .unwrap();
        let t = read_image(&tiff).unwrap();
        assert_eq!((t.width, t.height, t.channels), (4, 2, 3));
        assert!(
            (t.pixel(3, 1)[0] - 0.2140).abs() < 1e-3,
            "{:?}",
            t.pixel(3, 1)
        );
        assert_eq!(&t.pixel(0, 0)[1..], &[0.0, 1.0]);
        // JPEG: 8-bit sRGB, lossy; a flat grey stays near its value.
        let jpeg = dir.path().join("a.jpg");
        image::ImageBuffer::<image::Rgb<u8>, _>::from_pixel(16, 16, image::Rgb([128, 128, 128]))
            .save(&jpeg)
            .unwrap();
        let j = read_image(&jpeg).unwrap();
        assert!(
            (j.pixel(8, 8)[1] - 0.2158).abs() < 0.01,
            "{:?}",
            j.pixel(8, 8)
        );
        // Float TIFF: linear, as it is.
        let ftiff = dir.path().join("f.tiff");
        image::ImageBuffer::<image::Rgb<f32>, _>::from_pixel(2, 2, image::Rgb([0.5, 2.0, 0.0]))
            .save(&ftiff)
            .unwrap();
        assert_eq!(read_image(&ftiff).unwrap().pixel(1, 1), &[0.5, 2.0, 0.0]);
    }

    #[test]
    fn exr_and_hdr_round_trip_and_png_is_srgb() {
        let dir = tempfile::tempdir().unwrap();
        let live = Arc::new(LiveFiles::new());
        let data: Vec<f32> = (0..6 * 4 * 4).map(|v| v as f32 / 7.0).collect();
        let img = Image::new(6, 4, 4, data).unwrap();
        let exr = dir.path().join("a.exr");
        write_image(&exr, &img, &live).unwrap();
        assert_eq!(read_image(&exr).unwrap(), img);
        let hdr = dir.path().join("a.hdr");
        write_image(&hdr, &img, &live).unwrap();
        let back = read_image(&hdr).unwrap();
        assert_eq!((back.channels, back.width), (3, 6));
        // RGBE keeps 8 bits of mantissa.
        assert!((back.pixel(5, 3)[0] - img.pixel(5, 3)[0]).abs() < 0.01 * img.pixel(5, 3)[0]);
        let png = dir.path().join("a.png");
        write_image(&png, &img, &live).unwrap();
        let p = read_image(&png).unwrap();
        // sRGB out, linearised in: within 8-bit rounding.
        assert!((p.pixel(1, 0)[0] - img.pixel(1, 0)[0]).abs() < 0.01);
        assert!(matches!(
            ImageFormat::of("x.jpg".as_ref()),
            Err(Error::InvalidInput(_))
        ));
    }

    #[test]
    fn a_corrupt_file_is_a_bad_file_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("broken.exr");
        // The EXR magic number, then garbage.
        std::fs::write(&path, [0x76, 0x2f, 0x31, 0x01, 2, 0, 0, 0, 1, 2, 3]).unwrap();
        let e = read_image(&path).unwrap_err();
        assert!(matches!(e, Error::BadFile { .. }), "{e}");
        assert!(e.to_string().contains("broken.exr"), "{e}");
        let missing = read_image(&dir.path().join("none.exr")).unwrap_err();
        assert!(missing.to_string().contains("no such file"), "{missing}");
    }
}
