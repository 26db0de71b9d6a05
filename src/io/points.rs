//! Receivers files read in chunks: an (n, 3) float32 or float64 `.npy`,
//! little- or big-endian, C or Fortran order, of any length, in memory
//! bounded by the chunk. Every check of [`crate::io::parse_points`] applies,
//! and a row that is not finite is named by its row in the whole file.

use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use glam::DVec3;

use crate::error::{Error, Result};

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
/// write_points_npy(&path, &points)?;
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
    /// One cursor for C order, three (x, y, z columns) for Fortran order.
    cursors: Vec<Cursor>,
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

/// Opens `path` and parses its header: shape, dtype and order, checked.
fn open_header(path: &Path) -> Result<(npyz::NpyFile<BufReader<File>>, u64, PointsDType)> {
    let file = File::open(path).map_err(|e| Error::bad_file(path, io_message(&e)))?;
    let file_len = file
        .metadata()
        .map_err(|e| Error::bad_file(path, io_message(&e)))?
        .len();
    let npy = npyz::NpyFile::new(BufReader::with_capacity(1 << 20, file))
        .map_err(|e| Error::bad_file(path, format!("not a .npy file: {}", io_message(&e))))?;
    let shape = npy.shape().to_vec();
    if shape.len() != 2 || shape[1] != 3 {
        return Err(Error::bad_file(
            path,
            format!("expected an array of shape (n, 3), found {shape:?}"),
        ));
    }
    let n = shape[0];
    let (dtype, item) = match npy.dtype() {
        npyz::DType::Plain(ts) if ts.type_char() == npyz::TypeChar::Float => {
            match ts.size_field() {
                4 => (PointsDType::F32, 4),
                8 => (PointsDType::F64, 8),
                _ => return Err(not_float(path, &ts.to_string())),
            }
        }
        npyz::DType::Plain(ts) => return Err(not_float(path, &ts.to_string())),
        other => return Err(not_float(path, &format!("{other:?}"))),
    };
    // Check the declared size against the file before reading anything.
    let declared = n
        .checked_mul(3 * item)
        .ok_or_else(|| Error::bad_file(path, format!("declared size of {n} rows overflows")))?;
    if declared > file_len {
        return Err(Error::bad_file(
            path,
            format!(
                "truncated: {n} rows need {declared} bytes of data, the file has {file_len} bytes in all"
            ),
        ));
    }
    Ok((npy, n, dtype))
}

fn not_float(path: &Path, found: &str) -> Error {
    Error::bad_file(
        path,
        format!("expected float32 or float64, found dtype '{found}'"),
    )
}

/// An I/O error's message without the doubled "(os error N)" description
/// that `std::io::Error`'s Display gives for some kinds.
pub(crate) fn io_message(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::UnexpectedEof => "truncated: the data ends early".into(),
        std::io::ErrorKind::NotFound => "no such file".into(),
        std::io::ErrorKind::PermissionDenied => "permission denied".into(),
        _ => e.to_string(),
    }
}

fn cursor(npy: npyz::NpyFile<BufReader<File>>, dtype: PointsDType) -> std::io::Result<Cursor> {
    let bad = |e: npyz::DTypeError| std::io::Error::other(e.to_string());
    Ok(match dtype {
        PointsDType::F32 => Cursor::F32(npy.data::<f32>().map_err(bad)?),
        PointsDType::F64 => Cursor::F64(npy.data::<f64>().map_err(bad)?),
    })
}

impl PointsReader {
    /// Opens a points file and checks its header; no data is read yet.
    pub fn open(path: &Path) -> Result<PointsReader> {
        let (npy, len, dtype) = open_header(path)?;
        let err = |e: std::io::Error| Error::bad_file(path, io_message(&e));
        let cursors = if npy.order() == npyz::Order::Fortran && len > 0 {
            // Three cursors, one per column, each on its own file handle.
            let mut cursors = vec![cursor(npy, dtype).map_err(err)?];
            for column in 1..3u64 {
                let (npy, _, _) = open_header(path)?;
                let mut c = cursor(npy, dtype).map_err(err)?;
                match &mut c {
                    Cursor::F32(r) => r.seek_to(column * len),
                    Cursor::F64(r) => r.seek_to(column * len),
                }
                .map_err(err)?;
                cursors.push(c);
            }
            cursors
        } else {
            vec![cursor(npy, dtype).map_err(err)?]
        };
        Ok(PointsReader {
            path: path.to_path_buf(),
            len,
            dtype,
            cursors,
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

    /// Replaces `chunk` with the next at most `max_rows` rows; false when
    /// every row has been read. A row that is not finite is an error naming
    /// its row in the file.
    pub fn read_chunk(&mut self, chunk: &mut Vec<DVec3>, max_rows: usize) -> Result<bool> {
        chunk.clear();
        let rows = (self.len - self.row).min(max_rows as u64) as usize;
        if rows == 0 {
            return Ok(false);
        }
        chunk.reserve(rows);
        let path = &self.path;
        let value = |c: &mut Cursor| -> Result<f64> {
            c.next()
                .unwrap_or_else(|| Err(std::io::ErrorKind::UnexpectedEof.into()))
                .map_err(|e| Error::bad_file(path, io_message(&e)))
        };
        for _ in 0..rows {
            let mut v = [0.0; 3];
            if let [single] = &mut self.cursors[..] {
                for x in &mut v {
                    *x = value(single)?;
                }
            } else {
                for (x, c) in v.iter_mut().zip(&mut self.cursors) {
                    *x = value(c)?;
                }
            }
            if !v.iter().all(|x| x.is_finite()) {
                return Err(Error::NonFiniteReceiver {
                    path: path.clone(),
                    row: self.row as usize,
                    values: v,
                });
            }
            chunk.push(DVec3::from_array(v));
            self.row += 1;
        }
        Ok(true)
    }

    /// Reads every remaining row and checks each, without keeping them: the
    /// validation of a points file before anything is written.
    pub fn check_all(mut self, chunk_rows: usize) -> Result<u64> {
        let mut chunk = Vec::new();
        while self.read_chunk(&mut chunk, chunk_rows)? {}
        Ok(self.len)
    }
}
