//! `.npz` files: the results of `alhazen solve`, arrays streamed to disk
//! band by band for `alhazen render --npz`, and reading them back.

use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;
use std::sync::Arc;

use npyz::WriterBuilder;
use tempfile::TempPath;

use crate::Normals;
use crate::error::{Error, Result};
use crate::io::atomic::{WriteSeek, temp_file_beside, write_atomic, write_output};
use crate::io::staging::{LiveFiles, LiveGuard};

/// Runs `f` on the array `name` of the `.npz` at `path`.
fn with_array<T>(
    path: &Path,
    name: &str,
    f: impl FnOnce(npyz::NpyFile<npyz::zip::read::ZipFile<'_>>) -> Result<T>,
) -> Result<T> {
    let mut archive =
        npyz::npz::NpzArchive::open(path).map_err(|e| Error::bad_file(path, e.to_string()))?;
    let npy = archive
        .by_name(name)
        .map_err(|e| Error::bad_file(path, e.to_string()))?
        .ok_or_else(|| Error::bad_file(path, format!("no array named {name}")))?;
    f(npy)
}

/// Reads an array back from an `.npz` as f64 values with its shape (tests, tools).
pub fn read_npz_f64(path: &Path, name: &str) -> Result<(Vec<u64>, Vec<f64>)> {
    with_array(path, name, |npy| {
        let shape = npy.shape().to_vec();
        let npyz::DType::Plain(ts) = npy.dtype() else {
            return Err(Error::bad_file(
                path,
                format!("{name}: unexpected dtype {:?}", npy.dtype()),
            ));
        };
        let e = |e: std::io::Error| Error::bad_file(path, e.to_string());
        let widen = |v: Vec<f32>| v.into_iter().map(f64::from).collect();
        let values = match (ts.type_char(), ts.size_field()) {
            (npyz::TypeChar::Float, 4) => widen(npy.into_vec::<f32>().map_err(e)?),
            (npyz::TypeChar::Float, 8) => npy.into_vec::<f64>().map_err(e)?,
            (npyz::TypeChar::Uint, 1) => npy
                .into_vec::<u8>()
                .map_err(e)?
                .into_iter()
                .map(f64::from)
                .collect(),
            _ => {
                return Err(Error::bad_file(
                    path,
                    format!("{name}: unexpected dtype {ts}"),
                ));
            }
        };
        Ok((shape, values))
    })
}

/// The dtype string (e.g. `<f4`) of an array in an `.npz`.
pub fn npz_dtype(path: &Path, name: &str) -> Result<String> {
    with_array(path, name, |npy| {
        Ok(match npy.dtype() {
            npyz::DType::Plain(ts) => ts.to_string(),
            other => format!("{other:?}"),
        })
    })
}

/// The element type of a streamed array.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DType {
    /// uint8.
    U8,
    /// float32.
    F32,
    /// float64.
    F64,
}

type FileNpy<T> = npyz::NpyWriter<T, BufWriter<File>>;

enum NpyWriter {
    U8(FileNpy<u8>),
    F32(FileNpy<f32>),
    F64(FileNpy<f64>),
}

/// One array of an `.npz`, streamed to a temporary `.npy` next to it (a
/// unique name, locked and listed in a [`LiveFiles`] while it exists,
/// removed when dropped): its shape is fixed up front and its values are
/// appended in order. [`write_npz`] puts finished arrays into their
/// `.npz`.
pub struct NpyStream {
    name: String,
    temp: TempPath,
    writer: NpyWriter,
    /// A second handle on the temporary file: it keeps the file's lock
    /// once the writer is finished.
    lock: File,
    /// Lists the temporary file for a signal handler's cleanup.
    live: LiveGuard,
}

impl std::fmt::Debug for NpyStream {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NpyStream")
            .field("name", &self.name)
            .field("temp", &self.temp)
            .finish()
    }
}

fn begin<T: npyz::AutoSerialize, W: Write>(
    file: W,
    shape: &[u64],
) -> std::io::Result<npyz::NpyWriter<T, W>> {
    npyz::WriteOptions::new()
        .default_dtype()
        .shape(shape)
        .writer(file)
        .begin_nd()
}

