//! Receivers files read in chunks: an (n, 3) float32 or float64 `.npy`,
//! little- or big-endian, C or Fortran order, of any length, in memory
//! bounded by the chunk. Every check of [`crate::io::parse_points`] applies,
//! and a row that is not finite is named by its row in the whole file.

use std::fs::File;
use std::io::{BufReader, Read, Seek};
use std::path::{Path, PathBuf};

use glam::DVec3;

use crate::error::{Error, Result, io_message};
use crate::solve::Receivers;

/// The element type of a points file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PointsDType {
    /// float32.
    F32,
    /// float64.
    F64,
}

/// One column cursor (Fortran order) or the whole array (C order).
enum Cursor {
    F32(npyz::NpyReader<f32, BufReader<File>>),
    F64(npyz::NpyReader<f64, BufReader<File>>),
}

impl Cursor {
    fn next(&mut self) -> Option<std::io::Result<f64>> {
        match self {
            Cursor::F32(r) => r.next().map(|v| v.map(f64::from)),
            Cursor::F64(r) => r.next(),
        }
    }
}

/// A `.npy` file of world receivers, read chunk by chunk.
///
/// ```
/// use alhazen::io::{PointsReader, write_points_npy};
/// use glam::DVec3;
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("points.npy");
/// let points: Vec<DVec3> = (0..5).map(|i| DVec3::splat(i as f64)).collect();
/// write_points_npy(&path, &Default::default(), &points)?;
/// let mut reader = PointsReader::open(&path)?;
/// assert_eq!(reader.len(), 5);
/// let mut chunk = Vec::new();
/// assert!(reader.read_chunk(&mut chunk, 3)?);
/// assert_eq!(chunk, points[..3]);
/// assert!(reader.read_chunk(&mut chunk, 3)?);
/// assert_eq!(chunk, points[3..]);
/// assert!(!reader.read_chunk(&mut chunk, 3)?);
/// # Ok::<(), alhazen::Error>(())
/// ```
pub struct PointsReader {
    path: PathBuf,
    len: u64,
    dtype: PointsDType,
    data: Data,
    /// Rows read for [`PointsReader::read_chunk`], or to be converted.
    scratch: PointsChunk,
    row: u64,
}

impl std::fmt::Debug for PointsReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PointsReader")
            .field("path", &self.path)
            .field("len", &self.len)
            .field("dtype", &self.dtype)
            .field("row", &self.row)
            .finish()
    }
}

/// A points file opened at its data: the header, the reader after it, the
/// rows, the element type, and whether the values are in this machine's
/// byte order.
struct Opened {
    header: npyz::NpyHeader,
    reader: BufReader<File>,
    len: u64,
    dtype: PointsDType,
    native: bool,
}

/// Opens `path` and parses its header: shape, dtype and order, checked.
fn open_header(path: &Path) -> Result<Opened> {
    let file = File::open(path).map_err(|e| Error::bad_file(path, io_message(&e)))?;
    let metadata = file
        .metadata()
        .map_err(|e| Error::bad_file(path, io_message(&e)))?;
    // A pipe or a device has no length to check the header against.
    let file_len = metadata.is_file().then_some(metadata.len());
    let mut reader = BufReader::with_capacity(1 << 20, file);
    let header = npyz::NpyHeader::from_reader(&mut reader)
        .map_err(|e| Error::bad_file(path, format!("not a .npy file: {}", io_message(&e))))?;
    let n = check_shape(path, header.shape())?;
    let (dtype, item, native) = match header.dtype() {
        npyz::DType::Plain(ts) if ts.type_char() == npyz::TypeChar::Float => {
            let native = ts.endianness() == npyz::Endianness::of_machine();
            match ts.size_field() {
                4 => (PointsDType::F32, 4, native),
                8 => (PointsDType::F64, 8, native),
                _ => return Err(dtype_error(path, &ts.to_string())),
            }
        }
        npyz::DType::Plain(ts) => return Err(dtype_error(path, &ts.to_string())),
        other => return Err(dtype_error(path, &format!("{other:?}"))),
    };
    // Check the declared size against the file before reading anything.
    let declared = n
        .checked_mul(3 * item)
        .ok_or_else(|| Error::bad_file(path, format!("declared size of {n} rows overflows")))?;
    // (A pipe has no length and cannot tell its position.)
    if let Some(file_len) = file_len {
        let data_offset = reader
            .stream_position()
            .map_err(|e| Error::bad_file(path, io_message(&e)))?;
        let data_len = file_len.saturating_sub(data_offset);
        if declared > data_len {
            return Err(Error::bad_file(
                path,
                format!(
                    "truncated: {n} rows need {declared} bytes of data, the file has {data_len}"
                ),
            ));
        }
    }
    Ok(Opened {
        header,
        reader,
        len: n,
        dtype,
        native,
    })
}

