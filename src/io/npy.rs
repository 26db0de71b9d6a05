//! Receivers files: a float32 or float64 array of shape (n, 3), little- or
//! big-endian, C or Fortran order. A row that is not finite rejects the
//! whole file, naming the row.

use std::path::Path;
use std::sync::Arc;

use glam::DVec3;
use npyz::WriterBuilder;

use crate::error::{Error, Result};
use crate::io::atomic::write_atomic;
use crate::io::points::{check_shape, dtype_error, finite_row};
use crate::io::staging::LiveFiles;

/// Reads an (n, 3) float32/float64 `.npy` file of world points, all of it
/// ([`crate::io::PointsReader`] reads one chunk at a time).
pub fn read_points(path: &Path) -> Result<Vec<DVec3>> {
    let mut reader = crate::io::points::PointsReader::open(path)?;
    let mut points = Vec::new();
    let mut chunk = Vec::new();
    while reader.read_chunk(&mut chunk, 1 << 20)? {
        points.append(&mut chunk);
    }
    Ok(points)
}

/// Parses the bytes of an (n, 3) float32/float64 `.npy` file. `path` only
/// names the source in errors. Never panics, whatever the bytes.
pub fn parse_points(path: &Path, bytes: &[u8]) -> Result<Vec<DVec3>> {
    let npy = npyz::NpyFile::new(bytes)
        .map_err(|e| Error::bad_file(path, format!("not a .npy file: {e}")))?;
    let shape = npy.shape().to_vec();
    let n = check_shape(path, &shape)?;
    let item = match npy.dtype() {
        npyz::DType::Plain(ts)
            if ts.type_char() == npyz::TypeChar::Float && matches!(ts.size_field(), 4 | 8) =>
        {
            ts.size_field()
        }
        npyz::DType::Plain(ts) => return Err(dtype_error(path, &ts.to_string())),
        other => {
            return Err(Error::bad_file(
                path,
                format!("expected float32 or float64, found {other:?}"),
            ));
        }
    };
    // Check the declared size against the file before allocating anything.
    let declared = n
        .checked_mul(3 * item)
        .ok_or_else(|| Error::bad_file(path, format!("declared size of {n} rows overflows")))?;
    if declared > bytes.len() as u64 {
        return Err(Error::bad_file(
            path,
            format!(
                "truncated: {n} rows need {declared} bytes of data, the file has {} bytes in all",
                bytes.len()
            ),
        ));
    }
    let fortran = npy.order() == npyz::Order::Fortran;
    let flat: Vec<f64> = if item == 4 {
        npy.into_vec::<f32>()
            .map_err(|e| Error::bad_file(path, e.to_string()))?
            .into_iter()
            .map(f64::from)
            .collect()
    } else {
        npy.into_vec::<f64>()
            .map_err(|e| Error::bad_file(path, e.to_string()))?
    };
    if flat.len() as u64 != 3 * n {
        return Err(Error::bad_file(
            path,
            format!("truncated: expected {} values, read {}", 3 * n, flat.len()),
        ));
    }
    let n = n as usize;
    let mut points = Vec::with_capacity(n);
    for row in 0..n {
        let v = if fortran {
            [flat[row], flat[n + row], flat[2 * n + row]]
        } else {
            [flat[3 * row], flat[3 * row + 1], flat[3 * row + 2]]
        };
        points.push(finite_row(path, row, v)?);
    }
    Ok(points)
}

/// Writes an (n, 3) `.npy` of f64 points, atomically (tests, tools); the
/// temporary file is listed in `live` while it exists.
pub fn write_points_npy(path: &Path, live: &Arc<LiveFiles>, points: &[DVec3]) -> Result<()> {
    write_atomic(path, live, |w| {
        let mut a = npyz::WriteOptions::new()
            .default_dtype()
            .shape(&[points.len() as u64, 3])
            .writer(w)
            .begin_nd()?;
        a.extend(points.iter().flat_map(|p| p.to_array()))?;
        a.finish()
    })
}
