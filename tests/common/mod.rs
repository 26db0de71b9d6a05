//! Shared test helpers: one GPU device per test binary, random scenes.
#![allow(dead_code)]

use std::sync::{Mutex, MutexGuard, OnceLock};

use alhazen::gpu::GpuSolver;
use glam::DVec3;

/// Set to 1 to skip GPU tests (they print that they were skipped).
pub const SKIP_ENV: &str = "ALHAZEN_SKIP_GPU_TESTS";

static GPU: OnceLock<Option<Mutex<GpuSolver>>> = OnceLock::new();

/// The shared GPU solver, or `None` (with a message) when GPU tests are
/// skipped. Panics with an install hint when no Vulkan adapter opens.
pub fn gpu(test: &str) -> Option<MutexGuard<'static, GpuSolver>> {
    let slot = GPU.get_or_init(|| {
        if std::env::var(SKIP_ENV).is_ok_and(|v| v == "1") {
            return None;
        }
        let solver = GpuSolver::open().unwrap_or_else(|e| {
            panic!(
                "GPU tests need a Vulkan adapter: {e}\n\
                 Install lavapipe with `apt-get install libvulkan1 mesa-vulkan-drivers`, \
                 or set {SKIP_ENV}=1 to skip GPU tests."
            )
        });
        assert_eq!(
            solver.context.info.backend,
            wgpu::Backend::Vulkan,
            "expected the Vulkan backend, got {}",
            solver.context.describe()
        );
        eprintln!("GPU tests run on {}", solver.context.describe());
        Some(Mutex::new(solver))
    });
    match slot {
        Some(m) => Some(m.lock().unwrap_or_else(|p| p.into_inner())),
        None => {
            eprintln!("SKIPPED {test}: {SKIP_ENV}=1");
            None
        }
    }
}

/// Small deterministic generator (SplitMix64) so tests need no seed files.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e3779b97f4a7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.f64()
    }
    /// Uniform on the unit sphere.
    pub fn direction(&mut self) -> DVec3 {
        let z = self.range(-1.0, 1.0);
        let a = self.range(0.0, std::f64::consts::TAU);
        let r = (1.0 - z * z).sqrt();
        DVec3::new(r * a.cos(), r * a.sin(), z)
    }
    pub fn in_cube(&mut self, half: f64) -> DVec3 {
        DVec3::new(
            self.range(-half, half),
            self.range(-half, half),
            self.range(-half, half),
        )
    }
}