fn cursor(npy: npyz::NpyFile<BufReader<File>>, dtype: PointsDType) -> std::io::Result<Cursor> {
    let bad = |e: npyz::DTypeError| std::io::Error::other(e.to_string());
    Ok(match dtype {
        PointsDType::F32 => Cursor::F32(npy.data::<f32>().map_err(bad)?),
        PointsDType::F64 => Cursor::F64(npy.data::<f64>().map_err(bad)?),
    })
}

impl Opened {
    fn into_npy(self) -> npyz::NpyFile<BufReader<File>> {
        npyz::NpyFile::with_header(self.header, self.reader)
    }
}

/// How the data of a points file is read.
enum Data {
    /// C order, this machine's byte order: bytes straight into the chunk.
    Raw(BufReader<File>),
    /// One cursor for C order, three (x, y, z columns) for Fortran order.
    Cursors(Vec<Cursor>),
}

/// Rows of a points file as read ([`PointsReader::read_rows`]), in its
/// element type: what the solver reads, without a conversion
/// ([`PointsChunk::receivers`]).
#[derive(Debug, Clone, PartialEq)]
pub enum PointsChunk {
    /// float32 rows.
    F32(Vec<[f32; 3]>),
    /// float64 rows.
    F64(Vec<[f64; 3]>),
}

impl PointsChunk {
    /// An empty chunk of `dtype`.
    pub fn new(dtype: PointsDType) -> PointsChunk {
        match dtype {
            PointsDType::F32 => PointsChunk::F32(Vec::new()),
            PointsDType::F64 => PointsChunk::F64(Vec::new()),
        }
    }

    /// Rows in the chunk.
    pub fn len(&self) -> usize {
        match self {
            PointsChunk::F32(v) => v.len(),
            PointsChunk::F64(v) => v.len(),
        }
    }

    /// True for no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The rows as the solver takes them.
    pub fn receivers(&self) -> Receivers<'_> {
        match self {
            PointsChunk::F32(v) => Receivers::F32(v),
            PointsChunk::F64(v) => Receivers::F64(v),
        }
    }

    /// Sets the number of rows, keeping the allocation.
    fn resize(&mut self, rows: usize) {
        match self {
            PointsChunk::F32(v) => v.resize(rows, [0.0; 3]),
            PointsChunk::F64(v) => v.resize(rows, [0.0; 3]),
        }
    }

    /// Row `i` from f64 values (exact for values read as float32).
    fn set(&mut self, i: usize, row: [f64; 3]) {
        match self {
            PointsChunk::F32(v) => v[i] = row.map(|x| x as f32),
            PointsChunk::F64(v) => v[i] = row,
        }
    }

    /// The rows of `other`, of the same length, converted.
    fn convert_from(&mut self, other: &PointsChunk) {
        let rows = other.receivers();
        for i in 0..rows.len() {
            self.set(i, rows.get(i).to_array());
        }
    }
}

impl PointsReader {
    /// Opens a points file and checks its header; no data is read yet.
    pub fn open(path: &Path) -> Result<PointsReader> {
        let opened = open_header(path)?;
        let (len, dtype) = (opened.len, opened.dtype);
        let err = |e: std::io::Error| Error::bad_file(path, io_message(&e));
        let fortran = opened.header.order() == npyz::Order::Fortran && len > 0;
        let data = if !fortran && opened.native {
            // C order in this machine's byte order: rows are read as bytes
            // straight into the chunk.
            Data::Raw(opened.reader)
        } else if fortran {
            if !std::fs::metadata(path).is_ok_and(|m| m.is_file()) {
                return Err(Error::bad_file(
                    path,
                    "Fortran-order data is read column by column, which needs a regular file, not a pipe",
                ));
            }
            // Three cursors, one per column, each on its own file handle.
            let mut cursors = vec![cursor(opened.into_npy(), dtype).map_err(err)?];
            for column in 1..3u64 {
                let mut c = cursor(open_header(path)?.into_npy(), dtype).map_err(err)?;
                match &mut c {
                    Cursor::F32(r) => r.seek_to(column * len),
                    Cursor::F64(r) => r.seek_to(column * len),
                }
                .map_err(err)?;
                cursors.push(c);
            }
            Data::Cursors(cursors)
        } else {
            Data::Cursors(vec![cursor(opened.into_npy(), dtype).map_err(err)?])
        };
        Ok(PointsReader {
            path: path.to_path_buf(),
            len,
            dtype,
            data,
            scratch: PointsChunk::new(dtype),
            row: 0,
        })
    }

