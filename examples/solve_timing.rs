//! Times `alhazen::solve()` on the receivers of a `.npy` file, on a warm GPU
//! (device opened and pipeline compiled before the timed runs): the Rust
//! side of `python/bench.py`, which compares `Solver.solve` with it.
//!
//! ```sh
//! cargo run --release --example solve_timing -- POINTS.npy RUNS [gpu|cpu]
//! ```
//!
//! Prints one line per timed run: `solve_s <seconds>`.

use std::path::PathBuf;
use std::time::Instant;

use alhazen::GpuSolver;
use alhazen::{Backend, Light, Setup, Sphere};
use glam::DVec3;

fn main() -> alhazen::Result<()> {
    let mut args = std::env::args().skip(1);
    let path = PathBuf::from(args.next().unwrap_or_else(|| "points.npy".into()));
    let runs: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(5);
    let backend: Backend = args
        .next()
        .unwrap_or_else(|| "gpu".into())
        .parse()
        .map_err(alhazen::Error::InvalidInput)?;
    let points = alhazen::io::read_points(&path)?;
    // The light of python/bench.py.
    let setup = Setup::new(Sphere::UNIT, Light::Point(DVec3::new(3.0, 1.0, 7.5)))?;
    let mut gpu = match backend {
        Backend::Cpu => None,
        _ => Some(GpuSolver::open()?),
    };
    alhazen::solve(&setup, &points, backend, gpu.as_mut())?; // warm-up: compiles the pipeline
    for _ in 0..runs {
        let start = Instant::now();
        let solved = alhazen::solve(&setup, &points, backend, gpu.as_mut())?;
        let seconds = start.elapsed().as_secs_f64();
        std::hint::black_box(&solved);
        println!("solve_s {seconds:.6}");
    }
    Ok(())
}
