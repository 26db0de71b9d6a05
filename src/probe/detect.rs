//! Finding the ball in a photo ([`detect`]): edge points where the
//! brightness changes most steeply, to a fraction of a pixel, then a
//! robust circle through them (RANSAC on the points whose gradient points
//! away from the centre, then a least-squares fit to the inliers).

use glam::DVec2;

use crate::error::{Error, Result};
use crate::math::rng::SplitMix64;
use crate::probe::image::Image;
use crate::probe::silhouette::Silhouette;

/// What [`detect`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detected {
    /// The ball's outline, a circle.
    pub silhouette: Silhouette,
    /// Edge points on it (within [`INLIER_PX`]).
    pub inliers: usize,
    /// Their RMS distance from the circle, in pixels.
    pub rms: f64,
}

/// Edge points within this many pixels of a circle count as on it.
pub const INLIER_PX: f64 = 1.0;

/// RANSAC draws.
const DRAWS: usize = 400;

/// Smallest radius searched, in pixels.
const MIN_RADIUS: f64 = 8.0;

/// An edge point: where, and the unit direction of the brightness gradient.
#[derive(Debug, Clone, Copy)]
struct Edge {
    at: DVec2,
    normal: DVec2,
}

/// Brightness, compressed so that one very bright highlight does not set
/// the threshold for the whole photo.
fn brightness(image: &Image) -> Vec<f64> {
    let c = image.channels as usize;
    image
        .data
        .chunks(c)
        .map(|p| {
            let l = (f64::from(p[0]) + f64::from(p[1]) + f64::from(p[2])) / 3.0;
            let l = l.max(0.0);
            l / (1.0 + l)
        })
        .collect()
}

/// Edge points of `image`: Sobel gradient maxima along the gradient, at
/// least a fifth of the strongest gradients, placed to a fraction of a
/// pixel by a parabola through the magnitudes across the edge. Positions
/// are image coordinates (pixel centres at i + 0.5).
fn edges(image: &Image) -> Vec<Edge> {
    let (w, h) = (image.width as usize, image.height as usize);
    let l = brightness(image);
    let at = |x: usize, y: usize| l[y * w + x];
    let mut grad = vec![DVec2::ZERO; w * h];
    for y in 1..h.saturating_sub(1) {
        for x in 1..w - 1 {
            let gx = (at(x + 1, y - 1) + 2.0 * at(x + 1, y) + at(x + 1, y + 1))
                - (at(x - 1, y - 1) + 2.0 * at(x - 1, y) + at(x - 1, y + 1));
            let gy = (at(x - 1, y + 1) + 2.0 * at(x, y + 1) + at(x + 1, y + 1))
                - (at(x - 1, y - 1) + 2.0 * at(x, y - 1) + at(x + 1, y - 1));
            grad[y * w + x] = DVec2::new(gx, gy);
        }
    }
    let mag: Vec<f64> = grad.iter().map(|g| g.length()).collect();
    let strongest = mag.iter().copied().fold(0.0, f64::max);
    let threshold = 0.2 * strongest;
    let mut found = Vec::new();
    if strongest == 0.0 {
        return found;
    }
    for y in 2..h.saturating_sub(2) {
        for x in 2..w - 2 {
            let m = mag[y * w + x];
            if m < threshold {
                continue;
            }
            let n = grad[y * w + x] / m;
            // The neighbour across the edge, on the 8-neighbourhood.
            let (sx, sy) = (n.x.round() as isize, n.y.round() as isize);
            let (xa, ya) = ((x as isize + sx) as usize, (y as isize + sy) as usize);
            let (xb, yb) = ((x as isize - sx) as usize, (y as isize - sy) as usize);
            let (ma, mb) = (mag[ya * w + xa], mag[yb * w + xb]);
            if m < ma || m <= mb {
                continue;
            }
            let curvature = ma - 2.0 * m + mb;
            let t = if curvature < 0.0 {
                (0.5 * (mb - ma) / curvature).clamp(-0.5, 0.5)
            } else {
                0.0
            };
            let step = DVec2::new(sx as f64, sy as f64);
            found.push(Edge {
                at: DVec2::new(x as f64 + 0.5, y as f64 + 0.5) + t * step,
                normal: n,
            });
        }
    }
    found
}

/// The circle through three points, if they are not collinear.
fn circle_through(a: DVec2, b: DVec2, c: DVec2) -> Option<(DVec2, f64)> {
    let (ab, ac) = (b - a, c - a);
    let d = 2.0 * ab.perp_dot(ac);
    if d.abs() < 1e-9 {
        return None;
    }
    let (s, t) = (ab.length_squared(), ac.length_squared());
    let centre = a + DVec2::new(ac.y * s - ab.y * t, ab.x * t - ac.x * s) / d;
    Some((centre, (centre - a).length()))
}