    /// Rows in the file.
    pub fn len(&self) -> u64 {
        self.len
    }

    /// True for a file of no rows.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The element type of the file.
    pub fn dtype(&self) -> PointsDType {
        self.dtype
    }

    /// Rows read so far.
    pub fn rows_read(&self) -> u64 {
        self.row
    }

    /// Replaces `chunk` with the next at most `max_rows` rows, as they are
    /// in the file (float32 or float64, converted to the chunk's type if it
    /// is the other one); false when every row has been read. The rows are
    /// not checked: the solver checks each as it reads it
    /// ([`PointSolve::solve_into`](crate::solve::PointSolve::solve_into)).
    /// A chunk reused from call to call is allocated once; a file in C
    /// order and this machine's byte order is read straight into it.
    ///
    /// ```
    /// use alhazen::io::{PointsChunk, PointsDType, PointsReader, write_points_npy};
    /// use glam::DVec3;
    /// let dir = tempfile::tempdir().unwrap();
    /// let path = dir.path().join("points.npy");
    /// write_points_npy(&path, &Default::default(), &[DVec3::new(1.0, 2.0, 3.0); 5])?;
    /// let mut reader = PointsReader::open(&path)?;
    /// let mut chunk = PointsChunk::new(reader.dtype());
    /// assert!(reader.read_rows(&mut chunk, 3)?);
    /// assert_eq!(chunk, PointsChunk::F64(vec![[1.0, 2.0, 3.0]; 3]));
    /// assert!(reader.read_rows(&mut chunk, 3)?);
    /// assert_eq!(chunk.len(), 2);
    /// assert!(!reader.read_rows(&mut chunk, 3)?);
    /// # Ok::<(), alhazen::Error>(())
    /// ```
    pub fn read_rows(&mut self, chunk: &mut PointsChunk, max_rows: usize) -> Result<bool> {
        let rows = (self.len - self.row).min(max_rows as u64) as usize;
        chunk.resize(rows);
        if rows == 0 {
            return Ok(false);
        }
        let path = &self.path;
        let err = |e: std::io::Error| Error::bad_file(path, io_message(&e));
        match (&mut self.data, &mut *chunk) {
            (Data::Raw(r), PointsChunk::F32(v)) if self.dtype == PointsDType::F32 => {
                r.read_exact(bytemuck::cast_slice_mut(v)).map_err(err)?
            }
            (Data::Raw(r), PointsChunk::F64(v)) if self.dtype == PointsDType::F64 => {
                r.read_exact(bytemuck::cast_slice_mut(v)).map_err(err)?
            }
            (Data::Raw(r), chunk) => {
                // The file's type differs from the chunk's: read, convert.
                self.scratch.resize(rows);
                match &mut self.scratch {
                    PointsChunk::F32(v) => r.read_exact(bytemuck::cast_slice_mut(v)),
                    PointsChunk::F64(v) => r.read_exact(bytemuck::cast_slice_mut(v)),
                }
                .map_err(err)?;
                chunk.convert_from(&self.scratch);
            }
            (Data::Cursors(cursors), chunk) => {
                let mut value = |c: usize| -> Result<f64> {
                    let cursor = if cursors.len() == 1 {
                        &mut cursors[0]
                    } else {
                        &mut cursors[c]
                    };
                    cursor
                        .next()
                        .unwrap_or_else(|| Err(std::io::ErrorKind::UnexpectedEof.into()))
                        .map_err(err)
                };
                for i in 0..rows {
                    let row = [value(0)?, value(1)?, value(2)?];
                    chunk.set(i, row);
                }
            }
        }
        self.row += rows as u64;
        Ok(true)
    }

    /// Replaces `chunk` with the next at most `max_rows` rows as points;
    /// false when every row has been read. A row that is not finite is an
    /// error naming its row in the file.
    pub fn read_chunk(&mut self, chunk: &mut Vec<DVec3>, max_rows: usize) -> Result<bool> {
        chunk.clear();
        let first = self.row as usize;
        let mut rows = std::mem::replace(&mut self.scratch, PointsChunk::new(self.dtype));
        let more = self.read_rows(&mut rows, max_rows);
        let converted = more.and_then(|more| {
            let receivers = rows.receivers();
            chunk.reserve(receivers.len());
            for i in 0..receivers.len() {
                let p = receivers.get(i);
                chunk.push(finite_row(&self.path, first + i, p.to_array())?);
            }
            Ok(more)
        });
        self.scratch = rows;
        converted
    }

