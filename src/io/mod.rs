//! Files: receivers from `.npy`, results to `.npz`, and atomic writes.
//!
//! Every output goes through [`AtomicFile`] ([`write_atomic`]): it is
//! written to a temporary file in the target directory (`tempfile`, a
//! unique name per writer) and renamed over the target only when it is
//! complete, so a failed or interrupted run leaves earlier outputs intact
//! and no partial file. A render stages all its files in one directory and
//! moves them into place together ([`Staging`]); outputs that are devices
//! or FIFOs are written directly ([`write_output`]). Every temporary file
//! and staging directory is listed in a [`LiveFiles`] while it exists, for
//! a signal handler to remove, and created under its lock, so that nothing
//! is created once the handler has begun.
//!
//! **All or nothing.** A staging directory is committed under a journal:
//! each earlier output is kept (a hard link) before the new file is
//! renamed over it, a failed rename puts the earlier outputs back, and a
//! commit cut off by a kill is finished, or rolled back, by the next run
//! in that directory. The output directory is never swapped as a whole,
//! since it may hold the user's own files.
//!
//! **Liveness.** Each staging directory and temporary file holds an
//! advisory lock (`flock`) on itself while its writer lives, released by
//! the kernel when the writer dies. [`Staging::create`] and the first
//! [`AtomicFile::create`] in a directory (per [`LiveFiles`]) remove the
//! staging directories (`.alhazen-staging-PID-XXXXXX`) and temporary files
//! (`.NAME.alhazen-tmp-PID-XXXXXX.tmp`) whose lock they can take; the PID
//! is for people only.

pub(crate) mod atomic;
pub(crate) mod journal;
pub(crate) mod liveness;
pub(crate) mod npy;
pub(crate) mod npz;
pub(crate) mod points;
pub(crate) mod staging;

pub use atomic::{
    AtomicFile, OutputKind, TempWriter, WriteSeek, output_kind, refuse_overwrite, write_atomic,
    write_output,
};
pub use npy::{parse_points, read_points, write_points_npy};
pub use npz::{
    DType, NpyStream, SolveArrays, npz_dtype, read_npz_f64, write_npz, write_solve_npz_streamed,
};
pub use points::{PointsChunk, PointsDType, PointsReader, check_shape, dtype_error, finite_row};
pub use staging::{LiveFiles, Staging, Stopped};