impl NpyStream {
    /// A temporary `.npy` in the directory of `npz` for the array `name`,
    /// listed in `live` until it is dropped.
    ///
    /// ```
    /// use alhazen::io::{DType, LiveFiles, NpyStream, read_npz_f64, write_npz};
    /// let dir = tempfile::tempdir().unwrap();
    /// let path = dir.path().join("a.npz");
    /// let live = std::sync::Arc::new(LiveFiles::new());
    /// let mut x = NpyStream::create(&path, "x", &[2], DType::F32, &live)?;
    /// x.append([1.0, 2.0].into_iter())?;
    /// write_npz(&path, &live, vec![x])?;
    /// assert_eq!(read_npz_f64(&path, "x")?.1, [1.0, 2.0]);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn create(
        npz: &Path,
        name: &str,
        shape: &[u64],
        dtype: DType,
        live: &Arc<LiveFiles>,
    ) -> Result<NpyStream> {
        let err = |source| Error::Write {
            path: npz.to_path_buf(),
            error: source,
        };
        let (temp, live) = LiveGuard::create(
            live,
            npz,
            || temp_file_beside(npz, &format!("{name}.npy.")),
            |t| t.path(),
        )?;
        let (file, temp) = temp.into_parts();
        let lock = file.try_clone().map_err(err)?;
        let file = BufWriter::new(file);
        let writer = match dtype {
            DType::U8 => NpyWriter::U8(begin(file, shape).map_err(err)?),
            DType::F32 => NpyWriter::F32(begin(file, shape).map_err(err)?),
            DType::F64 => NpyWriter::F64(begin(file, shape).map_err(err)?),
        };
        Ok(NpyStream {
            name: name.to_string(),
            temp,
            writer,
            lock,
            live,
        })
    }

    /// Appends values, converted to the array's dtype (exact for values
    /// that came from that dtype).
    pub fn append(&mut self, values: impl Iterator<Item = f64>) -> std::io::Result<()> {
        match &mut self.writer {
            NpyWriter::U8(w) => w.extend(values.map(|v| v as u8)),
            NpyWriter::F32(w) => w.extend(values.map(|v| v as f32)),
            NpyWriter::F64(w) => w.extend(values),
        }
    }

    /// Ends the array: its name, its file, and what keeps the file locked
    /// and listed while it is read.
    fn finish(self) -> std::io::Result<(String, TempPath, (File, LiveGuard))> {
        match self.writer {
            NpyWriter::U8(w) => w.finish()?,
            NpyWriter::F32(w) => w.finish()?,
            NpyWriter::F64(w) => w.finish()?,
        }
        Ok((self.name, self.temp, (self.lock, self.live)))
    }
}

/// Ends `arrays` and writes them, stored (uncompressed), into the `.npz` at
/// `path`, atomically (its temporary file listed in `live`); their
/// temporary files are removed either way.
pub fn write_npz(path: &Path, live: &Arc<LiveFiles>, arrays: Vec<NpyStream>) -> Result<()> {
    let err = |source| Error::Write {
        path: path.to_path_buf(),
        error: source,
    };
    let finished = arrays
        .into_iter()
        .map(NpyStream::finish)
        .collect::<std::io::Result<Vec<_>>>()
        .map_err(err)?;
    write_atomic(path, live, |w| {
        let mut zip = Zip::new(w);
        // Each array is read back through the handle that holds its lock
        // (a second handle could not read a file locked on Windows, where
        // the lock is mandatory); it shares the writer's offset, so it
        // seeks back to the start.
        for (name, _temp, (lock, _listed)) in &finished {
            let mut file: &File = lock;
            let size = file.metadata()?.len();
            zip.start(name, size, false)?;
            file.seek(std::io::SeekFrom::Start(0))?;
            std::io::copy(&mut file, &mut zip)?;
        }
        zip.finish()
    })
}