/// True when `e` lies on the circle and its gradient is radial.
fn fits(e: &Edge, centre: DVec2, r: f64) -> bool {
    let d = e.at - centre;
    let len = d.length();
    (len - r).abs() <= INLIER_PX && len > 0.0 && e.normal.dot(d / len).abs() > 0.9
}

/// The least-squares circle (Gauss-Newton on the geometric distance) of
/// `points`, from `centre`, `r`.
fn refine(points: &[DVec2], mut centre: DVec2, mut r: f64) -> (DVec2, f64) {
    for _ in 0..10 {
        // Normal equations of the residuals |p − c| − r in (cx, cy, r).
        let mut a = [[0.0f64; 3]; 3];
        let mut b = [0.0f64; 3];
        for &p in points {
            let d = p - centre;
            let len = d.length().max(1e-12);
            let j = [-d.x / len, -d.y / len, -1.0];
            let res = len - r;
            for i in 0..3 {
                for k in 0..3 {
                    a[i][k] += j[i] * j[k];
                }
                b[i] -= j[i] * res;
            }
        }
        let m = glam::DMat3::from_cols_array_2d(&a);
        if m.determinant().abs() < 1e-12 {
            break;
        }
        let step = m.inverse() * glam::DVec3::from_array(b);
        centre += DVec2::new(step.x, step.y);
        r += step.z;
        if step.length() < 1e-9 {
            break;
        }
    }
    (centre, r)
}

/// Finds the ball in `image`: the circle through the most edge points
/// whose brightness gradient is radial, fitted to them by least squares.
/// On the photos of [`crate::ball`] it is within a few hundredths of a
/// pixel. It fits a circle: off the optical axis, where the outline is an
/// ellipse, give the ellipse instead. Fails when no circle of at least 8
/// pixels carries enough edge points.
///
/// ```
/// use alhazen::probe::{BallView, Camera, Image, detect};
/// let env = Image::new(8, 4, 3, (0..96).map(|v| 0.2 + (v % 7) as f32 / 10.0).collect())?;
/// let camera = Camera::new(160, 120, 300.0)?;
/// let view = alhazen::probe::BallView::on_axis(5.0)?;
/// let photo = alhazen::ball(&env, &view, &camera)?;
/// let found = detect(&photo)?;
/// let exact = view.silhouette(&camera)?;
/// assert!((found.silhouette.centre() - exact.centre()).length() < 0.5);
/// assert!((found.silhouette.major() - exact.major()).abs() < 0.5);
/// # Ok::<(), alhazen::Error>(())
/// ```
pub fn detect(image: &Image) -> Result<Detected> {
    image.check_finite("photo")?;
    let edges = edges(image);
    let none = || {
        Error::InvalidInput(format!(
            "no ball found in the {} x {} photo ({} edge points); give its silhouette instead",
            image.width,
            image.height,
            edges.len()
        ))
    };
    if edges.len() < 3 {
        return Err(none());
    }
    let largest = f64::from(image.width.max(image.height)) / 2.0;
    let mut rng = SplitMix64(0x5eed_ba11);
    let mut best: Option<(usize, DVec2, f64)> = None;
    for _ in 0..DRAWS {
        let pick = |rng: &mut SplitMix64| edges[(rng.next_u64() % edges.len() as u64) as usize];
        let (a, b, c) = (pick(&mut rng), pick(&mut rng), pick(&mut rng));
        let Some((centre, r)) = circle_through(a.at, b.at, c.at) else {
            continue;
        };
        if !(MIN_RADIUS..=largest).contains(&r) || ![a, b, c].iter().all(|e| fits(e, centre, r)) {
            continue;
        }
        let count = edges.iter().filter(|e| fits(e, centre, r)).count();
        if best.is_none_or(|(n, _, _)| count > n) {
            best = Some((count, centre, r));
        }
    }
    let (_, mut centre, mut r) = best.ok_or_else(none)?;
    let mut inliers = Vec::new();
    for _ in 0..3 {
        inliers = edges
            .iter()
            .filter(|e| fits(e, centre, r))
            .map(|e| e.at)
            .collect();
        (centre, r) = refine(&inliers, centre, r);
    }
    // Enough of the circumference must be there: a third of it.
    if (inliers.len() as f64) < std::f64::consts::TAU * r / 3.0 {
        return Err(none());
    }
    let rms = (inliers
        .iter()
        .map(|p| ((*p - centre).length() - r).powi(2))
        .sum::<f64>()
        / inliers.len() as f64)
        .sqrt();
    Ok(Detected {
        silhouette: Silhouette::Circle {
            centre: centre.to_array(),
            radius: r,
        },
        inliers: inliers.len(),
        rms,
    })
}
