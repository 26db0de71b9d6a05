//! Solving receivers on the GPU or the CPU through one interface.
//!
//! [`BandSolver`] solves one [`Band`](crate::grid::Band) (whole rows of a grid, or a chunk of
//! points) for one light; [`GpuBands`] runs the WGSL kernel and
//! [`CpuBands`] the f64 reference with its optics. `alhazen solve`
//! ([`crate::solve()`]), the maps, the stress suite and the report all go
//! through it.
//!
//! World receivers arrive in chunks through [`PointSolve`], or all at once
//! through [`crate::solve()`]; [`Backend`](crate::Backend),
//! [`Solved`](crate::Solved) and [`Normals`](crate::Normals) are at the
//! crate root.

pub(crate) mod backend;
pub(crate) mod bands;
pub(crate) mod local;
pub(crate) mod points;
pub(crate) mod stream;
pub(crate) mod types;

pub use backend::{OpenedBackend, open_backend};
pub use bands::{CpuBands, GpuBands};
pub use local::{reference_at_kernel_inputs, solve_local};
pub use points::{PointSolve, SolvedChunk, gpu_for_precision, solve_in, solve_with};
pub use types::{BandLight, BandResults, BandSolver, NormalsMut, Receivers, SolveTimes, Wanted};
