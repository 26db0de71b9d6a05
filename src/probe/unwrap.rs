//! The exact unwrap: for every map pixel, the point of the ball that
//! reflects its direction into the camera, solved by the crate's kernel,
//! projected into each photo and sampled there.
//!
//! A direction d of the map is a light at infinity and the camera the
//! receiver. The reflection law is symmetric in the two ends of the path,
//! so the kernel is run the other way round, which it does for a whole map
//! in one dispatch: a point light at the camera and an environment grid of
//! receivers (one per map pixel) at [`FAR`] radii from the ball in the
//! pixel's direction. There the reflected ray from the ball misses d by at
//! most 1/FAR rad, below the rounding of f64. The receivers the ball hides
//! from the camera come back shadowed: that is the blind cone, half-angle
//! α around the ball's direction.

use glam::{DVec2, DVec3};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::gpu::GpuSolver;
use crate::grid::{BAND_RECEIVERS, Grid};
use crate::probe::camera::Camera;
use crate::probe::image::Image;
use crate::probe::map::check_size;
use crate::probe::silhouette::Silhouette;
use crate::problem::{Light, Setup, Status};
use crate::shader::variant::{Precision, Solver};
use crate::solve::types::Backend;
use crate::solve::{BandLight, BandSolver, CpuBands, GpuBands, Wanted};

/// Distance of the map's receivers from the ball, in radii.
pub const FAR: f64 = 1e20;

/// Most bilinear taps along each side of a map pixel's footprint (the
/// antialiasing, see [`unwrap`]).
pub const MAX_TAPS: u32 = 8;

/// Fails, naming `what`, unless `image` has `camera`'s size and only
/// finite samples.
pub(crate) fn check_photo(image: &Image, camera: &Camera, what: &str) -> Result<()> {
    if (image.width, image.height) != (camera.width, camera.height) {
        return Err(Error::InvalidInput(format!(
            "{what}: the image is {} x {} but its camera {} x {}",
            image.width, image.height, camera.width, camera.height
        )));
    }
    image.check_finite(what)
}

/// One photo of the ball: its pixels, its camera (with its orientation in
/// the map's frame) and the ball's silhouette in it.
#[derive(Debug, Clone, Copy)]
pub struct Photo<'a> {
    /// The photo, linear RGB or RGBA (alpha is not used).
    pub image: &'a Image,
    /// Its camera; `width` and `height` are the photo's.
    pub camera: Camera,
    /// The ball's outline in it.
    pub ball: Silhouette,
}

/// What [`unwrap`] made.
#[derive(Debug, Clone, PartialEq)]
pub struct Unwrapped {
    /// The RGBA environment map.
    pub map: Image,
    /// The backend that solved: [`Backend::Gpu`] or [`Backend::Cpu`].
    pub backend: Backend,
    /// The GPU adapter, for the GPU.
    pub adapter: Option<String>,
}

/// A photo ready to solve: the ball, its grid and its light.
struct Prepared<'a> {
    photo: &'a Photo<'a>,
    grid: Grid,
    light: BandLight,
}

impl<'a> Prepared<'a> {
    fn new(photo: &'a Photo<'a>, size: [u32; 2], index: usize) -> Result<Prepared<'a>> {
        let name = |e: Error| match e {
            Error::InvalidInput(m) => Error::InvalidInput(format!("photo {}: {m}", index + 1)),
            e => e,
        };
        let camera = photo.camera;
        check_photo(photo.image, &camera, &format!("photo {}", index + 1))?;
        let view = photo.ball.view(&camera).map_err(name)?;
        let sphere = view.sphere()?;
        let setup = Setup::new(sphere, Light::Point(DVec3::ZERO))?;
        // The map's axes in the camera's frame.
        let to_camera = camera.rotation.transpose();
        let grid = Grid::environment(
            sphere.centre,
            FAR,
            to_camera * DVec3::Y,
            to_camera * DVec3::NEG_Z,
            size,
            &sphere,
        );
        let light = BandLight {
            light: setup.local_light()?,
            sphere,
            intensity: 1.0,
        };
        Ok(Prepared { photo, grid, light })
    }

    /// The photo point of every pixel of map rows `rows` whose direction
    /// the ball reflects into the camera (`None` in the blind cone), row by
    /// row from the left. The grid's longitude runs the other way round
    /// from the map's (its +90° is up × forward), so map column i is grid
    /// column W − 1 − i.
    fn photo_points(
        &self,
        solver: &mut dyn BandSolver,
        rows: std::ops::Range<u32>,
    ) -> Result<Vec<Option<DVec2>>> {
        let band = self.grid.band(rows);
        let wanted = Wanted {
            normal: true,
            ..Default::default()
        };
        let solved = solver.solve_band(&band, &self.light, wanted)?;
        let w = band.width as usize;
        let centre = self.light.sphere.centre;
        let camera = &self.photo.camera;
        Ok((0..band.len())
            .map(|k| {
                let (row, col) = (k / w, k % w);
                let g = row * w + (w - 1 - col);
                (solved.status[g] == Status::Lit)
                    .then(|| camera.project(centre + solved.normal[g]))
                    .flatten()
            })
            .collect())
    }
}

