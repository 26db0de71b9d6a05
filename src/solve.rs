//! Solving a batch of world-space receivers on the GPU or the CPU: what
//! `alhazen solve` runs, as a library function.

use std::time::{Duration, Instant};

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::gpu::GpuSolver;
use crate::io::Normals;
use crate::kernel::Solver;
use crate::reference;
use crate::scene::{Setup, Status};

/// Where to solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Backend {
    /// The WGSL kernel in f32 on a GPU adapter (Vulkan unless ALHAZEN_BACKEND says otherwise).
    #[default]
    Gpu,
    /// The f64 reference on all CPU cores.
    Cpu,
    /// The GPU if an adapter opens, else the CPU with a warning.
    Auto,
}

/// Results of [`solve`].
#[derive(Debug, Clone, PartialEq)]
pub struct Solved {
    /// Normals in world orientation, NaN where not lit.
    pub normals: Normals,
    /// Status codes.
    pub status: Vec<u8>,
    /// The backend that actually ran.
    pub backend: Backend,
    /// Time spent solving (upload and readback included for the GPU).
    pub time: Duration,
    /// Adapter description, for the GPU.
    pub adapter: Option<String>,
}

impl Solved {
    /// Receivers per status, in [`Status::ALL`] order.
    pub fn counts(&self) -> [usize; 3] {
        let mut counts = [0; 3];
        for &s in &self.status {
            counts[(s as usize).min(2)] += 1;
        }
        counts
    }
}

/// Solves for world-space receivers. `gpu` is used for the GPU backend; for
/// [`Backend::Auto`] a failure to provide it (`None`) falls back to the CPU.
pub fn solve(
    setup: &Setup,
    points: &[DVec3],
    backend: Backend,
    gpu: Option<&mut GpuSolver>,
) -> Result<Solved> {
    solve_with(setup, points, backend, gpu, Solver::default())
}

/// [`solve`] with a chosen GPU solver variant (the CPU always runs the f64 reference).
pub fn solve_with(
    setup: &Setup,
    points: &[DVec3],
    backend: Backend,
    gpu: Option<&mut GpuSolver>,
    solver: Solver,
) -> Result<Solved> {
    let light = setup.local_light()?;
    let local: Vec<DVec3> = points.iter().map(|&p| setup.sphere.to_local(p)).collect();
    if let Some((row, p)) = local
        .iter()
        .enumerate()
        .find(|(_, p)| !p.as_vec3().is_finite())
    {
        return Err(Error::InvalidInput(format!(
            "receiver row {row} is {:e} radii from the sphere, beyond f32 range",
            p.length()
        )));
    }
    let start = Instant::now();
    match (backend, gpu) {
        (Backend::Gpu | Backend::Auto, Some(gpu)) => {
            let data = gpu.solve_points(&local, &light, &setup.sphere, solver)?;
            let normals = data.normal.iter().map(|n| [n[0], n[1], n[2]]).collect();
            let status = data.mask.iter().map(|&m| m as u8).collect();
            Ok(Solved {
                normals: Normals::F32(normals),
                status,
                backend: Backend::Gpu,
                time: start.elapsed(),
                adapter: Some(gpu.context.describe()),
            })
        }
        (Backend::Gpu, None) => Err(Error::NoAdapter {
            backend: "GPU".into(),
        }),
        (Backend::Cpu | Backend::Auto, _) => {
            let results = reference::reflection_points(&local, &light);
            Ok(Solved {
                normals: Normals::F64(results.iter().map(|r| r.normal.to_array()).collect()),
                status: results.iter().map(|r| r.status.code()).collect(),
                backend: Backend::Cpu,
                time: start.elapsed(),
                adapter: None,
            })
        }
    }
}

/// One summary line: counts per status and time.
pub fn summary_line(solved: &Solved) -> String {
    let [lit, shadowed, inside] = solved.counts();
    let n = solved.status.len();
    format!(
        "{n} receivers: {lit} {}, {shadowed} {}, {inside} {} in {:.3} ms ({})",
        Status::Lit.name(),
        Status::Shadowed.name(),
        Status::Inside.name(),
        solved.time.as_secs_f64() * 1e3,
        match (&solved.backend, &solved.adapter) {
            (Backend::Gpu, Some(a)) => format!("gpu: {a}"),
            (b, _) => format!("{b:?}").to_lowercase(),
        }
    )
}
