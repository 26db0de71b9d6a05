//! Files: receivers from `.npy`, results to `.npz`, and atomic writes.
//!
//! Every output goes through [`atomic`]: it is written to a temporary file
//! in the target directory (`tempfile`, a unique name per writer) and
//! renamed over the target only when it is complete, so a failed or
//! interrupted run leaves earlier outputs intact and no partial file.

pub mod atomic;
pub mod npy;
pub mod npz;

pub use atomic::{AtomicFile, TempWriter, refuse_overwrite, write_atomic};
pub use npy::{parse_points, read_points, write_points_npy};
pub use npz::{DType, Normals, NpyStream, npz_dtype, read_npz_f64, write_npz, write_solve_npz};
