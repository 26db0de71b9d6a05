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
//! * [`shader::REFLECTION_WGSL`]: the WGSL functions alone, to prepend to an
//!   engine's own shader (`reflection_point(s, light) -> Reflection`).
//! * [`Kernel`]: a compiled pipeline variant on the caller's `wgpu::Device`,
//!   recording into the caller's command encoder with the caller's buffers.
//! * [`gpu::GpuSolver`]: uploads, tiles, dispatches and reads back.
//! * [`mod@reference`]: the CPU f64 reference, the source of truth.
//! * [`solve()`]: world-space receivers in, normals and statuses out.
//! * [`render::render`]: a [`Scene`] (TOML) in, highlight maps (PNG), raw
//!   arrays and a summary out; [`maps`] holds the grids and the drawing,
//!   [`optics`] the CPU irradiance, [`summary`] the report.
//! * [`truth`]: a double-double ground truth that shares nothing with the
//!   solvers, and [`stress`]: the stress suite that measures both solvers
//!   against it, relative to the conditioning of each case.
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
//!    [`kernel`] module docs; [`kernel::receivers_buffer`] and
//!    [`kernel::output_buffer`] create them with the right usages.
//! 4. **Record.** [`Kernel::record`] adds one compute pass to your encoder.
//!    It never submits, never blocks, and keeps no global state. World
//!    coordinates go through [`Sphere::to_local`] in f64 first.
//!
//! ```no_run
//! use alhazen::kernel::{self, Kernel, KernelBindings, KernelParams, Output, ReceiverKind, Variant};
//! use alhazen::{GpuContext, Light, Setup, Sphere};
//! use glam::DVec3;
//!
//! # fn main() -> alhazen::Result<()> {
//! let gpu = GpuContext::new()?;
//! let setup = Setup::new(Sphere::UNIT, Light::Point(DVec3::new(0.0, 0.0, 3.0)))?;
//! let variant = Variant::new(ReceiverKind::Points, &[Output::Normal, Output::Mask])?;
//! let kernel = Kernel::new(&gpu.device, &variant)?;
//! let receivers = kernel::pack_receivers(&[setup.sphere.to_local(DVec3::new(2.0, 0.0, 2.0))]);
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

pub mod baseline;
pub mod compare;
pub mod device;
pub mod error;
pub mod gpu;
pub mod io;
pub mod kernel;
pub mod maps;
pub mod optics;
pub mod plot;
pub mod reference;
pub mod render;
pub mod report;
pub mod scene;
pub mod shader;
pub mod solve;
pub mod stress;
pub mod summary;
pub mod truth;

pub use device::GpuContext;
pub use error::{Error, Result};
pub use kernel::{Kernel, KernelParams, LightKind, Output, ReceiverKind, Solver, Variant};
pub use scene::{Light, LocalLight, Scene, Setup, Sphere, Status};
pub use solve::{Backend, solve};