    /// Reads every remaining row and checks each, without keeping them: the
    /// validation of a points file before anything is written.
    pub fn check_all(mut self, chunk_rows: usize) -> Result<u64> {
        let mut chunk = Vec::new();
        while self.read_chunk(&mut chunk, chunk_rows)? {}
        Ok(self.len)
    }
}

/// Checks the shape of an array of receivers, (n, 3), and returns n.
/// `source` names the array in the error: a file, or an argument such as
/// `points` in the Python package.
///
/// ```
/// use std::path::Path;
/// use alhazen::io::check_shape;
/// assert_eq!(check_shape(Path::new("points"), &[4, 3]).unwrap(), 4);
/// let e = check_shape(Path::new("points"), &[4, 2]).unwrap_err();
/// assert_eq!(e.to_string(), "points: expected an array of shape (n, 3), found [4, 2]");
/// ```
pub fn check_shape(source: &Path, shape: &[u64]) -> Result<u64> {
    match shape {
        &[n, 3] => Ok(n),
        _ => Err(Error::bad_file(
            source,
            format!("expected an array of shape (n, 3), found {shape:?}"),
        )),
    }
}

/// The error for receivers of element type `type_str` (a numpy type
/// string such as `<i8`), which is neither float32 nor float64.
///
/// ```
/// use std::path::Path;
/// let e = alhazen::io::dtype_error(Path::new("points"), "<i8");
/// assert_eq!(e.to_string(), "points: expected float32 or float64, found dtype '<i8'");
/// ```
pub fn dtype_error(source: &Path, type_str: &str) -> Error {
    Error::bad_file(
        source,
        format!("expected float32 or float64, found dtype '{type_str}'"),
    )
}

