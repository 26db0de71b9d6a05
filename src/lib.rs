//! # alhazen
//!
//! The point of reflection on a sphere, for every receiver of a grid at once,
//! on the GPU, checked against a CPU f64 reference.
//!
//! A point light at L (or a light at infinity) and a sphere of centre C and
//! radius R reflect light towards a receiver S. For each receiver the crate
//! finds the unit normal N of the sphere at the point C + R·N where the
//! reflected ray that reaches S leaves the sphere, or says that S is in the
//! sphere's shadow or inside it. This is Alhazen's problem; the method
//! follows D. Eberly, *Computing a Point of Reflection on a Sphere* (2008),
//! with the quartic kept in a factored, well-conditioned form.
//!
//! ```
//! use alhazen::glam::DVec3;
//! use alhazen::{Backend, Light, Setup, Sphere, Status};
//!
//! let sphere = Sphere::new(DVec3::new(10.0, 0.0, 0.0), 2.0)?;
//! let setup = Setup::new(sphere, Light::Point(DVec3::new(10.0, 0.0, 6.0)))?;
//! let receivers = [DVec3::new(14.0, 0.0, 4.0), DVec3::new(10.0, 0.0, -6.0)];
//! // The CPU f64 reference; `Backend::Gpu` with a `GpuSolver` runs the kernel.
//! let solved = alhazen::solve(&setup, &receivers, Backend::Cpu, None)?;
//! assert_eq!(solved.status, [Status::Lit.code(), Status::Shadowed.code()]);
//! # Ok::<(), alhazen::Error>(())
//! ```
//!
//! ## Where to start
//!
//! * [`solve()`]: world points in, normals and statuses out, on the GPU
//!   ([`GpuSolver`]) or the CPU.
//! * [`Kernel`]: the compute kernel on your own `wgpu::Device`, recorded
//!   into your encoder with your buffers ([`Kernel::record`]), or bound
//!   once ([`Kernel::bind`]) and dispatched every frame into a compute pass
//!   you already have ([`KernelBindGroup::dispatch`]); the buffer helpers
//!   and layouts are in [`gpu`].
//! * [`shader::REFLECTION_MODULE_WGSL`]: the WGSL functions alone, for your
//!   own shaders, as a naga_oil module (`#import
//!   alhazen::reflection::reflection_point`), or as text to prepend
//!   ([`shader::REFLECTION_WGSL`]).
//! * [`grid::Grid`]: plane and environment grids generated in the shader.
//! * [`math`]: the kernel's CPU twin ([`math::twin`]) and the fast f64
//!   reference ([`math::reference`]).
//! * [`unwrap()`] and [`ball()`]: mirror-ball light probes, a photo of a
//!   chrome ball taken from a finite distance unwrapped exactly into an
//!   environment map, and back; the conventions are in [`probe`].
//! * With the `render` feature, `render::render` turns a
//!   `scene::Scene` (TOML) into highlight maps; with `eval`, the stress
//!   suite (`eval::stress`) and the report (`eval::report`).
//!
//! Every public item has one path: the types above are at the crate root,
//! and each module holds only what is its own.
//!
//! ## Features
//!
//! | feature | default | what it adds | dependencies it brings |
//! |---|---|---|---|
//! | `cli` | yes | the `alhazen` binary; implies `render` and `eval` | clap, indicatif, anyhow, env_logger, signal-hook |
//! | `render` | with `cli` | `render`, `scene`, `io` (`.npy` in, `.npz` out, all-or-nothing writes), `batch`, the image files of [`probe`] | serde_json, toml, npyz, png, colorous, font8x8, tempfile, image, exr |
//! | `eval` | with `cli` | `eval` (stress suite, report, charts), `math::truth`, `math::eberly`, `math::baseline`; implies `render` | roots, twofloat, plotters |
//! | `web` | no | `web`, the generator of the browser page's files; implies `render` | – |
//! | `naga_oil` | no | `shader::reflection_module`, the WGSL as a naga_oil composable module | naga_oil |
//!
//! With `default-features = false` the library is the kernel: the WGSL
//! text, [`Kernel`], [`GpuSolver`], [`solve()`], the CPU twin and
//! reference, and the mirror-ball unwrap on image buffers, on wgpu, naga, glam, bytemuck, rayon, pollster, serde and
//! thiserror.
//!
//! ## Layers
//!
//! Each module stands on the ones above it in this list and imports
//! nothing from those below: the problem types ([`Sphere`], [`Light`],
//! [`Setup`], [`Status`], [`WorldPoint`], [`LocalPoint`]); [`math`]; the
//! shader text ([`shader`]); the GPU host ([`gpu`]); [`grid`]; [`mod@solve`];
//! [`probe`]; `scene`; `render` and `eval`; the binary.
//!
//! ## Embedding in an engine
//!
//! The chapter [`embedding`] covers the three levels: the WGSL module by
//! naga_oil import, the kernel on your device, and the convenience solver
//! ([`GpuSolver::from_device`] on your device). In short, for the kernel:
//!
//! 1. **Device.** Use your own `wgpu::Device`, or [`GpuContext::new`]
//!    (wgpu's primary backends, Vulkan, Metal or DX12, unless
//!    `WGPU_BACKEND` says otherwise).
//! 2. **Variant.** Pick what the scene needs: receivers from a buffer or a
//!    grid generated in the shader ([`ReceiverKind`]), the outputs
//!    ([`Output`]), the light kind ([`LightKind`]). [`Kernel::new`]
//!    compiles exactly that: a mask-only variant contains no solver, and a
//!    variant declares only the bindings it uses.
//! 3. **Buffers.** The layouts (offsets, strides, alignment) are in the
//!    [`gpu`] module docs; [`gpu::receivers_buffer`] and
//!    [`gpu::output_buffer`] create them with the right usages.
//! 4. **Record.** [`Kernel::record`] adds one compute pass to your encoder.
//!    It never submits, never waits for the GPU, and keeps no global state.
//!    An engine that dispatches every frame binds its buffers once
//!    ([`Kernel::bind`]) and dispatches the [`KernelBindGroup`] into its own
//!    compute pass, which writes the parameters through the queue and makes
//!    no buffer or bind group of its own. World
//!    points ([`WorldPoint`]) become sphere-local ([`LocalPoint`]) through
//!    [`Sphere::local`] in f64 first; the receivers buffer takes only the
//!    local type.
//!
//! ```no_run
//! use alhazen::glam::DVec3;
//! use alhazen::gpu::{download_pod, output_buffer, pack_receivers, receivers_buffer};
//! use alhazen::{GpuContext, Kernel, KernelBindings, KernelParams};
//! use alhazen::{Light, Output, Precision, ReceiverKind, Setup, Sphere, Variant, WorldPoint};
//!
//! # fn main() -> alhazen::Result<()> {
//! let gpu = GpuContext::new()?;
//! let sphere = Sphere::new(DVec3::new(10.0, 0.0, 0.0), 2.0)?;
//! let setup = Setup::new(sphere, Light::Point(DVec3::new(10.0, 0.0, 6.0)))?;
//! let variant = Variant::new(ReceiverKind::Points, &[Output::Normal, Output::Mask])?;
//! let kernel = Kernel::new(&gpu.device, &variant)?;
//! let receivers = pack_receivers(&[sphere.local(WorldPoint(DVec3::new(14.0, 0.0, 4.0)))], Precision::F32);
//! let input = receivers_buffer(&gpu.device, &receivers);
//! let normal = output_buffer(&gpu.device, &variant, Output::Normal, 1);
//! let mask = output_buffer(&gpu.device, &variant, Output::Mask, 1);
//! let bindings = KernelBindings::points(&input)
//!     .with_output(Output::Normal, normal.as_entire_buffer_binding())
//!     .with_output(Output::Mask, mask.as_entire_buffer_binding());
//! let params = KernelParams::points(&setup, 1.0, 1)?;
//! let mut encoder = gpu.device.create_command_encoder(&Default::default());
//! kernel.record(&gpu.device, &mut encoder, &params, &bindings)?;
//! gpu.queue.submit([encoder.finish()]);
//! let status: Vec<u32> = download_pod(&gpu.device, &gpu.queue, &mask)?;
//! assert_eq!(status, [0]); // lit
//! # Ok(())
//! # }
//! ```
//!
//! `examples/minimal.rs` is the same with a check against [`solve()`];
//! `examples/engine.rs` is a renderer that owns its device, uses the kernel
//! for the light a mirrored ball reflects onto the floor, and calls
//! `reflection_point` from its own camera shader for the exact glint.

