//! The GPU host (wgpu): device acquisition, the kernel on a caller's device,
//! and the runner that uploads, tiles, dispatches and reads back.

pub mod device;
pub mod kernel;
pub mod params;
pub mod runner;

pub use device::GpuContext;
pub use runner::{
    GpuSolver, Job, MAX_TILE_RECEIVERS, OutputData, RunStats, Tile, WideOutputData, download,
};
