//! The mirror-ball unwrap: the round trip through `alhazen::ball` (the
//! issue's bounds), the GPU against the CPU, the two-shot merge, the
//! silhouette finder, and inputs that must be refused.

mod common;

use alhazen::eval::probe::{decode, direction_coded, round_trip};
use alhazen::glam::DVec3;
use alhazen::probe::{
    BallView, Camera, Image, Photo, Silhouette, detect, map_direction, rotation_from_angles,
    unwrap_in,
};
use alhazen::{Backend, ErrorCategory, Precision};

/// The round trip at the size: 2048² photos at D = 4 and 10,
/// unwrapped on the GPU into 2048 × 1024 maps. Every seen pixel more than
/// 3 px inside the rim decodes to its own direction within 5e-4 rad at the
/// 99th percentile and 1e-5 at the median (the environment is 2048 × 1024
/// here, 4096 × 2048 in the table of docs/unwrap.md); the blind cone is A = 0 and
/// the rest A = 1; the orthographic unwrap is off by degrees.
#[test]
fn round_trip_at_2048_on_the_gpu_meets_the_bounds() {
    let Some(mut gpu) = common::gpu("round_trip_at_2048_on_the_gpu_meets_the_bounds") else {
        return;
    };
    let env = direction_coded([2048, 1024]);
    for (distance, ortho_median_deg) in [(4.0, 5.0), (10.0, 2.0)] {
        let r = round_trip(
            &env,
            distance,
            2048,
            [2048, 1024],
            Backend::Gpu,
            Some(&mut gpu),
        )
        .unwrap();
        eprintln!("{r:?}");
        assert!(r.exact.count > 1_000_000, "{r:?}");
        assert!(r.exact.p99 <= 5e-4, "D = {distance}: p99 {}", r.exact.p99);
        assert!(
            r.exact.median <= 1e-5,
            "D = {distance}: median {}",
            r.exact.median
        );
        assert_eq!(r.seen_in_blind_cone, 0, "D = {distance}");
        assert_eq!(r.unseen_outside, 0, "D = {distance}");
        assert!(
            r.orthographic.median.to_degrees() > ortho_median_deg,
            "D = {distance}: orthographic median {}°",
            r.orthographic.median.to_degrees()
        );
    }
}

/// The round trip on the CPU (f64), which runs without a GPU too, at a
/// size a debug build does in seconds: 512² photos into 512 × 256 maps.
/// Bilinear sampling of a coarser photo gives larger errors than at 2048;
/// the bounds sit at the measured level with a margin.
#[test]
fn round_trip_at_512_on_the_cpu_meets_its_bounds() {
    let env = direction_coded([1024, 512]);
    let r = round_trip(&env, 4.0, 512, [512, 256], Backend::Cpu, None).unwrap();
    eprintln!("{r:?}");
    assert_eq!(r.backend, Backend::Cpu);
    assert!(r.exact.p99 <= P99_512, "p99 {}", r.exact.p99);
    assert!(r.exact.median <= MEDIAN_512, "median {}", r.exact.median);
    assert_eq!((r.seen_in_blind_cone, r.unseen_outside), (0, 0));
}

/// Measured 6.4e-4 at D = 4 (7.1e-4 at D = 10).
const P99_512: f64 = 1.5e-3;
/// Measured 2.1e-5 at D = 4 (2.0e-5 at D = 10).
const MEDIAN_512: f64 = 5e-5;

/// A small photo and map for the comparisons below.
fn small_photo(distance: f64, side: u32) -> (Image, Camera, Silhouette) {
    let env = direction_coded([1024, 512]);
    let view = BallView::on_axis(distance).unwrap();
    let camera = Camera::new(side, side, 0.45 * side as f64 / view.angular_radius.tan()).unwrap();
    let photo = alhazen::ball(&env, &view, &camera).unwrap();
    let ball = view.silhouette(&camera).unwrap();
    (photo, camera, ball)
}

/// The largest difference in value between two maps where both have
/// A = 1, and the pixels whose A differs.
fn map_difference(a: &Image, b: &Image) -> (f32, usize, usize) {
    let (mut worst, mut alpha_differs, mut seen) = (0.0f32, 0, 0);
    for (p, q) in a.data.chunks(4).zip(b.data.chunks(4)) {
        if p[3] != q[3] {
            alpha_differs += 1;
            continue;
        }
        seen += usize::from(p[3] == 1.0);
        for k in 0..4 {
            worst = worst.max((p[k] - q[k]).abs());
        }
    }
    (worst, alpha_differs, seen)
}

/// The GPU's map against the CPU's (f64): with the f64 kernel (what
/// `unwrap` runs where the adapter has SHADER_F64, as lavapipe does)
/// within 1e-5 in value everywhere; with the f32 kernel within its own
/// bound, set by its normals' rounding at the rim of the ball (measured
/// 1.7e-5 on this direction-coded photo).
#[test]
fn the_gpu_and_the_cpu_give_the_same_map() {
    let Some(mut gpu) = common::gpu("the_gpu_and_the_cpu_give_the_same_map") else {
        return;
    };
    let (image, camera, ball) = small_photo(4.0, 256);
    let photos = [Photo {
        image: &image,
        camera,
        ball,
    }];
    let size = [384, 192];
    let c = alhazen::unwrap(&photos, size, Backend::Cpu, None).unwrap();
    assert_eq!(c.backend, Backend::Cpu);
    for (precision, bound) in [(None, 1e-5), (Some(Precision::F32), 4e-5)] {
        let g = unwrap_in(&photos, size, Backend::Gpu, Some(&mut gpu), precision).unwrap();
        assert_eq!(g.backend, Backend::Gpu);
        let (worst, alpha_differs, seen) = map_difference(&g.map, &c.map);
        eprintln!(
            "GPU ({precision:?}) against CPU: largest difference {worst:e}, alpha differs at {alpha_differs}"
        );
        assert!(seen > 40_000, "{seen}");
        assert_eq!(alpha_differs, 0, "{precision:?}");
        assert!(worst <= bound, "{precision:?}: {worst}");
    }
}