/// Unwraps photos of one mirrored ball into an equirectangular RGBA map of
/// `size` = [W, H] (see [`crate::probe`] for the conventions).
///
/// For every map pixel and photo, the reflection point is solved on
/// `backend` (the f32 kernel on `gpu`, or the f64 reference on the CPU;
/// [`Backend::Auto`] takes the GPU when `gpu` is given), projected into the
/// photo and sampled there:
///
/// * **Sampling.** The photo points of the pixel's neighbours give its
///   footprint in the photo, a parallelogram (the map's local Jacobian).
///   Where it is at most a photo pixel across, one bilinear tap at the
///   point; where it is wider, an n × m grid of bilinear taps spread over
///   it (n, m = the footprint's sides in photo pixels, rounded up, at most
///   [`MAX_TAPS`]) averaged: a box filter over the footprint.
/// * **Alpha.** A = 1 where the ball reflects the direction into the
///   camera and the point lies on the photo (0 ≤ u ≤ W, 0 ≤ v ≤ H); else
///   the pixel is (0, 0, 0, 0): in the blind cone behind the ball, and
///   where the point falls outside the photo.
/// * **Several photos** (each with its camera's orientation) are merged:
///   each photo's sample is weighted by its stretch, the area of the
///   pixel's footprint in that photo (how many of its pixels see the
///   direction), which falls to 0 at the rim of each ball, so that each
///   photo fills the others' blind cones without a seam. Exposures are
///   taken as they are: match them before merging.
///
/// Photos must be finite (a NaN or infinite sample is refused, naming the
/// pixel), and their silhouettes usable ([`Silhouette::check`]).
///
/// ```
/// use alhazen::probe::{BallView, Camera, Image, Photo};
/// use alhazen::Backend;
///
/// // A synthetic photo of a ball at 4 radii in a grey room, then back.
/// let env = Image::new(8, 4, 3, vec![0.5; 8 * 4 * 3])?;
/// let camera = Camera::new(96, 96, 170.0)?;
/// let view = BallView::on_axis(4.0)?;
/// let photo = alhazen::ball(&env, &view, &camera)?;
/// let ball = view.silhouette(&camera)?;
/// let photos = [Photo { image: &photo, camera, ball }];
/// let map = alhazen::unwrap(&photos, [32, 16], Backend::Cpu, None)?.map;
/// // Straight behind the ball (the map's centre) is the blind cone.
/// assert_eq!(map.pixel(16, 8), &[0.0, 0.0, 0.0, 0.0]);
/// assert_eq!(map.pixel(2, 8)[3], 1.0);
/// # Ok::<(), alhazen::Error>(())
/// ```
pub fn unwrap(
    photos: &[Photo<'_>],
    size: [u32; 2],
    backend: Backend,
    gpu: Option<&mut GpuSolver>,
) -> Result<Unwrapped> {
    unwrap_in(photos, size, backend, gpu, None)
}

/// [`unwrap`] with the GPU kernel's precision chosen: `Some(F32)` the f32
/// kernel, `Some(F64)` the f64 end-to-end kernel (which needs the
/// adapter's `SHADER_F64`, else [`Error::MissingFeature`]), `None` the
/// f64 kernel where the adapter has `SHADER_F64` and the f32 one
/// elsewhere, as [`unwrap`] does. The CPU is f64 in any case.
///
/// The f32 kernel's normals carry its rounding, about 1e-7 rad, which
/// moves a photo point by up to 1e-7 ball radii: invisible in the middle
/// of the ball, but at its rim, where a photo pixel spans a wide arc of
/// directions, up to 2e-5 in value on a direction-coded photo (measured
/// in `tests/unwrap.rs`). The f64 kernel's map equalled the CPU's there.
///
/// ```
/// use alhazen::probe::{BallView, Camera, Image, Photo, unwrap_in};
/// use alhazen::{Backend, Precision};
/// let env = Image::new(8, 4, 3, vec![0.5; 96])?;
/// let camera = Camera::new(64, 64, 110.0)?;
/// let view = BallView::on_axis(4.0)?;
/// let image = alhazen::ball(&env, &view, &camera)?;
/// let photos = [Photo { image: &image, camera, ball: view.silhouette(&camera)? }];
/// let cpu = unwrap_in(&photos, [16, 8], Backend::Cpu, None, Some(Precision::F32))?;
/// assert_eq!(cpu.backend, Backend::Cpu);
/// # Ok::<(), alhazen::Error>(())
/// ```
pub fn unwrap_in(
    photos: &[Photo<'_>],
    size: [u32; 2],
    backend: Backend,
    gpu: Option<&mut GpuSolver>,
    precision: Option<Precision>,
) -> Result<Unwrapped> {
    check_size("map size", size)?;
    if photos.is_empty() {
        return Err(Error::InvalidInput(
            "unwrap needs at least one photo".into(),
        ));
    }
    let prepared: Vec<Prepared> = photos
        .iter()
        .enumerate()
        .map(|(k, p)| Prepared::new(p, size, k))
        .collect::<Result<_>>()?;
    let mut solver: Box<dyn BandSolver + '_> = match (backend, gpu) {
        (Backend::Gpu | Backend::Auto, Some(gpu)) => {
            let precision = precision.unwrap_or(if gpu.context.has_f64() {
                Precision::F64
            } else {
                Precision::F32
            });
            if precision == Precision::F64 && !gpu.context.has_f64() {
                return Err(Error::MissingFeature(format!(
                    "SHADER_F64, which the f64 kernel needs ({})",
                    gpu.context.describe()
                )));
            }
            Box::new(GpuBands::new(gpu, Solver::default()).with_precision(precision))
        }
        (Backend::Gpu, None) => {
            return Err(Error::NoAdapter {
                backend: "GPU".into(),
            });
        }
        (_, _) => Box::new(CpuBands::at(Precision::F64)),
    };
    let [w, h] = size;
    let mut data = vec![0.0f32; w as usize * h as usize * 4];
    let rows_per_band = prepared[0].grid.rows_per_band(BAND_RECEIVERS);
    for first in (0..h).step_by(rows_per_band as usize) {
        let last = (first + rows_per_band).min(h);
        // One row more on each side, for the footprints of the edge rows.
        let (lo, hi) = (first.saturating_sub(1), (last + 1).min(h));
        let points = prepared
            .iter()
            .map(|p| p.photo_points(&mut *solver, lo..hi))
            .collect::<Result<Vec<_>>>()?;
        let out = &mut data[first as usize * w as usize * 4..last as usize * w as usize * 4];
        out.par_chunks_mut(w as usize * 4)
            .enumerate()
            .for_each(|(r, row)| {
                let j = first as usize + r;
                let at = Rows {
                    lo: lo as usize,
                    hi: hi as usize,
                    width: w as usize,
                };
                for (i, pixel) in row.chunks_mut(4).enumerate() {
                    let samples = prepared
                        .iter()
                        .zip(&points)
                        .filter_map(|(p, pts)| sample(p.photo, pts, &at, i, j));
                    pixel.copy_from_slice(&merge(samples, prepared.len()));
                }
            });
    }
    Ok(Unwrapped {
        map: Image::new(w, h, 4, data)?,
        backend: solver.backend(),
        adapter: solver.adapter(),
    })
}

/// The solved rows `lo..hi` of a map `width` wide.
struct Rows {
    lo: usize,
    hi: usize,
    width: usize,
}

impl Rows {
    /// The photo point of map pixel (`i`, `j`), if solved and seen.
    fn get(&self, points: &[Option<DVec2>], i: usize, j: usize) -> Option<DVec2> {
        (self.lo..self.hi)
            .contains(&j)
            .then(|| points[(j - self.lo) * self.width + i])
            .flatten()
    }
}

/// One photo's sample of a map pixel: its colour and its weight (the
/// footprint's area in photo pixels; 0 where it is unknown).
struct Sample {
    rgb: [f64; 3],
    weight: f64,
}

/// The half-difference of the neighbours' points, or the one-sided
/// difference where only one neighbour is seen.
fn difference(before: Option<DVec2>, at: DVec2, after: Option<DVec2>) -> Option<DVec2> {
    match (before, after) {
        (Some(b), Some(a)) => Some((a - b) / 2.0),
        (Some(b), None) => Some(at - b),
        (None, Some(a)) => Some(a - at),
        (None, None) => None,
    }
}

/// Photo `photo`'s sample of map pixel (`i`, `j`), or `None` where the
/// photo does not show its direction.
fn sample(
    photo: &Photo,
    points: &[Option<DVec2>],
    at: &Rows,
    i: usize,
    j: usize,
) -> Option<Sample> {
    let p = at.get(points, i, j)?;
    if !photo.camera.contains(p) {
        return None;
    }
    let w = at.width;
    let across = difference(
        at.get(points, (i + w - 1) % w, j),
        p,
        at.get(points, (i + 1) % w, j),
    );
    let down = difference(
        j.checked_sub(1).and_then(|up| at.get(points, i, up)),
        p,
        at.get(points, i, j + 1),
    );
    let taps = |d: Option<DVec2>| d.map_or(1, |d| (d.length().ceil() as u32).clamp(1, MAX_TAPS));
    let (n, m) = (taps(across), taps(down));
    let (du, dv) = (across.unwrap_or(DVec2::ZERO), down.unwrap_or(DVec2::ZERO));
    let image = photo.image;
    let mut rgb = [0.0; 3];
    for b in 0..m {
        for a in 0..n {
            let s = (f64::from(a) + 0.5) / f64::from(n) - 0.5;
            let t = (f64::from(b) + 0.5) / f64::from(m) - 0.5;
            let q = p + s * du + t * dv;
            // Image coordinates to pixel indices: centres at i + 0.5.
            let c = image.bilinear_clamped(q.x - 0.5, q.y - 0.5);
            for k in 0..3 {
                rgb[k] += c[k];
            }
        }
    }
    let count = f64::from(n * m);
    let weight = match (across, down) {
        (Some(a), Some(d)) => a.perp_dot(d).abs(),
        _ => 0.0,
    };
    Some(Sample {
        rgb: rgb.map(|c| c / count),
        weight,
    })
}

/// One map pixel from the samples of the photos that see it: RGBA, alpha
/// 1 if any does. One photo's sample is taken as it is; several are
/// weighted by their stretch (or averaged where no weight is known).
fn merge(samples: impl Iterator<Item = Sample>, photos: usize) -> [f32; 4] {
    let (mut wsum, mut wrgb, mut plain, mut count) = (0.0, [0.0; 3], [0.0; 3], 0usize);
    for s in samples {
        if photos == 1 {
            return [s.rgb[0] as f32, s.rgb[1] as f32, s.rgb[2] as f32, 1.0];
        }
        wsum += s.weight;
        count += 1;
        for k in 0..3 {
            wrgb[k] += s.weight * s.rgb[k];
            plain[k] += s.rgb[k];
        }
    }
    if count == 0 {
        return [0.0; 4];
    }
    let rgb: [f64; 3] = if wsum > 0.0 {
        wrgb.map(|c| c / wsum)
    } else {
        plain.map(|c| c / count as f64)
    };
    [rgb[0] as f32, rgb[1] as f32, rgb[2] as f32, 1.0]
}
