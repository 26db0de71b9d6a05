//! Shared test helpers: one GPU device per test binary, the crate's random
//! generator, temporary directories.
#![allow(dead_code)]

use std::sync::{Mutex, MutexGuard, OnceLock};

use alhazen::{GpuContext, GpuSolver};

/// Set to 1 to skip GPU tests (they print that they were skipped).
pub const SKIP_ENV: &str = "ALHAZEN_SKIP_GPU_TESTS";

static GPU: OnceLock<Option<Mutex<GpuSolver>>> = OnceLock::new();

/// The shared GPU solver, or `None` (with a message) when GPU tests are
/// skipped. The tests pin Vulkan (lavapipe here), whatever `WGPU_BACKEND`
/// or the default backends say. Panics with an install hint when no Vulkan
/// adapter opens.
pub fn gpu(test: &str) -> Option<MutexGuard<'static, GpuSolver>> {
    let slot = GPU.get_or_init(|| {
        if std::env::var(SKIP_ENV).is_ok_and(|v| v == "1") {
            return None;
        }
        let context = GpuContext::with_backends(wgpu::Backends::VULKAN).unwrap_or_else(|e| {
            panic!(
                "GPU tests need a Vulkan adapter: {e}\n\
                 Install lavapipe with `apt-get install libvulkan1 mesa-vulkan-drivers`, \
                 or set {SKIP_ENV}=1 to skip GPU tests."
            )
        });
        let solver = GpuSolver::new(context);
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

/// The crate's one generator (SplitMix64), so tests need no seed files.
#[allow(unused_imports, reason = "not every test binary draws random numbers")]
pub use alhazen::math::rng::SplitMix64 as Rng;

/// A fresh temporary directory, removed when the returned guard drops.
pub fn temp_dir(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("alhazen-{name}-"))
        .tempdir()
        .expect("a temporary directory")
}