#![deny(missing_docs)]

// The Rust blocks of the README and the docs run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
mod readme {}
#[cfg(doctest)]
mod docs {
    #[doc = include_str!("../ARCHITECTURE.md")]
    mod architecture {}
    #[doc = include_str!("../docs/accuracy.md")]
    mod accuracy {}
    #[doc = include_str!("../docs/browser.md")]
    mod browser {}
    #[doc = include_str!("../docs/cli.md")]
    mod cli {}
    #[doc = include_str!("../docs/dask.md")]
    mod dask {}
    #[doc = include_str!("../docs/gnss_r.md")]
    mod gnss_r {}
    #[doc = include_str!("../docs/performance.md")]
    mod performance {}
    #[cfg(feature = "render")]
    #[doc = include_str!("../docs/unwrap.md")]
    mod unwrap {}
}

#[cfg(feature = "render")]
pub mod batch;
#[doc = include_str!("../docs/embedding.md")]
pub mod embedding {}
mod error;
#[cfg(feature = "eval")]
pub mod eval;
pub mod gpu;
pub mod grid;
#[cfg(feature = "render")]
pub mod io;
pub mod math;
pub mod probe;
mod problem;
mod progress;
#[cfg(feature = "render")]
pub mod render;
#[cfg(feature = "render")]
pub mod scene;
pub mod shader;
pub mod solve;
#[cfg(feature = "web")]
pub mod web;

pub use error::{Error, ErrorCategory, Result};
pub use glam;
pub use gpu::bind::KernelBindGroup;
pub use gpu::device::GpuContext;
pub use gpu::kernel::{Kernel, KernelBindings};
pub use gpu::params::KernelParams;
pub use gpu::runner::GpuSolver;
pub use probe::ball::ball;
pub use probe::unwrap::unwrap;
pub use problem::{Light, LocalLight, LocalPoint, Setup, Sphere, Status, StatusCounts, WorldPoint};
pub use progress::{NoProgress, Progress};
pub use shader::variant::{
    LightKind, MapTextures, Output, Precision, ReceiverKind, Solver, Variant,
};
pub use solve::points::{Solved, solve};
pub use solve::types::{Backend, Normals};
