//! `alhazen solve` as a library call: an `.npy` of world receivers solved
//! into an `.npz`, chunk by chunk, in memory bounded by the chunk whatever
//! the length of the file. One thread reads and checks the next chunk while
//! the solver works on this one and another thread writes the last one.

use std::path::Path;
use std::sync::Arc;
use std::sync::mpsc::sync_channel;
use std::time::{Duration, Instant};

use crate::Backend;
use crate::error::Result;
use crate::gpu::GpuSolver;
use crate::io::{
    DType, LiveFiles, PointsChunk, PointsReader, SolveArrays, refuse_overwrite,
    write_solve_npz_streamed,
};
use crate::problem::{Setup, Status, StatusCounts};
use crate::progress::{NoProgress, Progress};
use crate::shader::variant::{Precision, Solver};
use crate::solve::PointSolve;
use crate::solve::types::Normals;

/// Receivers per chunk by default: 256 Ki rows, at most 6 MiB of f64
/// points and 6 MiB of f64 normals per buffer, three buffers of each.
pub const CHUNK_ROWS: usize = 1 << 18;

/// How to solve a points file.
///
/// ```
/// let options = alhazen::batch::FileOptions::default();
/// assert!(!options.compress);
/// assert_eq!(options.chunk_rows, alhazen::batch::CHUNK_ROWS);
/// ```
#[derive(Clone)]
pub struct FileOptions {
    /// Receivers per chunk: memory is proportional to it.
    pub chunk_rows: usize,
    /// Deflate the `.npz` entries (stored by default: faster, larger).
    pub compress: bool,
    /// Told of the rows in all and of each chunk solved.
    pub progress: Arc<dyn Progress>,
    /// The GPU kernel's precision ([`Precision::F64`]: f64 end to end).
    pub precision: Precision,
    /// Where the output's temporary file is listed while it is written,
    /// for a signal handler ([`LiveFiles::remove_all`]).
    pub live: Arc<LiveFiles>,
}

impl Default for FileOptions {
    fn default() -> FileOptions {
        FileOptions {
            chunk_rows: CHUNK_ROWS,
            compress: false,
            progress: Arc::new(NoProgress),
            precision: Precision::F32,
            live: Arc::default(),
        }
    }
}

impl std::fmt::Debug for FileOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FileOptions")
            .field("chunk_rows", &self.chunk_rows)
            .field("compress", &self.compress)
            .field("precision", &self.precision)
            .finish_non_exhaustive()
    }
}

/// What [`solve_file`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct FileSolved {
    /// Receivers solved.
    pub rows: u64,
    /// Receivers per status.
    pub counts: StatusCounts,
    /// The backend that ran.
    pub backend: Backend,
    /// The adapter, for the GPU.
    pub adapter: Option<String>,
    /// Time in the solver (upload, dispatch and readback for the GPU).
    pub solve_time: Duration,
    /// Time of the whole call: reading, solving and writing.
    pub file_time: Duration,
}

impl FileSolved {
    /// One line: counts per status, the solve time and `whole`, the time of
    /// the whole run (the process, for the CLI).
    ///
    /// ```
    /// use alhazen::batch::FileSolved;
    /// use std::time::Duration;
    /// let solved = FileSolved {
    ///     rows: 2,
    ///     counts: [alhazen::Status::Lit, alhazen::Status::Inside].into_iter().collect(),
    ///     backend: alhazen::Backend::Cpu,
    ///     adapter: None,
    ///     solve_time: Duration::from_millis(1),
    ///     file_time: Duration::from_millis(3),
    /// };
    /// assert_eq!(
    ///     solved.summary_line(Duration::from_millis(5)),
    ///     "2 receivers: 1 lit, 0 shadowed, 1 inside; solve 1.000 ms, whole run 5.000 ms (cpu)"
    /// );
    /// ```
    pub fn summary_line(&self, whole: Duration) -> String {
        let c = self.counts;
        format!(
            "{} receivers: {} {}, {} {}, {} {}; solve {:.3} ms, whole run {:.3} ms ({})",
            self.rows,
            c.lit,
            Status::Lit.name(),
            c.shadowed,
            Status::Shadowed.name(),
            c.inside,
            Status::Inside.name(),
            self.solve_time.as_secs_f64() * 1e3,
            whole.as_secs_f64() * 1e3,
            match (&self.backend, &self.adapter) {
                (Backend::Gpu, Some(a)) => format!("gpu: {a}"),
                (b, _) => b.name().to_string(),
            }
        )
    }
}

