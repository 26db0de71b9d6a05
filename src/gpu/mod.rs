//! The GPU host (wgpu): device acquisition, the kernel on a caller's device,
//! and the runner that uploads, tiles, dispatches and reads back.
//!
//! The types an embedder starts from ([`GpuContext`](crate::GpuContext),
//! [`Kernel`](crate::Kernel), [`KernelBindings`](crate::KernelBindings),
//! [`KernelBindGroup`](crate::KernelBindGroup),
//! [`KernelParams`](crate::KernelParams), [`GpuSolver`]) are at the crate
//! root; this module holds the buffer helpers and layouts they work with,
//! one helper per kind of buffer, each taking the precision.
//!
//! # Buffer layouts
//!
//! All buffers are storage buffers, indexed by the receiver's index within
//! the dispatch (`0..count`), and bound at offsets that are multiples of the
//! device's `min_storage_buffer_offset_alignment` (256 on most adapters).
//! The binding numbers are those of `shaders/kernel.wgsl`, read from each
//! variant's module ([`crate::shader::reflect`]); a test checks this table
//! against them.
//!
//! | binding | name            | element            | stride | content |
//! |---------|-----------------|--------------------|--------|---------|
//! | 0       | params          | WGSL `Params`      | 160    | uniform, written from [`KernelParams`](crate::KernelParams) ([`KernelParams::uniform_size`](crate::KernelParams::uniform_size)) |
//! | 1       | receivers       | `vec4<f32>`        | 16     | sphere-local S in xyz, w ignored (points mode) |
//! | 1       | grid_table      | `vec2<f32>`        | 8      | (cos, sin) of each column's longitude, then of each row's latitude (environment grid) |
//! | 2       | out_normal      | `vec4<f32>`        | 16     | N in xyz (NaN unless lit), w = 0 |
//! | 3       | out_mask        | `u32`              | 4      | 0 lit, 1 shadowed, 2 inside |
//! | 4       | out_point       | `vec4<f32>`        | 16     | world C + R·N in xyz, w = 1 (NaN unless lit) |
//! | 5       | out_path_length | `f32`              | 4      | world path length light → P → S (NaN unless lit) |
//! | 6       | out_incidence   | `f32`              | 4      | cos θ of the angle of incidence (NaN unless lit) |
//! | 7       | out_irradiance  | `f32`              | 4      | reflected irradiance at S, normal to the ray (0 unless lit) |
//!
//! With [`Precision::F64`](crate::Precision::F64) (f64 end to end) every
//! `f32` above is `f64` and every stride doubles (the mask stays `u32`): `receivers` and
//! `out_normal` are `vec4<f64>` of 32 bytes and `grid_table` `vec2<f64>` of
//! 16, and the uniform holds the f64 light, grid and sphere and the four words
//! in 320 bytes ([`KernelParams::uniform_size`](crate::KernelParams::uniform_size)):
//! [`pack_receivers`], [`env_grid_table`] and [`output_buffer`] take the
//! precision (or the variant), and [`Variant::stride`](crate::Variant::stride)
//! gives each stride.
//!
//! Two other storages of the maps, each a shader permutation:
//!
//! * [`Variant::with_packed_normals`](crate::Variant::with_packed_normals):
//!   `out_normal` is a `u32` per receiver (stride 4): N's octahedral map in two
//!   16-bit snorms, decoded by [`unpack_normal`], 0 unless lit. It keeps N to
//!   within 8e-5 rad of the unpacked kernel's (measured 6.2e-5 on
//!   lavapipe, and 6.4e-5 for the CPU round trip; `tests/textures.rs`).
//! * [`Variant::with_textures`](crate::Variant::with_textures) (grids, f32):
//!   `out_normal`, `out_irradiance` and `out_mask` are write-only 2-D storage
//!   textures (`rgba16float` or `rgba32float`, and `r32uint`) bound with
//!   [`KernelBindings::with_texture`](crate::KernelBindings::with_texture);
//!   texel (col, row) is grid receiver (col, row) whatever rows a dispatch
//!   covers. The layout is in [`MapTextures`](crate::MapTextures).
//!
//! Only the bindings of the variant's outputs exist in its layout.
//! [`Kernel::bind`](crate::Kernel::bind) checks every binding once (offset
//! alignment, range, at least one element, usages through an error scope),
//! and [`KernelBindGroup::dispatch`](crate::KernelBindGroup::dispatch) and
//! [`Kernel::record`](crate::Kernel::record) refuse a binding too small for
//! the dispatch.
//!
//! # Grid conventions
//!
//! A grid dispatch generates its receivers in the shader and numbers them
//! row by row: receiver `i` (the index of every output) is column
//! `i % width` of grid row `first_row + i / width`.
//!
//! * **Plane grid** ([`PlaneGrid`]): receiver (col, row) is at
//!   `corner + (col + ½) step_u + (row + ½) step_v`.
//! * **Environment grid** ([`EnvGrid`]): receiver (col, row) is at
//!   `centre + cos(lat) (cos(lon) axes[0] + sin(lon) axes[1]) + sin(lat) axes[2]`,
//!   `axes` being longitude 0, longitude +90° and up, times the map's
//!   radius. The `grid_table` binding ([`env_grid_table`]) holds
//!   (cos, sin) of each column's longitude, then of each row's latitude;
//!   [`grid::Grid::environment`](crate::grid::Grid::environment) fills it
//!   at cell centres, longitude −π + (col + ½)·2π/width (0 along the
//!   forward axis, +90° towards up × forward) and latitude
//!   π/2 − (row + ½)·π/height (row 0 at the top, towards up).
//!
//! [`grid::receiver_position`](crate::grid::receiver_position) is the f32
//! twin of the shader's receiver positions, operation for operation: the
//! sphere-local receiver that output `i` belongs to, for checks on the CPU.

pub(crate) mod bind;
pub(crate) mod device;
pub(crate) mod job;
pub(crate) mod kernel;
pub(crate) mod packed;
pub(crate) mod params;
pub(crate) mod readback;
pub(crate) mod runner;
pub(crate) mod slots;

pub use device::{BACKEND_ENV, DEFAULT_POLL_TIMEOUT, requested_backends};
pub use job::{Job, OutputData, RunStats, Tile, WideOutputData};
pub use kernel::{
    MAX_WORKGROUPS_PER_DIMENSION, PackedReceivers, WORKGROUP_SIZE, grid_table_buffer,
    grid_workgroups, output_buffer, pack_receivers, receivers_buffer, workgroup_grid,
};
pub use packed::{pack_normal, unpack_normal};
pub use params::{EnvGrid, GridTable, PlaneGrid, env_grid_table};
pub use readback::{download, download_pod};
pub use runner::{MAX_TILE_RECEIVERS, TILES_IN_FLIGHT};

pub(crate) use runner::GpuSolver;
