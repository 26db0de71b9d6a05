//! `alhazen unwrap` and `alhazen ball`: their arguments and wording; the
//! work is `alhazen::unwrap` and `alhazen::ball`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use glam::DVec3;

use alhazen::Error;
use alhazen::probe::{
    BallView, Camera, Image, ImageFormat, Photo, Silhouette, default_map_size, detect, read_image,
    rotation_from_angles, rotation_from_up, write_image,
};

use crate::{BackendArg, LIVE, open_gpu, parse_numbers, parse_resolution, parse_vec3};

/// The camera of each photo: one focal length or field of view for all,
/// or one per photo; and its orientation in the map's frame.
#[derive(Debug, clap::Args)]
pub struct CameraFlags {
    /// Focal length in pixels (one for all photos, or one per photo).
    #[arg(
        long,
        value_delimiter = ',',
        allow_negative_numbers = true,
        conflicts_with = "fov",
        required_unless_present = "fov"
    )]
    focal: Vec<f64>,
    /// Horizontal field of view in degrees, f = (W/2)/tan(fov/2) (one, or one per photo).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    fov: Vec<f64>,
    /// Yaw of the camera in the map's frame, degrees, + turns left (none, or one per photo).
    #[arg(long, allow_hyphen_values = true)]
    yaw: Vec<f64>,
    /// Pitch of the camera in degrees, + up (none, or one per photo).
    #[arg(long, allow_hyphen_values = true)]
    pitch: Vec<f64>,
    /// Roll of the camera in degrees, + counter-clockwise (none, or one per photo).
    #[arg(long, allow_hyphen_values = true)]
    roll: Vec<f64>,
    /// The map's up direction X,Y,Z in the camera's frame, instead of
    /// yaw/pitch/roll (none, or one per photo).
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true, conflicts_with_all = ["yaw", "pitch", "roll"])]
    up: Vec<DVec3>,
}

/// The `k`-th of `values` given once for all of `n` photos or once per
/// photo; `default` when none is given.
fn per_photo<T: Copy>(
    flag: &str,
    values: &[T],
    n: usize,
    k: usize,
    default: T,
) -> anyhow::Result<T> {
    match values.len() {
        0 => Ok(default),
        1 => Ok(values[0]),
        m if m == n => Ok(values[k]),
        m => Err(Error::InvalidInput(format!(
            "{flag} is given {m} times for {n} photos: give it once for all, or once per photo"
        ))
        .into()),
    }
}

impl CameraFlags {
    /// The camera of photo `k` of `n`, `width × height` pixels.
    fn camera(&self, k: usize, n: usize, (width, height): (u32, u32)) -> anyhow::Result<Camera> {
        let camera = if self.focal.is_empty() {
            let fov = per_photo("--fov", &self.fov, n, k, f64::NAN)?;
            Camera::from_fov(width, height, fov).context("--fov")?
        } else {
            let focal = per_photo("--focal", &self.focal, n, k, f64::NAN)?;
            Camera::new(width, height, focal).context("--focal")?
        };
        let rotation = if self.up.is_empty() {
            rotation_from_angles(
                per_photo("--yaw", &self.yaw, n, k, 0.0)?,
                per_photo("--pitch", &self.pitch, n, k, 0.0)?,
                per_photo("--roll", &self.roll, n, k, 0.0)?,
            )?
        } else {
            rotation_from_up(per_photo("--up", &self.up, n, k, DVec3::Y)?).context("--up")?
        };
        Ok(camera.with_rotation(rotation))
    }

    /// The orientation, for a check that no flag is given more often
    /// than there are photos.
    fn check_counts(&self, n: usize) -> anyhow::Result<()> {
        for k in 0..n {
            per_photo("--focal", &self.focal, n, k, 0.0)?;
            per_photo("--fov", &self.fov, n, k, 0.0)?;
            per_photo("--yaw", &self.yaw, n, k, 0.0)?;
            per_photo("--pitch", &self.pitch, n, k, 0.0)?;
            per_photo("--roll", &self.roll, n, k, 0.0)?;
            per_photo("--up", &self.up, n, k, DVec3::Y)?;
        }
        Ok(())
    }
}