/// Solves the receivers of the `.npy` at `points` for `setup` and writes
/// `normal` and `status` to the `.npz` at `out` (see
/// [`write_solve_npz_streamed`]: atomically, or into a device, a FIFO or
/// stdout for `-`). The header of `points` is checked before anything
/// else; on any error, `out` is left as it was.
///
/// ```
/// use alhazen::{Backend, batch, Light, Setup, Solver, Sphere};
/// use glam::DVec3;
/// let dir = tempfile::tempdir().unwrap();
/// let (points, out) = (dir.path().join("p.npy"), dir.path().join("r.npz"));
/// alhazen::io::write_points_npy(&points, &Default::default(), &[DVec3::new(14.0, 0.0, 4.0)])?;
/// let setup = Setup::new(Sphere::new(DVec3::new(10.0, 0.0, 0.0), 2.0)?, Light::Point(DVec3::new(10.0, 0.0, 6.0)))?;
/// let solved = batch::solve_file(&points, &out, &setup, Backend::Cpu, None, Solver::default(), &Default::default())?;
/// assert_eq!(solved.counts.lit, 1);
/// assert_eq!(alhazen::io::read_npz_f64(&out, "status")?.1, [0.0]);
/// # Ok::<(), alhazen::Error>(())
/// ```
pub fn solve_file(
    points: &Path,
    out: &Path,
    setup: &Setup,
    backend: Backend,
    gpu: Option<&mut GpuSolver>,
    solver: Solver,
    options: &FileOptions,
) -> Result<FileSolved> {
    let start = Instant::now();
    refuse_overwrite(out, &[points])?;
    let reader = PointsReader::open(points)?;
    let rows = reader.len();
    let mut solve =
        PointSolve::new_in(setup, backend, gpu, solver, options.precision)?.reading(points);
    let dtype = match solve.normal_precision() {
        Precision::F32 => DType::F32,
        Precision::F64 => DType::F64,
    };
    let chunk_rows = options.chunk_rows.max(1);
    let progress = &*options.progress;
    progress.add_total(rows);
    let mut counts = StatusCounts::default();
    write_solve_npz_streamed(
        out,
        &options.live,
        rows,
        dtype,
        options.compress,
        |arrays| {
            solve_chunks(
                reader,
                &mut solve,
                chunk_rows,
                progress,
                &mut counts,
                arrays,
            )
        },
    )?;
    progress.finish();
    Ok(FileSolved {
        rows,
        counts,
        backend: solve.backend(),
        adapter: solve.adapter(),
        solve_time: solve.time(),
        file_time: start.elapsed(),
    })
}

/// Chunks of each kind in flight between the threads: one being filled,
/// one waiting, one being used.
const BUFFERS: usize = 3;

/// One solved chunk on its way to the writer.
struct Solved {
    normals: Normals,
    status: Vec<u8>,
}