/// A zip archive that never finishes itself when dropped: `zip`'s writer
/// would, on drop after a failed write, try to write the central directory
/// again and print `ZipWriter drop failed` on stderr. The unfinished
/// archive's bookkeeping is forgotten instead, once, on that error path.
struct Zip<'w> {
    /// `Some` until dropped.
    zip: Option<npyz::zip::ZipWriter<&'w mut dyn WriteSeek>>,
    finished: bool,
}

impl<'w> Zip<'w> {
    fn new(w: &'w mut dyn WriteSeek) -> Zip<'w> {
        Zip {
            zip: Some(npyz::zip::ZipWriter::new(w)),
            finished: false,
        }
    }

    fn writer(&mut self) -> std::io::Result<&mut npyz::zip::ZipWriter<&'w mut dyn WriteSeek>> {
        self.zip
            .as_mut()
            .ok_or_else(|| std::io::Error::other("the archive is closed"))
    }

    /// Starts the entry of array `name`, of `size` bytes in all.
    fn start(&mut self, name: &str, size: u64, compress: bool) -> std::io::Result<()> {
        let method = if compress {
            npyz::zip::CompressionMethod::Deflated
        } else {
            npyz::zip::CompressionMethod::Stored
        };
        // Deflate can grow incompressible data slightly: leave a margin.
        let bound = if compress {
            size + size / 1000 + (1 << 16)
        } else {
            size
        };
        let options = npyz::zip::write::FileOptions::default()
            .compression_method(method)
            .large_file(bound >= u32::MAX as u64);
        self.writer()?
            .start_file(npyz::npz::file_name_from_array_name(name), options)
            .map_err(std::io::Error::other)
    }

    fn finish(mut self) -> std::io::Result<()> {
        self.writer()?.finish().map_err(std::io::Error::other)?;
        self.finished = true;
        Ok(())
    }
}

impl Drop for Zip<'_> {
    fn drop(&mut self) {
        if !self.finished {
            std::mem::forget(self.zip.take());
        }
    }
}

impl Write for Zip<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.writer()?.write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.writer()?.flush()
    }
}

/// Bytes of an `.npy` header for `shape` and `dtype` (what npyz writes).
fn npy_header_len(shape: &[u64], dtype: DType) -> std::io::Result<u64> {
    Ok(npy_header(shape, dtype)?.len() as u64)
}

fn begin_vec<'a, T: npyz::AutoSerialize>(
    v: &'a mut Vec<u8>,
    shape: &[u64],
) -> std::io::Result<npyz::NpyWriter<T, &'a mut Vec<u8>>> {
    npyz::WriteOptions::new()
        .default_dtype()
        .shape(shape)
        .writer(v)
        .begin_nd()
}

/// The arrays of a streamed solve: [`SolveArrays::append`] takes the
/// results chunk by chunk, in order, and writes their bytes as they are
/// (little-endian, as the headers say).
pub struct SolveArrays<'z, 'w> {
    /// The normals entry: buffered, so that the archive (and its CRC)
    /// sees large writes.
    normal: BufWriter<&'z mut Zip<'w>>,
    dtype: DType,
    status: BufWriter<&'z mut File>,
    rows: u64,
    len: u64,
}

/// Writes `values` as little-endian bytes.
fn write_le<T: bytemuck::Pod>(w: &mut impl Write, values: &[T]) -> std::io::Result<()> {
    if cfg!(target_endian = "little") {
        return w.write_all(bytemuck::cast_slice(values));
    }
    let size = std::mem::size_of::<T>();
    for v in values {
        let mut bytes = bytemuck::bytes_of(v).to_vec();
        for element in bytes.chunks_mut(size.min(8)) {
            element.reverse();
        }
        w.write_all(&bytes)?;
    }
    Ok(())
}

