//! One chunk of world receivers solved straight into the caller's slices,
//! on either backend: each receiver is read once from the caller's rows,
//! mapped to the sphere, checked and written into the GPU's upload (or
//! handed to the CPU's lanes), and each result is written once into the
//! caller's normals and statuses, in the precision it was computed in.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use glam::DVec3;
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::gpu::GpuSolver;
use crate::gpu::RunStats;
use crate::gpu::params::KernelParams;
use crate::gpu::runner::{TileBytes, UploadRows};
use crate::math::reference::reflection_points_into;
use crate::problem::{BeyondF32, LocalLight, Sphere, Status, local_f32, local_f64};
use crate::shader::variant::{Output, Precision, Variant};
use crate::solve::types::{NormalsMut, Receivers};

/// How rows are named in errors: the file (or argument) they come from and
/// the index of the chunk's first row in it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Rows<'a> {
    pub source: Option<&'a Path>,
    pub first: usize,
}

/// Why a receiver cannot be solved.
enum Bad {
    NotFinite([f64; 3]),
    BeyondF32(BeyondF32),
    /// Finite in the world, but not once mapped to the sphere.
    BeyondF64,
}

impl Rows<'_> {
    fn error(&self, i: usize, bad: Bad) -> Error {
        let row = self.first + i;
        let message = match bad {
            Bad::NotFinite(values) => {
                return Error::NonFiniteReceiver {
                    path: self
                        .source
                        .map_or_else(|| PathBuf::from("receivers"), Path::to_path_buf),
                    row,
                    values,
                };
            }
            Bad::BeyondF32(e) => e.to_string(),
            Bad::BeyondF64 => "is beyond f64 range once mapped to the sphere".to_string(),
        };
        match self.source {
            Some(path) => Error::bad_file(path, format!("row {row} {message}")),
            None => Error::InvalidInput(format!("receiver row {row} {message}")),
        }
    }
}

/// Receiver `i` of `receivers` in sphere-local f64, finite.
#[inline]
fn local(sphere: &Sphere, receivers: &Receivers<'_>, i: usize) -> std::result::Result<DVec3, Bad> {
    let world = receivers.get(i);
    if !world.is_finite() {
        return Err(Bad::NotFinite(world.to_array()));
    }
    let local = sphere.to_local(world);
    if local.is_finite() {
        Ok(local)
    } else {
        Err(Bad::BeyondF64)
    }
}

/// The first receiver that the f64 backends cannot solve: one that is not
/// finite, in the world or once mapped to the sphere.
fn first_bad(sphere: &Sphere, receivers: &Receivers<'_>) -> Option<(usize, Bad)> {
    (0..receivers.len()).find_map(|i| local(sphere, receivers, i).err().map(|b| (i, b)))
}

/// The fast CPU backend on `receivers` into `normals` and `status`. The
/// receivers are checked as the lanes read them; if one is not finite, the
/// first such row is the error (and the outputs are left unspecified).
pub(crate) fn cpu_into(
    sphere: &Sphere,
    light: &LocalLight,
    receivers: Receivers<'_>,
    normals: &mut [[f64; 3]],
    status: &mut [u8],
    rows: Rows<'_>,
) -> Result<()> {
    let bad = AtomicBool::new(false);
    reflection_points_into(
        |i| {
            let l = sphere.to_local(receivers.get(i));
            if !l.is_finite() {
                bad.store(true, Ordering::Relaxed);
            }
            l
        },
        light,
        normals,
        status,
    );
    match bad
        .into_inner()
        .then(|| first_bad(sphere, &receivers))
        .flatten()
    {
        Some((i, b)) => Err(rows.error(i, b)),
        None => Ok(()),
    }
}

/// The GPU kernel of a points solve: the solver, the variant (points,
/// normal and mask) and its parameters, set once for all chunks.
#[derive(Debug)]
pub(crate) struct GpuPoints<'a> {
    pub gpu: &'a mut GpuSolver,
    pub variant: Variant,
    pub params: KernelParams,
}

/// The kernel of `kernel` on `receivers` into `normals` and `status`: each
/// tile's receivers written into its mapped upload as the kernel reads
/// them, each tile's results from the mapped readback into the caller's
/// rows.
pub(crate) fn gpu_into(
    kernel: &mut GpuPoints<'_>,
    sphere: &Sphere,
    receivers: Receivers<'_>,
    mut normals: NormalsMut<'_>,
    status: &mut [u8],
    rows: Rows<'_>,
) -> Result<RunStats> {
    let GpuPoints {
        gpu,
        variant,
        params,
    } = kernel;
    let narrow = variant.precision == Precision::F32;
    let mut fill = |first: u64, upload: &UploadRows<'_>| {
        let first = first as usize;
        let bad = if narrow {
            upload.write::<16, Bad>(&|k| {
                let l = local(sphere, &receivers, first + k)?;
                let v = local_f32(l).map_err(Bad::BeyondF32)?;
                Ok(bytemuck::cast([v.x, v.y, v.z, 0.0]))
            })?
        } else {
            upload.write::<32, Bad>(&|k| {
                let l = local_f64(local(sphere, &receivers, first + k)?);
                Ok(bytemuck::cast(l.extend(0.0).to_array()))
            })?
        };
        match bad {
            Some((k, b)) => Err(rows.error(first + k, b)),
            None => Ok(()),
        }
    };
    let mut read = |tile: TileBytes<'_>| {
        let range = tile.first as usize..tile.first as usize + tile.count;
        read_status(tile.output(Output::Mask), &mut status[range.clone()])?;
        let bytes = tile.output(Output::Normal);
        match &mut normals {
            NormalsMut::F32(n) => read_normals::<f32, 16>(bytes, &mut n[range]),
            NormalsMut::F64(n) => read_normals::<f64, 32>(bytes, &mut n[range]),
        }
        Ok(())
    };
    gpu.run_tiles(
        variant,
        params,
        receivers.len() as u64,
        None,
        &mut fill,
        &mut read,
    )
}

/// Rows a thread unpacks at a time: a tile's rows are split among the
/// cores down to pieces of this size.
const PIECE: usize = 1 << 14;

/// The xyz of each `vec4` of `bytes` (the kernel's normals) into `out`, on
/// all cores.
fn read_normals<T: bytemuck::Pod + Send, const N: usize>(bytes: &[u8], out: &mut [[T; 3]]) {
    out.par_chunks_mut(PIECE)
        .zip(bytes.par_chunks(PIECE * N))
        .for_each(|(out, bytes)| {
            for (o, b) in out.iter_mut().zip(bytes.as_chunks::<N>().0) {
                let v: [T; 4] = bytemuck::pod_read_unaligned(b);
                *o = [v[0], v[1], v[2]];
            }
        });
}

/// The kernel's `u32` statuses of `bytes` as codes into `out`, each checked
/// ([`Status::try_from`]), on all cores.
fn read_status(bytes: &[u8], out: &mut [u8]) -> Result<()> {
    let worst = out
        .par_chunks_mut(PIECE)
        .zip(bytes.par_chunks(PIECE * 4))
        .map(|(out, bytes)| {
            let mut worst = 0u32;
            for (o, b) in out.iter_mut().zip(bytes.as_chunks::<4>().0) {
                let code = u32::from_ne_bytes(*b);
                worst = worst.max(code);
                *o = code as u8;
            }
            worst
        })
        .max()
        .unwrap_or(0);
    Status::try_from(worst).map(|_| ())
}
