//! The figure of docs/unwrap.md: a direction-coded environment with lines
//! every 30° of latitude and longitude, photographed on a ball at 3 radii
//! (`alhazen::ball`), then unwrapped exactly (`alhazen::unwrap`) and as the
//! common tools do (`orthographic_unwrap`). Pixels with A = 0 are drawn
//! grey.
//!
//! ```sh
//! cargo run --release --example unwrap_figure -- docs/unwrap
//! ```

use std::path::PathBuf;

use alhazen::eval::probe::direction_coded;
use alhazen::probe::{BallView, Camera, Image, Photo, orthographic_unwrap, write_image};
use alhazen::{Backend, GpuSolver};

/// The direction-coded map with dark lines every 30°.
fn gridded(size: [u32; 2]) -> Image {
    let mut env = direction_coded(size);
    let [w, h] = size;
    let step = |n: u32| n / 12;
    for j in 0..h {
        for i in 0..w {
            let on = |k: u32, n: u32| (k % step(n)) < 6;
            if on(i, w) || on(j, h * 2) {
                let p = (j as usize * w as usize + i as usize) * 3;
                env.data[p..p + 3].copy_from_slice(&[0.02, 0.02, 0.02]);
            }
        }
    }
    env
}

/// `image` with its A = 0 pixels grey, as an opaque RGB picture.
fn on_grey(image: &Image) -> Image {
    let mut rgb = Vec::with_capacity(image.data.len() / 4 * 3);
    for p in image.data.chunks(4) {
        if p[3] == 0.0 {
            rgb.extend([0.18, 0.18, 0.18]);
        } else {
            rgb.extend(&p[..3]);
        }
    }
    Image {
        width: image.width,
        height: image.height,
        channels: 3,
        data: rgb,
    }
}

fn main() -> alhazen::Result<()> {
    let dir = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "docs/unwrap".into()),
    );
    std::fs::create_dir_all(&dir)?;
    let live = Default::default();
    let env = gridded([2048, 1024]);
    let view = BallView::on_axis(3.0)?;
    let camera = Camera::new(512, 512, 240.0 / view.angular_radius.tan())?;
    let photo = alhazen::ball(&env, &view, &camera)?;
    let ball = view.silhouette(&camera)?;
    let mut gpu = GpuSolver::open().ok();
    let backend = if gpu.is_some() {
        Backend::Gpu
    } else {
        Backend::Cpu
    };
    let photos = [Photo {
        image: &photo,
        camera,
        ball,
    }];
    let size = [1024, 512];
    let exact = alhazen::unwrap(&photos, size, backend, gpu.as_mut())?.map;
    let ortho = orthographic_unwrap(&photo, &camera, &ball, size)?;
    let truth = on_grey(&Image {
        width: env.width,
        height: env.height,
        channels: 4,
        data: env
            .data
            .chunks(3)
            .flat_map(|p| [p[0], p[1], p[2], 1.0])
            .collect(),
    });
    for (name, image) in [
        ("environment.png", truth),
        ("photo.png", on_grey(&photo)),
        ("exact.png", on_grey(&exact)),
        ("orthographic.png", on_grey(&ortho)),
    ] {
        let path = dir.join(name);
        write_image(&path, &image, &live)?;
        println!("wrote {}", path.display());
    }
    Ok(())
}
