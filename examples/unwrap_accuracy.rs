//! The direction error of the exact mirror-ball unwrap against the
//! orthographic one, on synthetic photos made by `alhazen::ball` (the table
//! of docs/unwrap.md):
//!
//! ```sh
//! cargo run --release --example unwrap_accuracy -- [--photo 2048] [--map 2048x1024] [--cpu] [--distances 3,5,10,20]
//! cargo run --release --example unwrap_accuracy -- --circle
//! ```
//!
//! `--circle` prints instead the error of reading an off-axis ball's
//! elliptical outline as a circle.

use alhazen::eval::probe::{RIM_PX, circle_approximation, direction_coded, round_trip};
use alhazen::probe::Camera;
use alhazen::{Backend, GpuSolver};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1).cloned())
    };
    let photo: u32 = value("--photo").map_or(Ok(2048), |v| v.parse())?;
    let map: [u32; 2] = match value("--map") {
        Some(v) => {
            let (w, h) = v
                .split_once('x')
                .ok_or_else(|| anyhow::anyhow!("--map WxH"))?;
            [w.parse()?, h.parse()?]
        }
        None => [2048, 1024],
    };
    let distances: Vec<f64> = match value("--distances") {
        Some(v) => v.split(',').map(str::parse).collect::<Result<_, _>>()?,
        None => vec![3.0, 5.0, 10.0, 20.0],
    };
    if args.iter().any(|a| a == "--circle") {
        let camera = Camera::from_fov(6000, 4000, 60.0)?;
        println!(
            "6000 x 4000 photo, 60° horizontal field of view; a ball of α = 5.74° (10 radii away) read as the circle of its outline's centre and mean radius"
        );
        println!(
            "| off axis | outline a × b | circle's mismatch | direction error p99 | median | max |"
        );
        println!("|---|---|---|---|---|---|");
        for beta in [0.0, 5.0, 10.0, 20.0, 25.0] {
            let c = circle_approximation(&camera, 5.739170477266787, beta)?;
            println!(
                "| {beta}° | {:.1} × {:.1} px | {:.2} px | {:.2e} rad | {:.2e} rad | {:.2e} rad |",
                c.semi_axes[0],
                c.semi_axes[1],
                c.mismatch_px,
                c.error.p99,
                c.error.median,
                c.error.max
            );
        }
        return Ok(());
    }
    let (backend, mut gpu) = if args.iter().any(|a| a == "--cpu") {
        (Backend::Cpu, None)
    } else {
        let gpu = GpuSolver::open()?;
        eprintln!("adapter: {}", gpu.context.describe());
        (Backend::Gpu, Some(gpu))
    };
    let env = direction_coded([2 * map[0].max(2048), map[0].max(2048)]);
    println!(
        "{photo} x {photo} photos (ball radius 48 % of the side), {} x {} maps, {}; errors over the map pixels seen more than {RIM_PX} px inside the rim",
        map[0],
        map[1],
        backend.name()
    );
    println!(
        "| D / R | α | exact p99 | exact median | exact max | orthographic p99 | orthographic median | orthographic max | A ≠ 0 in the blind cone | A ≠ 1 outside it |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for d in distances {
        let r = round_trip(&env, d, photo, map, backend, gpu.as_mut())?;
        println!(
            "| {d} | {:.2}° | {:.1e} rad | {:.1e} rad | {:.1e} rad | {:.2}° | {:.2}° | {:.2}° | {} | {} (beyond {:.2}°) |",
            r.alpha_deg,
            r.exact.p99,
            r.exact.median,
            r.exact.max,
            r.orthographic.p99.to_degrees(),
            r.orthographic.median.to_degrees(),
            r.orthographic.max.to_degrees(),
            r.seen_in_blind_cone,
            r.unseen_outside,
            r.margin_deg
        );
    }
    Ok(())
}