/// Reads, solves and writes a file's chunks at once: a reader thread, a
/// solver thread, and the `.npz` written here (its writer is not `Send`)
/// as chunks come. The chunks' buffers go round: each thread hands a
/// buffer on and takes back one that the next thread is done with, so that
/// after the first chunks nothing is allocated.
fn solve_chunks(
    mut reader: PointsReader,
    solve: &mut PointSolve<'_>,
    chunk_rows: usize,
    progress: &dyn Progress,
    counts: &mut StatusCounts,
    arrays: &mut SolveArrays<'_, '_>,
) -> Result<()> {
    let normal_precision = solve.normal_precision();
    std::thread::scope(|s| -> Result<()> {
        let (read_tx, read_rx) = sync_channel::<Result<PointsChunk>>(BUFFERS);
        let (read_back, read_free) = sync_channel::<PointsChunk>(BUFFERS);
        let (write_tx, write_rx) = sync_channel::<Solved>(BUFFERS);
        let (write_back, write_free) = sync_channel::<Solved>(BUFFERS);
        for _ in 0..BUFFERS {
            let _ = read_back.send(PointsChunk::new(reader.dtype()));
            let _ = write_back.send(Solved {
                normals: Normals::empty(normal_precision),
                status: Vec::new(),
            });
        }
        s.spawn(move || {
            for mut chunk in read_free {
                let next = match reader.read_rows(&mut chunk, chunk_rows) {
                    Ok(true) => Ok(chunk),
                    Ok(false) => break,
                    Err(e) => Err(e),
                };
                let failed = next.is_err();
                if read_tx.send(next).is_err() || failed {
                    break;
                }
            }
        });
        let solver = s.spawn(move || -> Result<()> {
            for (chunk, mut out) in read_rx.into_iter().zip(write_free) {
                let chunk = chunk?;
                out.normals.resize(chunk.len());
                out.status.resize(chunk.len(), 0);
                solve.solve_into(chunk.receivers(), out.normals.as_mut(), &mut out.status)?;
                let _ = read_back.send(chunk);
                counts.add_codes(&out.status);
                progress.advance(out.status.len() as u64);
                if write_tx.send(out).is_err() {
                    break;
                }
            }
            Ok(())
        });
        let written = write_rx.iter().try_for_each(|chunk| {
            arrays.append(&chunk.normals, &chunk.status)?;
            let _ = write_back.send(chunk);
            Ok(())
        });
        drop(write_rx);
        drop(write_back);
        let solved = solver
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic));
        // A solve error first: a write error after it is its consequence.
        solved.and(written)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::{read_npz_f64, write_points_npy};
    use crate::problem::{Light, Sphere};
    use glam::DVec3;

    #[test]
    fn chunks_of_any_size_give_the_results_of_one_solve() {
        let dir = tempfile::tempdir().unwrap();
        let points: Vec<DVec3> = (0..25)
            .map(|i| {
                let t = i as f64 * 0.7;
                DVec3::new(8.0 * t.cos(), 8.0 * t.sin(), (i as f64 - 12.0) * 0.5)
            })
            .collect();
        let input = dir.path().join("p.npy");
        write_points_npy(&input, &Default::default(), &points).unwrap();
        let setup = Setup::new(
            Sphere::new(DVec3::new(1.0, -2.0, 0.5), 1.5).unwrap(),
            Light::Point(DVec3::new(4.0, 3.0, 2.0)),
        )
        .unwrap();
        let whole =
            crate::solve::solve_with(&setup, &points, Backend::Cpu, None, Solver::default())
                .unwrap();
        let crate::Normals::F64(expected) = &whole.normals else {
            panic!("the CPU writes f64 normals")
        };
        for chunk_rows in [1, 4, 25, 1000] {
            let out = dir.path().join(format!("r{chunk_rows}.npz"));
            let options = FileOptions {
                chunk_rows,
                compress: chunk_rows == 4,
                ..Default::default()
            };
            let solved = solve_file(
                &input,
                &out,
                &setup,
                Backend::Cpu,
                None,
                Solver::default(),
                &options,
            )
            .unwrap();
            assert_eq!(solved.rows, 25);
            assert_eq!(solved.counts, whole.counts());
            let (_, status) = read_npz_f64(&out, "status").unwrap();
            let status: Vec<u8> = status.iter().map(|&s| s as u8).collect();
            assert_eq!(status, whole.status, "{chunk_rows}");
            let (shape, normal) = read_npz_f64(&out, "normal").unwrap();
            assert_eq!(shape, [25, 3]);
            let flat: Vec<f64> = expected.iter().flatten().copied().collect();
            // Bit for bit, NaN where not lit.
            assert!(
                normal
                    .iter()
                    .zip(&flat)
                    .all(|(a, b)| a.to_bits() == b.to_bits()),
                "{chunk_rows}"
            );
        }
    }

    #[test]
    fn a_bad_row_late_in_the_file_leaves_the_earlier_output() {
        let dir = tempfile::tempdir().unwrap();
        let mut points = vec![DVec3::new(0.0, 0.0, 3.0); 10];
        points[8].x = f64::NAN;
        let input = dir.path().join("p.npy");
        write_points_npy(&input, &Default::default(), &points).unwrap();
        let out = dir.path().join("r.npz");
        std::fs::write(&out, b"earlier").unwrap();
        let setup = Setup::new(Sphere::UNIT, Light::Point(DVec3::new(0.0, 0.0, 5.0))).unwrap();
        let options = FileOptions {
            chunk_rows: 3,
            ..Default::default()
        };
        let e = solve_file(
            &input,
            &out,
            &setup,
            Backend::Cpu,
            None,
            Solver::default(),
            &options,
        )
        .unwrap_err();
        assert!(
            matches!(e, crate::Error::NonFiniteReceiver { row: 8, .. }),
            "{e}"
        );
        assert_eq!(std::fs::read(&out).unwrap(), b"earlier");
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            2,
            "no temporary left"
        );
    }
}
