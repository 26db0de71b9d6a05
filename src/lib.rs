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
//! ## Layers
//!
//! Each module stands on the ones above it in this list and imports nothing
//! from those below:
//!
//! * [`progress`]: the [`progress::Progress`] trait long runs report to.
//! * [`error`]: [`Error`], [`Result`] (it names the wgpu errors a GPU run
//!   can give, the one place below [`gpu`] that mentions wgpu).
//! * [`problem`]: the value types ([`Status`], [`Sphere`], [`Light`],
//!   [`LocalLight`], [`Setup`]) and the world-to-local map.
//! * [`math`]: CPU maths, no GPU: the kernel's twin in f32, f64 and lanes of
//!   f64 ([`math::twin`], [`math::lanes`], with [`mod@reference`] its f64
//!   batch form, the fast CPU backend), Eberly's quartic
//!   ([`math::eberly`]), the double-double ground truth ([`math::truth`]), the
//!   world outputs ([`math::optics`]), comparison ([`math::compare`]), the
//!   `roots` baseline and the crate's one random generator.
//! * [`shader`]: the WGSL text, no wgpu: [`shader::REFLECTION_WGSL`] (the
//!   functions, to prepend to an engine's shader), the variant enums and
//!   [`Variant`], assembly and the bindings read back from naga.
//! * [`gpu`]: wgpu: [`GpuContext`], [`Kernel`] on the caller's device, and
//!   [`gpu::GpuSolver`], which uploads, tiles, dispatches and reads back.
//! * [`io`]: `.npy` in, `.npz` out, atomic writes (it needs only [`error`]).
//! * [`grid`]: plane and environment grids cut into bands.
//! * [`mod@solve`]: one interface for a band on the GPU or the CPU
//!   ([`solve::BandSolver`]), and [`solve()`]: world points in, normals and
//!   statuses out.
//! * [`batch`]: a points file solved in chunks into an `.npz`, in bounded
//!   memory, reading, solving and writing at once (`alhazen solve`).
//! * [`scene`]: the TOML scene format.
//! * [`render`]: a [`Scene`] in, highlight maps (PNG), raw arrays and a
//!   summary out.
//! * [`eval`]: the stress suite and the error-against-run-time report.
//! * [`web`]: the generated files of the browser page (`web/`): its WGSL
//!   and the bindings, layouts, grids and self-test inputs its JavaScript
//!   needs.
//!
//! The `alhazen` binary (the `cli` feature, on by default) is a thin layer
//! over [`render`], [`solve()`] and [`eval`].
//!
//! ## Embedding in an engine
//!
//! 1. **Device.** Use your own `wgpu::Device`, or [`GpuContext::new`] (Vulkan
//!    unless `ALHAZEN_BACKEND` says otherwise).
//! 2. **Variant.** Pick what the scene needs: receivers from a buffer or a
//!    grid generated in the shader ([`ReceiverKind`]), the outputs
//!    ([`Output`]), the light kind ([`LightKind`]). [`Kernel::new`] compiles
//!    exactly that: a mask-only variant contains no solver, and a variant
//!    declares only the bindings it uses.
//! 3. **Buffers.** The layouts (offsets, strides, alignment) are in the
//!    [`gpu::kernel`] module docs; [`gpu::kernel::receivers_buffer`] and
//!    [`gpu::kernel::output_buffer`] create them with the right usages.
//! 4. **Record.** [`Kernel::record`] adds one compute pass to your encoder.
//!    It never submits, never blocks, and keeps no global state. World
//!    points ([`WorldPoint`]) become sphere-local ([`LocalPoint`]) through
//!    [`Sphere::local`] in f64 first; the receivers buffer takes only the
//!    local type.
//!
//! ```no_run
//! use alhazen::gpu::kernel::{self, Kernel, KernelBindings, KernelParams};
//! use alhazen::{GpuContext, Light, Output, ReceiverKind, Setup, Sphere, Variant, WorldPoint};
//! use glam::DVec3;
//!
//! # fn main() -> alhazen::Result<()> {
//! let gpu = GpuContext::new()?;
//! let sphere = Sphere::new(DVec3::new(10.0, 0.0, 0.0), 2.0)?;
//! let setup = Setup::new(sphere, Light::Point(DVec3::new(10.0, 0.0, 6.0)))?;
//! let variant = Variant::new(ReceiverKind::Points, &[Output::Normal, Output::Mask])?;
//! let kernel = Kernel::new(&gpu.device, &variant)?;
//! let receivers = kernel::pack_receivers(&[sphere.local(WorldPoint(DVec3::new(14.0, 0.0, 4.0)))]);
//! let input = kernel::receivers_buffer(&gpu.device, &receivers);
//! let normal = kernel::output_buffer(&gpu.device, Output::Normal, 1);
//! let mask = kernel::output_buffer(&gpu.device, Output::Mask, 1);
//! let bindings = KernelBindings::points(&input)
//!     .with_output(Output::Normal, normal.as_entire_buffer_binding())
//!     .with_output(Output::Mask, mask.as_entire_buffer_binding());
//! let params = KernelParams::points(&setup.local_light()?, &setup.sphere, 1.0, 1);
//! let mut encoder = gpu.device.create_command_encoder(&Default::default());
//! kernel.record(&gpu.device, &mut encoder, &params, &bindings)?;
//! gpu.queue.submit([encoder.finish()]);
//! # Ok(())
//! # }
//! ```
//!
//! See `examples/minimal.rs` (the same in 20 lines, with readback) and
//! `examples/engine.rs` (a renderer that owns its device, uses the kernel for
//! the light a mirrored ball reflects onto the floor, and calls
//! `reflection_point` from its own camera shader for the exact glint).

pub mod batch;
pub mod error;
pub mod eval;
pub mod gpu;
pub mod grid;
pub mod io;
pub mod math;
pub mod problem;
pub mod progress;
pub mod render;
pub mod scene;
pub mod shader;
pub mod solve;
pub mod web;

pub use error::{Error, Result};
pub use gpu::GpuContext;
pub use gpu::kernel::{Kernel, KernelParams};
pub use problem::{Light, LocalLight, LocalPoint, Setup, Sphere, Status, StatusCounts, WorldPoint};
pub use scene::Scene;
pub use shader::variant::{LightKind, Output, ReceiverKind, Solver, Variant};
pub use solve::{Backend, solve};

// Paths of the first release, before the layers: kept for code that uses them.
pub use eval::{report, stress};
pub use gpu::device;
pub use math::{baseline, compare, optics, reference, truth};
pub use render::summary;

/// The kernel host and the variant enums (now [`gpu::kernel`] and
/// [`shader::variant`]): this path is kept for code written against it.
pub mod kernel {
    pub use crate::gpu::kernel::*;
    pub use crate::shader::variant::*;
}

/// Drawing (now [`render::canvas`] for the map keys and [`eval::chart`] for
/// the charts): this path is kept for code written against it.
pub mod plot {
    pub use crate::eval::chart::*;
    pub use crate::render::canvas::*;
}

/// Grids and map colours (now [`grid`] and [`render::paint`]): this path is
/// kept for code written against it.
pub mod maps {
    pub use crate::grid::*;
    pub use crate::render::key::{Key, Layout, Legend, MapImage};
    pub use crate::render::paint::*;
    pub use crate::render::scale::Scale;
}
