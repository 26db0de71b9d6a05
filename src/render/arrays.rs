//! `--npz`: one `.npz` per receiver set and light, every array streamed to
//! a temporary `.npy` band by band and zipped (stored) at the end.

use std::path::PathBuf;
use std::sync::Arc;

use glam::DVec3;

use crate::Backend;
use crate::error::{Error, Result};
use crate::grid::Band;
use crate::io::{DType, LiveFiles, NpyStream, write_npz};
use crate::render::paint::LightResults;
use crate::render::plan::Plan;
use crate::shader::variant::ReceiverKind;

/// One array of a render's `.npz`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Array {
    Receiver,
    Status,
    Normal,
    Point,
    PathLength,
    CosIncidence,
    Irradiance,
    ReferenceNormal,
    ReferenceStatus,
    Error,
}

impl Array {
    fn name(self) -> &'static str {
        match self {
            Array::Receiver => "receiver",
            Array::Status => "status",
            Array::Normal => "normal",
            Array::Point => "point",
            Array::PathLength => "path_length",
            Array::CosIncidence => "incidence",
            Array::Irradiance => "irradiance",
            Array::ReferenceNormal => "reference_normal",
            Array::ReferenceStatus => "reference_status",
            Array::Error => "error",
        }
    }

    fn components(self) -> u64 {
        match self {
            Array::Receiver | Array::Normal | Array::Point | Array::ReferenceNormal => 3,
            _ => 1,
        }
    }

    /// GPU results are stored as the f32 they are; everything computed on
    /// the CPU (and the receivers' world positions) in f64.
    fn dtype(self, gpu: bool) -> DType {
        match self {
            Array::Status | Array::ReferenceStatus => DType::U8,
            Array::Receiver | Array::ReferenceNormal | Array::Error => DType::F64,
            _ if gpu => DType::F32,
            _ => DType::F64,
        }
    }

    fn values(self, r: &LightResults, world: &[DVec3], out: &mut Vec<f64>) {
        out.clear();
        let v3 = |out: &mut Vec<f64>, v: &[DVec3]| out.extend(v.iter().flat_map(|x| x.to_array()));
        let b = &r.band;
        match self {
            Array::Receiver => v3(out, world),
            Array::Status => out.extend(b.status.iter().map(|s| f64::from(s.code()))),
            Array::Normal => v3(out, &b.normal),
            Array::Point => v3(out, &b.point),
            Array::PathLength => out.extend(&b.path_length),
            Array::CosIncidence => out.extend(&b.cos_incidence),
            Array::Irradiance => out.extend(&b.irradiance),
            Array::ReferenceNormal => {
                out.extend(r.reference.iter().flat_map(|x| x.normal.to_array()))
            }
            Array::ReferenceStatus => {
                out.extend(r.reference.iter().map(|x| f64::from(x.status.code())))
            }
            Array::Error => out.extend(&r.error),
        }
    }
}

/// The arrays of one `.npz`.
#[derive(Debug)]
struct NpzSet {
    /// Where the file goes.
    path: PathBuf,
    /// Where it is written until the render commits.
    staged: PathBuf,
    arrays: Vec<(Array, NpyStream)>,
}

/// The `.npz` files of one receiver set, one per light; empty without `--npz`.
#[derive(Debug, Default)]
pub struct NpzFiles {
    sets: Vec<NpzSet>,
    buffer: Vec<f64>,
}

impl NpzFiles {
    /// Starts the files of set `set`: `shape` is (height, width) of a grid
    /// or (n, 1) of points.
    /// Their temporary files are listed in `live`.
    pub fn create(
        plan: &Plan,
        set: &str,
        kind: ReceiverKind,
        shape: [u64; 2],
        live: &Arc<LiveFiles>,
    ) -> Result<NpzFiles> {
        if !plan.npz {
            return Ok(NpzFiles::default());
        }
        let shape: Vec<u64> = match kind {
            ReceiverKind::Points => vec![shape[0]],
            _ => shape.to_vec(),
        };
        let gpu = plan.backend == Backend::Gpu
            && plan.precision == crate::shader::variant::Precision::F32;
        let (w, e) = (plan.wanted, plan.error);
        let arrays: Vec<Array> = [
            (Array::Receiver, true),
            (Array::Status, true),
            (Array::Normal, w.normal),
            (Array::Point, w.point),
            (Array::PathLength, w.path_length),
            (Array::CosIncidence, w.incidence),
            (Array::Irradiance, w.irradiance),
            (Array::ReferenceNormal, e),
            (Array::ReferenceStatus, e),
            (Array::Error, e),
        ]
        .into_iter()
        .filter_map(|(a, on)| on.then_some(a))
        .collect();
        let sets = (0..plan.lights_len())
            .map(|l| {
                let path = plan.npz_path(set, l);
                plan.check_output(&path)?;
                let staged = plan.staged(&path);
                let arrays = arrays
                    .iter()
                    .map(|&a| {
                        let mut shape = shape.clone();
                        if a.components() > 1 {
                            shape.push(a.components());
                        }
                        Ok((
                            a,
                            NpyStream::create(&staged, a.name(), &shape, a.dtype(gpu), live)?,
                        ))
                    })
                    .collect::<Result<_>>()?;
                Ok(NpzSet {
                    path,
                    staged,
                    arrays,
                })
            })
            .collect::<Result<_>>()?;
        Ok(NpzFiles {
            sets,
            buffer: Vec::new(),
        })
    }

    /// Appends one band's results (one per light), with the world
    /// positions of the receivers that were solved.
    pub fn append(&mut self, plan: &Plan, band: &Band, results: &[LightResults]) -> Result<()> {
        if self.sets.is_empty() {
            return Ok(());
        }
        let sphere = plan.lights[0].sphere;
        // The receivers the backend solved: f64 ones for the f64 kernel.
        let positions = if plan.backend == Backend::Gpu
            && plan.precision == crate::shader::variant::Precision::F64
        {
            band.positions_f64()
        } else {
            band.exact_positions()
        };
        let world: Vec<DVec3> = positions.iter().map(|&p| sphere.to_world(p)).collect();
        for (set, r) in self.sets.iter_mut().zip(results) {
            for (a, stream) in &mut set.arrays {
                a.values(r, &world, &mut self.buffer);
                stream
                    .append(self.buffer.iter().copied())
                    .map_err(|source| Error::Write {
                        path: set.path.clone(),
                        error: source,
                    })?;
            }
        }
        Ok(())
    }

    /// Writes every `.npz` (their temporary files listed in `live`);
    /// returns their paths.
    pub fn finish(self, live: &Arc<LiveFiles>) -> Result<Vec<PathBuf>> {
        let mut written = Vec::new();
        for set in self.sets {
            write_npz(
                &set.staged,
                live,
                set.arrays.into_iter().map(|(_, s)| s).collect(),
            )?;
            written.push(set.path);
        }
        Ok(written)
    }
}