#[derive(Debug, clap::Args)]
pub struct UnwrapArgs {
    /// Photos of one mirrored ball (EXR or .hdr, linear; PNG, JPEG or TIFF, sRGB).
    #[arg(required = true)]
    photos: Vec<PathBuf>,
    /// The ball's silhouette as a circle CX,CY,R in pixels (once per photo).
    #[arg(long, value_parser = parse_numbers::<3>, allow_hyphen_values = true, conflicts_with_all = ["ellipse", "detect"])]
    ball: Vec<[f64; 3]>,
    /// The silhouette as an ellipse CX,CY,A,B,ANGLE_DEG: semi-axes A (along
    /// ANGLE, degrees from +u towards +v) and B, in pixels (once per photo).
    #[arg(long, value_parser = parse_numbers::<5>, allow_hyphen_values = true, conflicts_with = "detect")]
    ellipse: Vec<[f64; 5]>,
    /// Find the silhouette in each photo (edges and a robust circle fit) and print it.
    #[arg(long, required_unless_present_any = ["ball", "ellipse"])]
    detect: bool,
    #[command(flatten)]
    camera: CameraFlags,
    /// Output map: .exr (RGBA, 32-bit float) or .hdr (RGB).
    #[arg(long)]
    out: PathBuf,
    /// Map size WexHe; default 2:1, the power of two nearest π times the ball's radius.
    #[arg(long, value_parser = parse_resolution)]
    size: Option<[u32; 2]>,
    /// Also write a tone-mapped PNG of the map (sRGB, clamped to [0, 1]).
    #[arg(long)]
    preview: Option<PathBuf>,
    /// Where to solve.
    #[arg(long, value_enum, default_value_t = BackendArg::Auto)]
    backend: BackendArg,
}

#[derive(Debug, clap::Args)]
pub struct BallArgs {
    /// Equirectangular environment map (EXR or .hdr, linear; PNG, JPEG or TIFF, sRGB).
    env: PathBuf,
    /// Distance of the ball's centre from the camera, in radii (> 1), on the optical axis.
    #[arg(long)]
    distance: f64,
    #[command(flatten)]
    camera: CameraFlags,
    /// Photo size WxH.
    #[arg(long, value_parser = parse_resolution)]
    size: [u32; 2],
    /// Output photo: .exr (RGBA, 32-bit float) or .hdr (RGB).
    #[arg(long)]
    out: PathBuf,
    /// Also write a tone-mapped PNG of the photo.
    #[arg(long)]
    preview: Option<PathBuf>,
}

/// Refuses outputs that are not float maps, or that name an input, before
/// anything is read or solved.
fn check_outputs(out: &Path, preview: Option<&Path>, inputs: &[&Path]) -> anyhow::Result<()> {
    if ImageFormat::of(out)? == ImageFormat::PngPreview {
        return Err(Error::InvalidInput(format!(
            "--out {}: write the map as .exr or .hdr; a .png is a --preview",
            out.display()
        ))
        .into());
    }
    alhazen::io::refuse_overwrite(out, inputs)?;
    if let Some(p) = preview {
        if ImageFormat::of(p)? != ImageFormat::PngPreview {
            return Err(Error::InvalidInput(format!(
                "--preview {}: a preview is a .png",
                p.display()
            ))
            .into());
        }
        alhazen::io::refuse_overwrite(p, inputs)?;
    }
    Ok(())
}

/// Writes the output and its preview; prints what was written.
fn write_outputs(image: &Image, out: &Path, preview: Option<&Path>) -> anyhow::Result<()> {
    write_image(out, image, &LIVE)?;
    println!("wrote {}", out.display());
    if let Some(p) = preview {
        write_image(p, image, &LIVE)?;
        println!("wrote {}", p.display());
    }
    Ok(())
}

