//! Solving receivers on the GPU or the CPU through one interface.
//!
//! [`BandSolver`] solves one [`Band`](crate::grid::Band) (whole rows of a grid, or a chunk of
//! points) for one light; [`GpuBands`] runs the WGSL kernel and
//! [`CpuBands`] the f64 reference with its optics. `alhazen solve`
//! ([`solve`]), the maps, the stress suite and the report all go through it.
//!
//! [`types`] holds what a band solve is given and gives back, [`bands`] the
//! two solvers, [`local`] the sphere-local helpers, and [`points`] the world
//! receivers' solves ([`PointSolve`], [`solve`]).

pub mod bands;
pub mod local;
pub mod points;
pub mod types;

pub use bands::{CpuBands, GpuBands};
pub use local::{local_points, reference_at_kernel_inputs, solve_local};
pub use points::{
    PointSolve, Solved, SolvedChunk, gpu_for_precision, has_f64, solve, solve_in, solve_with,
};
pub use types::{Backend, BandLight, BandResults, BandSolver, SolveTimes, Wanted};
