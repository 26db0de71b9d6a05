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
//!   engine's own shader.
//! * [`Kernel`]: a compiled pipeline on the caller's `wgpu::Device`,
//!   recording into the caller's command encoder with the caller's buffers.
//! * [`gpu::GpuSolver`]: uploads, tiles, dispatches and reads back.
//! * [`reference`](mod@reference): the CPU f64 reference, the source of truth.
//! * [`solve()`]: world-space receivers in, normals and statuses out.
//! * [`render::render`]: a [`Scene`] (TOML) in, highlight maps (PNG), raw
//!   arrays and a summary out; [`maps`] holds the grids and the drawing,
//!   [`optics`] the CPU irradiance, [`summary`] the report.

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
pub mod scene;
pub mod shader;
pub mod solve;
pub mod summary;

pub use device::GpuContext;
pub use error::{Error, Result};
pub use kernel::{Kernel, KernelParams, Output, ReceiverKind, Solver, Variant};
pub use scene::{Light, LocalLight, Scene, Setup, Sphere, Status};
pub use solve::{Backend, solve};
