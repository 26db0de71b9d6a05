//! The speed of the exact mirror-ball unwrap: a 4096 × 2048 map from a
//! 6000 × 4000 photo, on the GPU (the kernel f64 end to end where the
//! adapter has SHADER_F64, as `alhazen unwrap` runs it, and the f32 kernel)
//! and on the CPU, beside the orthographic unwrap of the common tools on
//! the CPU. Rounds are interleaved; it prints the median, min and max.
//!
//! ```sh
//! cargo bench --bench unwrap [-- --rounds 5]
//! ```

use std::time::{Duration, Instant};

use alhazen::eval::probe::direction_coded;
use alhazen::probe::{BallView, Camera, Photo, orthographic_unwrap, unwrap_in};
use alhazen::{Backend, GpuSolver, Precision};

const MAP: [u32; 2] = [4096, 2048];

fn main() -> alhazen::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let rounds: usize = args
        .iter()
        .position(|a| a == "--rounds")
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(3);
    let mut gpu = GpuSolver::open()?;
    eprintln!("adapter: {}", gpu.context.describe());
    let env = direction_coded([4096, 2048]);
    let view = BallView::on_axis(10.0)?;
    // The ball 1800 px in radius, in the middle of a 6000 × 4000 photo.
    let camera = Camera::new(6000, 4000, 1800.0 / view.angular_radius.tan())?;
    let image = alhazen::ball(&env, &view, &camera)?;
    let ball = view.silhouette(&camera)?;
    let photos = [Photo {
        image: &image,
        camera,
        ball,
    }];
    let names = [
        "exact, GPU (f64 kernel)",
        "exact, GPU (f32 kernel)",
        "exact, CPU (f64)",
        "orthographic, CPU",
    ];
    let mut times = vec![Vec::new(); names.len()];
    for _ in 0..rounds {
        for (k, t) in times.iter_mut().enumerate() {
            let start = Instant::now();
            match k {
                0 => drop(unwrap_in(
                    &photos,
                    MAP,
                    Backend::Gpu,
                    Some(&mut gpu),
                    Some(Precision::F64),
                )?),
                1 => drop(unwrap_in(
                    &photos,
                    MAP,
                    Backend::Gpu,
                    Some(&mut gpu),
                    Some(Precision::F32),
                )?),
                2 => drop(unwrap_in(&photos, MAP, Backend::Cpu, None, None)?),
                _ => drop(orthographic_unwrap(&image, &camera, &ball, MAP)?),
            }
            t.push(start.elapsed());
        }
    }
    println!(
        "{} x {} map from a {} x {} photo, {rounds} interleaved rounds, {} threads",
        MAP[0],
        MAP[1],
        camera.width,
        camera.height,
        rayon::current_num_threads()
    );
    println!("| unwrap | median s | min s | max s |");
    println!("|---|---|---|---|");
    for (name, t) in names.iter().zip(&mut times) {
        t.sort();
        let s = |d: Duration| d.as_secs_f64();
        println!(
            "| {name} | {:.2} | {:.2} | {:.2} |",
            s(t[t.len() / 2]),
            s(t[0]),
            s(t[t.len() - 1])
        );
    }
    Ok(())
}
