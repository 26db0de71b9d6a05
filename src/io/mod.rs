//! Files: receivers from `.npy`, results to `.npz`, and atomic writes.
//!
//! Every output goes through [`atomic`]: it is written to a temporary file
//! in the target directory (`tempfile`, a unique name per writer) and
//! renamed over the target only when it is complete, so a failed or
//! interrupted run leaves earlier outputs intact and no partial file. A
//! render stages all its files in one directory and moves them into place
//! together ([`staging`]); outputs that are devices or FIFOs are written
//! directly ([`write_output`]).

pub mod atomic;
pub mod npy;
pub mod npz;
pub mod points;
pub mod staging;

pub use atomic::{
    AtomicFile, OutputKind, TempWriter, WriteSeek, output_kind, refuse_overwrite, write_atomic,
    write_output,
};
pub use npy::{parse_points, read_points, write_points_npy};
pub use npz::{
    DType, Normals, NpyStream, SolveArrays, npz_dtype, read_npz_f64, write_npz,
    write_solve_npz_streamed,
};
pub use points::{PointsDType, PointsReader};
pub use staging::{Staging, remove_live_files_and_exit, stopping};
