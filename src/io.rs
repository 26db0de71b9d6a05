//! Files: reading receivers from `.npy`, writing `.npz`, and atomic writes.
//!
//! Every output goes through [`write_atomic`]: it is written to a temporary
//! file in the target directory and renamed over the target only when it is
//! complete, so a failed or interrupted run leaves earlier outputs intact
//! and no partial file.
//!
//! Receivers files hold a float32 or float64 array of shape (n, 3), little-
//! or big-endian, C or Fortran order. A row that is not finite rejects the
//! whole file, naming the row.

use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

use glam::DVec3;
use npyz::WriterBuilder;

use crate::error::{Error, Result};

fn bad(path: &Path, message: impl Into<String>) -> Error {
    Error::BadFile {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// Reads an (n, 3) float32/float64 `.npy` file of world points.
pub fn read_points(path: &Path) -> Result<Vec<DVec3>> {
    let bytes = std::fs::read(path).map_err(|e| bad(path, e.to_string()))?;
    parse_points(path, &bytes)
}

/// Parses the bytes of an (n, 3) float32/float64 `.npy` file. `path` only
/// names the source in errors. Never panics, whatever the bytes.
pub fn parse_points(path: &Path, bytes: &[u8]) -> Result<Vec<DVec3>> {
    let npy = npyz::NpyFile::new(bytes).map_err(|e| bad(path, format!("not a .npy file: {e}")))?;
    let shape = npy.shape().to_vec();
    if shape.len() != 2 || shape[1] != 3 {
        return Err(bad(
            path,
            format!("expected an array of shape (n, 3), found {shape:?}"),
        ));
    }
    let n = shape[0];
    let type_str = match npy.dtype() {
        npyz::DType::Plain(ts) => ts.to_string(),
        other => {
            return Err(bad(
                path,
                format!("expected float32 or float64, found {other:?}"),
            ));
        }
    };
    let item = match &type_str[1..] {
        "f4" => 4u64,
        "f8" => 8,
        _ => {
            return Err(bad(
                path,
                format!("expected float32 or float64, found dtype '{type_str}'"),
            ));
        }
    };
    // Check the declared size against the file before allocating anything.
    let declared = n
        .checked_mul(3 * item)
        .ok_or_else(|| bad(path, format!("declared size of {n} rows overflows")))?;
    if declared > bytes.len() as u64 {
        return Err(bad(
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
            .map_err(|e| bad(path, e.to_string()))?
            .into_iter()
            .map(f64::from)
            .collect()
    } else {
        npy.into_vec::<f64>()
            .map_err(|e| bad(path, e.to_string()))?
    };
    if flat.len() as u64 != 3 * n {
        return Err(bad(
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
        if !v.iter().all(|x| x.is_finite()) {
            return Err(Error::NonFiniteReceiver {
                path: path.to_path_buf(),
                row,
                values: v,
            });
        }
        points.push(DVec3::from_array(v));
    }
    Ok(points)
}

/// Writes `path` atomically: `write` fills a temporary file next to it,
/// which is renamed over `path` only if `write` succeeds.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> Result<()> {
    let mut file = AtomicFile::create(path)?;
    write(file.writer()).map_err(|source| Error::Write {
        path: path.to_path_buf(),
        source,
    })?;
    file.commit()
}

/// A file being written atomically: it lives under a temporary name next to
/// its target until [`AtomicFile::commit`] renames it over the target, and
/// it is removed if dropped uncommitted. [`write_atomic`] is this for a
/// single closure; outputs that are streamed piecewise alongside others
/// (the PNG maps of a grid, written band by band) hold one of these each.
#[derive(Debug)]
pub struct AtomicFile {
    path: PathBuf,
    tmp: PathBuf,
    writer: BufWriter<File>,
}

impl AtomicFile {
    /// Creates the temporary file for `path`.
    pub fn create(path: &Path) -> Result<AtomicFile> {
        let err = |source| Error::Write {
            path: path.to_path_buf(),
            source,
        };
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let name = path
            .file_name()
            .ok_or_else(|| err(std::io::Error::other("not a file name")))?;
        let tmp = dir.join(format!(
            ".{}.tmp-{}",
            name.to_string_lossy(),
            std::process::id()
        ));
        let file = File::create(&tmp).map_err(err)?;
        Ok(AtomicFile {
            path: path.to_path_buf(),
            tmp,
            writer: BufWriter::new(file),
        })
    }

    /// The target path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The temporary path the content is written to until commit.
    pub fn temp_path(&self) -> &Path {
        &self.tmp
    }

    /// The writer of the temporary file.
    pub fn writer(&mut self) -> &mut BufWriter<File> {
        &mut self.writer
    }

    /// Flushes and syncs the temporary file and renames it over the target.
    pub fn commit(mut self) -> Result<()> {
        let result = (|| {
            self.writer.flush()?;
            self.writer.get_ref().sync_all()?;
            std::fs::rename(&self.tmp, &self.path)
        })();
        result.map_err(|source| Error::Write {
            path: self.path.clone(),
            source,
        })
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        // Uncommitted (or failed to commit): leave no partial file behind.
        // After a successful rename the temporary name no longer exists.
        let _ = std::fs::remove_file(&self.tmp);
    }
}

/// Fails if `output` names the same file as any of `inputs`.
pub fn refuse_overwrite(output: &Path, inputs: &[&Path]) -> Result<()> {
    let canonical_out = std::fs::canonicalize(output).ok();
    for input in inputs {
        let same = match (&canonical_out, std::fs::canonicalize(input)) {
            (Some(out), Ok(inp)) => *out == inp,
            _ => output == *input,
        };
        if same {
            return Err(Error::OverwritesInput(output.to_path_buf()));
        }
    }
    Ok(())
}

/// Per-receiver normals for an `.npz` file: f32 from the GPU, f64 from the CPU.
#[derive(Debug, Clone, PartialEq)]
pub enum Normals {
    /// float32 normals.
    F32(Vec<[f32; 3]>),
    /// float64 normals.
    F64(Vec<[f64; 3]>),
}

/// Writes `normal` (n, 3) and `status` (n,) uint8 to an `.npz`, atomically.
pub fn write_solve_npz(path: &Path, normals: &Normals, status: &[u8]) -> Result<()> {
    write_atomic(path, |w| write_npz_to(w, normals, status))
}

fn write_npz_to<W: Write + Seek>(w: W, normals: &Normals, status: &[u8]) -> std::io::Result<()> {
    let mut npz = npyz::npz::NpzWriter::new(w);
    let options = npyz::zip::write::FileOptions::default();
    match normals {
        Normals::F32(n) => {
            let mut a = npz
                .array::<f32>("normal", options)?
                .default_dtype()
                .shape(&[n.len() as u64, 3])
                .begin_nd()?;
            a.extend(n.iter().flatten().copied())?;
            a.finish()?;
        }
        Normals::F64(n) => {
            let mut a = npz
                .array::<f64>("normal", options)?
                .default_dtype()
                .shape(&[n.len() as u64, 3])
                .begin_nd()?;
            a.extend(n.iter().flatten().copied())?;
            a.finish()?;
        }
    }
    let mut s = npz
        .array::<u8>("status", options)?
        .default_dtype()
        .shape(&[status.len() as u64])
        .begin_nd()?;
    s.extend(status.iter().copied())?;
    s.finish()?;
    npz.zip_writer().finish()?;
    Ok(())
}

/// Reads an array back from an `.npz` as f64 values with its shape (tests, tools).
pub fn read_npz_f64(path: &Path, name: &str) -> Result<(Vec<u64>, Vec<f64>)> {
    let mut archive = npyz::npz::NpzArchive::open(path).map_err(|e| bad(path, e.to_string()))?;
    let npy = archive
        .by_name(name)
        .map_err(|e| bad(path, e.to_string()))?
        .ok_or_else(|| bad(path, format!("no array named {name}")))?;
    let shape = npy.shape().to_vec();
    let type_str = match npy.dtype() {
        npyz::DType::Plain(ts) => ts.to_string(),
        other => return Err(bad(path, format!("unexpected dtype {other:?}"))),
    };
    let values = match &type_str[1..] {
        "f4" => npy
            .into_vec::<f32>()
            .map_err(|e| bad(path, e.to_string()))?
            .into_iter()
            .map(f64::from)
            .collect(),
        "f8" => npy
            .into_vec::<f64>()
            .map_err(|e| bad(path, e.to_string()))?,
        "u1" => npy
            .into_vec::<u8>()
            .map_err(|e| bad(path, e.to_string()))?
            .into_iter()
            .map(f64::from)
            .collect(),
        _ => return Err(bad(path, format!("unexpected dtype {type_str}"))),
    };
    Ok((shape, values))
}

/// The dtype string (e.g. `<f4`) of an array in an `.npz`.
pub fn npz_dtype(path: &Path, name: &str) -> Result<String> {
    let mut archive = npyz::npz::NpzArchive::open(path).map_err(|e| bad(path, e.to_string()))?;
    let npy = archive
        .by_name(name)
        .map_err(|e| bad(path, e.to_string()))?
        .ok_or_else(|| bad(path, format!("no array named {name}")))?;
    Ok(match npy.dtype() {
        npyz::DType::Plain(ts) => ts.to_string(),
        other => format!("{other:?}"),
    })
}

/// Writes an (n, 3) `.npy` of f64 points, atomically (tests, tools).
pub fn write_points_npy(path: &Path, points: &[DVec3]) -> Result<()> {
    write_atomic(path, |w| {
        let mut a = npyz::WriteOptions::new()
            .default_dtype()
            .shape(&[points.len() as u64, 3])
            .writer(w)
            .begin_nd()?;
        a.extend(points.iter().flat_map(|p| p.to_array()))?;
        a.finish()
    })
}