/// The silhouette of photo `k` of `n` from the flags, or found in it.
fn silhouette(
    args: &UnwrapArgs,
    k: usize,
    image: &Image,
    camera: &Camera,
) -> anyhow::Result<Silhouette> {
    let n = args.photos.len();
    let name = args.photos[k].display();
    if args.detect {
        let found = detect(image).with_context(|| format!("--detect in {name}"))?;
        let c = found.silhouette.centre();
        println!(
            "{name}: ball found at {:.2},{:.2} radius {:.2} px ({} edge points, RMS {:.3} px)",
            c.x,
            c.y,
            found.silhouette.major(),
            found.inliers,
            found.rms
        );
        return Ok(found.silhouette);
    }
    let count = args.ball.len().max(args.ellipse.len());
    if count != n {
        return Err(Error::InvalidInput(format!(
            "{count} silhouettes (--ball or --ellipse) for {n} photos: give one per photo"
        ))
        .into());
    }
    let s = match args.ball.get(k) {
        Some(&[cx, cy, r]) => Silhouette::Circle {
            centre: [cx, cy],
            radius: r,
        },
        None => {
            let [cx, cy, a, b, angle] = args.ellipse[k];
            Silhouette::Ellipse {
                centre: [cx, cy],
                semi_axes: [a, b],
                angle_deg: angle,
            }
        }
    };
    let flag = if args.ball.is_empty() {
        "--ellipse"
    } else {
        "--ball"
    };
    let off = s
        .mismatch(camera)
        .with_context(|| format!("{flag} for {name}"))?;
    if off > 1.0 {
        eprintln!(
            "warning: {name}: the {flag} silhouette is {off:.1} px from the exact outline of the \
             sphere it gives (off the optical axis a ball's outline is an ellipse; pass --ellipse)"
        );
    }
    Ok(s)
}

pub fn run_unwrap(args: &UnwrapArgs, verbose: bool) -> anyhow::Result<()> {
    let started = Instant::now();
    let n = args.photos.len();
    let inputs: Vec<&Path> = args.photos.iter().map(PathBuf::as_path).collect();
    check_outputs(&args.out, args.preview.as_deref(), &inputs)?;
    args.camera.check_counts(n)?;
    let mut images = Vec::with_capacity(n);
    for path in &args.photos {
        images.push(read_image(path)?);
    }
    let mut photos = Vec::with_capacity(n);
    for (k, image) in images.iter().enumerate() {
        let name = args.photos[k].display();
        image.check_finite(&name.to_string())?;
        let camera = args.camera.camera(k, n, (image.width, image.height))?;
        let ball = silhouette(args, k, image, &camera)?;
        ball.view(&camera)
            .with_context(|| format!("the ball in {name}"))?;
        photos.push(Photo {
            image,
            camera,
            ball,
        });
    }
    let size = match args.size {
        Some(s) => s,
        None => default_map_size(photos.iter().map(|p| p.ball.major()).fold(0.0, f64::max)),
    };
    let backend = args.backend.into();
    let mut gpu = open_gpu(backend, alhazen::Precision::F32, verbose)?;
    let unwrapped = alhazen::unwrap(&photos, size, backend, gpu.as_mut())?;
    let map = &unwrapped.map;
    let seen = map.data.chunks(4).filter(|p| p[3] == 1.0).count();
    println!(
        "unwrapped {n} photo{} into a {} x {} map on the {}{} in {:.2} s: {:.1} % of its pixels seen",
        if n == 1 { "" } else { "s" },
        size[0],
        size[1],
        unwrapped.backend.name(),
        unwrapped
            .adapter
            .as_deref()
            .map(|a| format!(" ({a})"))
            .unwrap_or_default(),
        started.elapsed().as_secs_f64(),
        100.0 * seen as f64 / (size[0] as f64 * size[1] as f64)
    );
    write_outputs(map, &args.out, args.preview.as_deref())
}

pub fn run_ball(args: &BallArgs) -> anyhow::Result<()> {
    check_outputs(&args.out, args.preview.as_deref(), &[&args.env])?;
    let view = BallView::on_axis(args.distance).context("--distance")?;
    let [w, h] = args.size;
    let camera = args.camera.camera(0, 1, (w, h))?;
    let env = read_image(&args.env)?;
    let photo = alhazen::ball(&env, &view, &camera)?;
    let sil = view.silhouette(&camera)?;
    let c = sil.centre();
    println!(
        "ball at {:.3},{:.3} radius {:.3} px (α = {:.3}°); unwrap with --ball {},{},{} --focal {}",
        c.x,
        c.y,
        sil.major(),
        view.angular_radius.to_degrees(),
        c.x,
        c.y,
        sil.major(),
        camera.focal
    );
    write_outputs(&photo, &args.out, args.preview.as_deref())
}