/// Two shots 90° apart: each fills the other's blind cone, so no pixel is
/// left unseen outside the intersection of the two cones (here empty),
/// and the merged map still decodes to its own directions.
#[test]
fn two_shots_ninety_degrees_apart_fill_each_others_blind_cone() {
    let env = direction_coded([1024, 512]);
    let view = BallView::on_axis(4.0).unwrap();
    let side = 320;
    let focal = 0.45 * side as f64 / view.angular_radius.tan();
    let cameras = [0.0, 90.0].map(|yaw| {
        Camera::new(side, side, focal)
            .unwrap()
            .with_rotation(rotation_from_angles(yaw, 0.0, 0.0).unwrap())
    });
    let images: Vec<Image> = cameras
        .iter()
        .map(|c| alhazen::ball(&env, &view, c).unwrap())
        .collect();
    let ball = view.silhouette(&cameras[0]).unwrap();
    let photos: Vec<Photo> = images
        .iter()
        .zip(cameras)
        .map(|(image, camera)| Photo {
            image,
            camera,
            ball,
        })
        .collect();
    let size = [256, 128];
    let merged = alhazen::unwrap(&photos, size, Backend::Cpu, None)
        .unwrap()
        .map;
    let one = alhazen::unwrap(&photos[..1], size, Backend::Cpu, None)
        .unwrap()
        .map;
    // The cones' axes in the map's frame: each camera's view direction.
    let axes = cameras.map(|c| c.rotation * DVec3::NEG_Z);
    let alpha = view.angular_radius;
    let (mut unseen_outside, mut in_cone_one, mut filled, mut worst) = (0, 0, 0, 0.0f64);
    for j in 0..size[1] {
        for i in 0..size[0] {
            let d = map_direction(size, i, j);
            let inside = axes.map(|a| d.angle_between(a) < alpha);
            let px = merged.pixel(i, j);
            if px[3] == 0.0 && !(inside[0] && inside[1]) {
                unseen_outside += 1;
            }
            if inside[0] {
                in_cone_one += 1;
                assert_eq!(
                    one.pixel(i, j)[3],
                    0.0,
                    "the first photo alone misses its cone"
                );
                if px[3] == 1.0 {
                    filled += 1;
                    worst = worst.max(decode(px).angle_between(d));
                }
            }
        }
    }
    assert_eq!(unseen_outside, 0);
    assert!(
        in_cone_one > 100 && filled == in_cone_one,
        "{filled} of {in_cone_one}"
    );
    assert!(worst < 2e-3, "{worst}");
}

#[test]
fn the_silhouette_is_found_within_a_tenth_of_a_pixel() {
    let env = direction_coded([1024, 512]);
    for (distance, w, h, fill) in [
        (4.0, 640, 480, 0.4),
        (10.0, 800, 600, 0.3),
        (3.0, 500, 500, 0.47),
    ] {
        let view = BallView::on_axis(distance).unwrap();
        let camera = Camera::new(w, h, fill * h as f64 / view.angular_radius.tan()).unwrap();
        let photo = alhazen::ball(&env, &view, &camera).unwrap();
        let exact = view.silhouette(&camera).unwrap();
        let found = detect(&photo).unwrap();
        let off = (found.silhouette.centre() - exact.centre()).length();
        let dr = (found.silhouette.major() - exact.major()).abs();
        eprintln!("D = {distance}: centre off by {off:.4} px, radius by {dr:.4} px, {found:?}");
        // The issue asks for 0.5 px; measured under 0.05.
        assert!(off < 0.1 && dr < 0.1, "D = {distance}: {off} {dr}");
    }
    // A photo with no ball in it.
    let blank = Image::zeros(64, 64, 3).unwrap();
    assert_eq!(detect(&blank).unwrap_err().category(), ErrorCategory::Input);
}

#[test]
fn bad_photos_and_balls_are_refused_naming_what_is_wrong() {
    let (mut image, camera, ball) = small_photo(4.0, 64);
    let unwrap = |image: &Image, camera: Camera, ball: Silhouette| {
        let photos = [Photo {
            image,
            camera,
            ball,
        }];
        alhazen::unwrap(&photos, [32, 16], Backend::Cpu, None)
            .map(|_| ())
            .unwrap_err()
            .to_string()
    };
    let circle = |cx: f64, cy: f64, r: f64| Silhouette::Circle {
        centre: [cx, cy],
        radius: r,
    };
    assert!(unwrap(&image, camera, circle(200.0, 32.0, 10.0)).contains("outside"));
    assert!(unwrap(&image, camera, circle(32.0, 32.0, 0.0)).contains("> 0"));
    assert!(unwrap(&image, camera, circle(32.0, 32.0, 40.0)).contains("larger than"));
    assert!(
        Camera::new(64, 64, 0.0)
            .unwrap_err()
            .to_string()
            .contains("focal")
    );
    assert!(Camera::new(64, 64, -5.0).is_err());
    assert!(Camera::from_fov(64, 64, 180.0).is_err());
    let other = Camera::new(32, 64, 100.0).unwrap();
    assert!(unwrap(&image, other, ball).contains("32 x 64"));
    image.data[(10 * 64 + 20) * 4 + 1] = f32::NAN;
    let e = unwrap(&image, camera, ball);
    assert!(e.contains("pixel (20, 10)") && e.contains("NaN"), "{e}");
}