impl SolveArrays<'_, '_> {
    /// Appends one chunk: its normals (of the dtype the file was begun
    /// with) and statuses, one per receiver.
    pub fn append(&mut self, normals: &Normals, status: &[u8]) -> Result<()> {
        let rows = status.len() as u64;
        let bad = |what: &str| Error::InvalidInput(format!("streamed npz: {what}"));
        if self.rows + rows > self.len {
            return Err(bad("more rows than the file was begun with"));
        }
        match (self.dtype, normals) {
            (DType::F32, Normals::F32(n)) if n.len() as u64 == rows => {
                write_le(&mut self.normal, n.as_flattened())?
            }
            (DType::F64, Normals::F64(n)) if n.len() as u64 == rows => {
                write_le(&mut self.normal, n.as_flattened())?
            }
            _ => return Err(bad("normals of another dtype or length than the statuses")),
        }
        self.status.write_all(status)?;
        self.rows += rows;
        Ok(())
    }
}

/// The `.npy` header of an array of `shape` and `dtype`, as npyz writes it.
fn npy_header(shape: &[u64], dtype: DType) -> std::io::Result<Vec<u8>> {
    let mut header = Vec::new();
    match dtype {
        DType::U8 => drop(begin_vec::<u8>(&mut header, shape)?),
        DType::F32 => drop(begin_vec::<f32>(&mut header, shape)?),
        DType::F64 => drop(begin_vec::<f64>(&mut header, shape)?),
    }
    Ok(header)
}

/// Writes the `.npz` of a points solve, `normal` (len, 3) of `dtype` then
/// `status` (len,) uint8, as `fill` produces them chunk by chunk: memory
/// stays bounded by a chunk whatever `len` is. Entries are stored, or
/// deflated with `compress`. The file is written as [`write_output`]
/// writes (atomically, or straight into a device or FIFO, or `-` for
/// stdout); if `fill` fails or delivers other than `len` rows, nothing
/// replaces an earlier file.
///
/// ```
/// use alhazen::Normals;
/// use alhazen::io::{DType, read_npz_f64, write_solve_npz_streamed};
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("out.npz");
/// let live = Default::default();
/// write_solve_npz_streamed(&path, &live, 3, DType::F32, false, |arrays| {
///     arrays.append(&Normals::F32(vec![[0.0, 0.0, 1.0]; 2]), &[0, 0])?;
///     arrays.append(&Normals::F32(vec![[f32::NAN; 3]]), &[1])
/// })?;
/// assert_eq!(read_npz_f64(&path, "status")?.1, [0.0, 0.0, 1.0]);
/// # Ok::<(), alhazen::Error>(())
/// ```
pub fn write_solve_npz_streamed(
    path: &Path,
    live: &Arc<LiveFiles>,
    len: u64,
    dtype: DType,
    compress: bool,
    fill: impl FnOnce(&mut SolveArrays<'_, '_>) -> Result<()>,
) -> Result<()> {
    write_output(path, live, |w| {
        let normal_shape = [len, 3];
        let item = match dtype {
            DType::F32 => 4,
            DType::F64 => 8,
            DType::U8 => {
                return Err(Error::InvalidInput(
                    "streamed npz: normals are float32 or float64".into(),
                ));
            }
        };
        let normal_size = npy_header_len(&normal_shape, dtype)? + 3 * len * item;
        let mut status_spool = tempfile::tempfile()?;
        let mut zip = Zip::new(w);
        zip.start("normal", normal_size, compress)?;
        let rows = {
            let mut normal = BufWriter::with_capacity(1 << 20, &mut zip);
            normal.write_all(&npy_header(&normal_shape, dtype)?)?;
            let mut status = BufWriter::with_capacity(1 << 20, &mut status_spool);
            status.write_all(&npy_header(&[len], DType::U8)?)?;
            let mut arrays = SolveArrays {
                normal,
                dtype,
                status,
                rows: 0,
                len,
            };
            fill(&mut arrays)?;
            arrays.normal.flush()?;
            arrays.status.flush()?;
            arrays.rows
        };
        if rows != len {
            return Err(Error::InvalidInput(format!(
                "streamed npz: {rows} rows written of {len}"
            )));
        }
        let status_size = status_spool.stream_position()?;
        status_spool.rewind()?;
        zip.start("status", status_size, compress)?;
        std::io::copy(&mut status_spool, &mut zip)?;
        zip.finish()?;
        Ok(())
    })
}