/// Receiver `row` of `source` as a point, or [`Error::NonFiniteReceiver`]
/// naming the row if a coordinate is NaN or infinite.
///
/// ```
/// use std::path::Path;
/// use alhazen::io::finite_row;
/// assert!(finite_row(Path::new("points"), 0, [1.0, 2.0, 3.0]).is_ok());
/// let e = finite_row(Path::new("points"), 7, [1.0, f64::NAN, 3.0]).unwrap_err();
/// assert_eq!(e.to_string(), "points: row 7 is not finite: [1.0, NaN, 3.0]");
/// ```
pub fn finite_row(source: &Path, row: usize, values: [f64; 3]) -> Result<DVec3> {
    if values.iter().all(|x| x.is_finite()) {
        Ok(DVec3::from_array(values))
    } else {
        Err(Error::NonFiniteReceiver {
            path: source.to_path_buf(),
            row,
            values,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use npyz::WriterBuilder;

    /// An (n, 3) file of `dtype` in `order` holding `points`.
    fn write(path: &Path, points: &[[f64; 3]], fortran: bool, f32: bool) {
        let n = points.len() as u64;
        let values: Vec<f64> = if fortran {
            (0..3)
                .flat_map(|c| points.iter().map(move |p| p[c]))
                .collect()
        } else {
            points.iter().flatten().copied().collect()
        };
        let file = std::io::BufWriter::new(File::create(path).unwrap());
        let order = if fortran {
            npyz::Order::Fortran
        } else {
            npyz::Order::C
        };
        if f32 {
            write_values(file, n, order, values.iter().map(|&v| v as f32));
        } else {
            write_values(file, n, order, values.iter().copied());
        }
    }

    fn write_values<T: npyz::AutoSerialize>(
        file: impl std::io::Write,
        n: u64,
        order: npyz::Order,
        values: impl Iterator<Item = T>,
    ) {
        let mut w = npyz::WriteOptions::new()
            .default_dtype()
            .shape(&[n, 3])
            .order(order)
            .writer(file)
            .begin_nd()
            .unwrap();
        w.extend(values).unwrap();
        w.finish().unwrap();
    }

    fn read_all(path: &Path, chunk_rows: usize) -> Result<Vec<DVec3>> {
        let mut reader = PointsReader::open(path)?;
        let (mut all, mut chunk) = (Vec::new(), Vec::new());
        while reader.read_chunk(&mut chunk, chunk_rows)? {
            assert!(chunk.len() <= chunk_rows);
            all.extend_from_slice(&chunk);
        }
        Ok(all)
    }

    #[test]
    fn every_order_dtype_and_chunk_size_reads_the_same_rows() {
        let dir = tempfile::tempdir().unwrap();
        let points: Vec<[f64; 3]> = (0..10)
            .map(|i| [i as f64, 0.5 * i as f64, -(i as f64) - 0.25])
            .collect();
        let expected: Vec<DVec3> = points.iter().map(|&p| DVec3::from_array(p)).collect();
        for fortran in [false, true] {
            for f32 in [false, true] {
                let path = dir.path().join(format!("p-{fortran}-{f32}.npy"));
                write(&path, &points, fortran, f32);
                let whole = crate::io::npy::read_points(&path).unwrap();
                assert_eq!(whole, expected);
                for chunk_rows in [1, 3, 10, 64] {
                    assert_eq!(
                        read_all(&path, chunk_rows).unwrap(),
                        expected,
                        "{path:?} {chunk_rows}"
                    );
                }
            }
        }
    }

    /// Every row through `read_rows`, as points.
    fn read_rows_all(path: &Path, chunk_rows: usize, chunk: &mut PointsChunk) -> Vec<DVec3> {
        let mut reader = PointsReader::open(path).unwrap();
        let mut all = Vec::new();
        while reader.read_rows(chunk, chunk_rows).unwrap() {
            assert!(chunk.len() <= chunk_rows);
            let rows = chunk.receivers();
            all.extend((0..rows.len()).map(|i| rows.get(i)));
        }
        assert!(chunk.is_empty());
        all
    }

    #[test]
    fn rows_read_as_they_are_in_every_order_dtype_byte_order_and_chunk_type() {
        let dir = tempfile::tempdir().unwrap();
        let points: Vec<[f64; 3]> = (0..11)
            .map(|i| [i as f64 * 0.25, -3.5 * i as f64, 1e30 * i as f64])
            .collect();
        let expected: Vec<DVec3> = points.iter().map(|&p| DVec3::from_array(p)).collect();
        let narrow: Vec<DVec3> = expected.iter().map(|p| p.as_vec3().as_dvec3()).collect();
        for fortran in [false, true] {
            for f32 in [false, true] {
                let path = dir.path().join(format!("r-{fortran}-{f32}.npy"));
                write(&path, &points, fortran, f32);
                let want = if f32 { &narrow } else { &expected };
                for dtype in [PointsDType::F32, PointsDType::F64] {
                    for chunk_rows in [1, 4, 11, 64] {
                        let mut chunk = PointsChunk::new(dtype);
                        let got = read_rows_all(&path, chunk_rows, &mut chunk);
                        if dtype == PointsDType::F64 || f32 {
                            assert_eq!(&got, want, "{path:?} {dtype:?} {chunk_rows}");
                        } else {
                            // f64 rows into a float32 chunk: rounded once.
                            assert_eq!(got, narrow, "{path:?} {dtype:?} {chunk_rows}");
                        }
                    }
                }
            }
        }
        // Big-endian float64, C order: read value by value.
        let path = dir.path().join("big.npy");
        let header = "{'descr': '>f8', 'fortran_order': False, 'shape': (11, 3), }";
        let header = format!("{header:<117}\n");
        let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
        bytes.extend((header.len() as u16).to_le_bytes());
        bytes.extend(header.as_bytes());
        bytes.extend(points.iter().flatten().flat_map(|v| v.to_be_bytes()));
        std::fs::write(&path, bytes).unwrap();
        let mut chunk = PointsChunk::new(PointsDType::F64);
        assert_eq!(read_rows_all(&path, 4, &mut chunk), expected);
    }

    #[test]
    fn a_bad_row_is_named_by_its_row_in_the_file_whatever_the_chunk() {
        let dir = tempfile::tempdir().unwrap();
        let mut points = vec![[1.0, 2.0, 3.0]; 9];
        points[7][2] = f64::INFINITY;
        for fortran in [false, true] {
            let path = dir.path().join(format!("bad-{fortran}.npy"));
            write(&path, &points, fortran, false);
            for chunk_rows in [1, 4, 100] {
                let e = read_all(&path, chunk_rows).unwrap_err();
                assert!(
                    matches!(e, Error::NonFiniteReceiver { row: 7, .. }),
                    "{e} ({chunk_rows})"
                );
            }
        }
    }

    #[test]
    fn truncated_and_empty_files() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.npy");
        write(&path, &[[1.0, 2.0, 3.0]; 4], false, false);
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() - 8]).unwrap();
        let e = PointsReader::open(&path).unwrap_err().to_string();
        assert!(e.contains("truncated"), "{e}");
        write(&path, &[], false, true);
        let reader = PointsReader::open(&path).unwrap();
        assert!(reader.is_empty());
        assert_eq!(read_all(&path, 5).unwrap(), []);
    }
}
