//! What a [`GpuSolver`](crate::GpuSolver) run takes and gives: the job
//! (receivers and parameters), its tiles' results and its timings.

use std::time::Duration;

use glam::DVec3;

use crate::error::{Error, Result};
use crate::gpu::kernel::PackedReceivers;
use crate::gpu::packed::decode_normal;
use crate::gpu::params::KernelParams;
use crate::problem::Status;
use crate::shader::variant::{Output, Precision, ReceiverKind, Variant};

/// Results of one tile (or of a whole run, once concatenated). Vectors of
/// outputs that the variant lacks are empty.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OutputData {
    /// N in xyz, w = 0 (NaN unless lit).
    pub normal: Vec<[f32; 4]>,
    /// Status codes.
    pub mask: Vec<u32>,
    /// World reflection points.
    pub point: Vec<[f32; 4]>,
    /// World path lengths.
    pub path_length: Vec<f32>,
    /// cos θ.
    pub incidence: Vec<f32>,
    /// Reflected irradiance.
    pub irradiance: Vec<f32>,
    /// The f64 outputs of an f64 end-to-end run ([`Precision::F64`]); the
    /// f32 vectors above are then empty (but for `mask`).
    pub wide: WideOutputData,
    /// The normals of a packed-normal run
    /// ([`Variant::with_packed_normals`]), 4 bytes each, decoded by
    /// [`unpack_normal`](crate::gpu::unpack_normal); `normal` is then empty.
    pub packed_normal: Vec<u32>,
}

/// The outputs of an f64 end-to-end run, as [`OutputData`] in f64.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct WideOutputData {
    /// N in xyz, w = 0 (NaN unless lit).
    pub normal: Vec<[f64; 4]>,
    /// World reflection points.
    pub point: Vec<[f64; 4]>,
    /// World path lengths.
    pub path_length: Vec<f64>,
    /// cos θ.
    pub incidence: Vec<f64>,
    /// Reflected irradiance.
    pub irradiance: Vec<f64>,
}

impl OutputData {
    /// The statuses, decoded with the one checked conversion
    /// ([`Status::try_from`]): a code other than 0, 1, 2 is an error.
    pub fn statuses(&self) -> Result<Vec<Status>> {
        self.mask.iter().map(|&m| Status::try_from(m)).collect()
    }

    /// The normals in f64: widened exactly from f32, the f64 ones of an f64
    /// end-to-end run, or the packed ones decoded. Packed normals carry no
    /// NaN: they decode to NaN where the run also has the mask and the
    /// receiver is not lit, and to unit vectors everywhere without it.
    pub fn normals(&self) -> Vec<DVec3> {
        if !self.packed_normal.is_empty() {
            let lit = |k: usize| self.mask.get(k).is_none_or(|&m| m == Status::Lit as u32);
            let decode = |(k, &p): (usize, &u32)| decode_normal(p, lit(k));
            return self.packed_normal.iter().enumerate().map(decode).collect();
        }
        if !self.wide.normal.is_empty() {
            return self
                .wide
                .normal
                .iter()
                .map(|n| DVec3::new(n[0], n[1], n[2]))
                .collect();
        }
        self.normal
            .iter()
            .map(|n| glam::Vec3::new(n[0], n[1], n[2]).as_dvec3())
            .collect()
    }

    pub(crate) fn append(&mut self, other: OutputData) {
        self.normal.extend(other.normal);
        self.mask.extend(other.mask);
        self.point.extend(other.point);
        self.path_length.extend(other.path_length);
        self.incidence.extend(other.incidence);
        self.irradiance.extend(other.irradiance);
        self.wide.normal.extend(other.wide.normal);
        self.wide.point.extend(other.wide.point);
        self.wide.path_length.extend(other.wide.path_length);
        self.wide.incidence.extend(other.wide.incidence);
        self.wide.irradiance.extend(other.wide.irradiance);
        self.packed_normal.extend(other.packed_normal);
    }

    pub(crate) fn set_bytes(&mut self, output: Output, variant: &Variant, bytes: &[u8]) {
        if output == Output::Normal && variant.packed_normals {
            self.packed_normal = bytemuck::pod_collect_to_vec(bytes);
            return;
        }
        if variant.precision == Precision::F64 {
            let w = &mut self.wide;
            match output {
                Output::Normal => w.normal = bytemuck::pod_collect_to_vec(bytes),
                Output::Mask => self.mask = bytemuck::pod_collect_to_vec(bytes),
                Output::Point => w.point = bytemuck::pod_collect_to_vec(bytes),
                Output::PathLength => w.path_length = bytemuck::pod_collect_to_vec(bytes),
                Output::Incidence => w.incidence = bytemuck::pod_collect_to_vec(bytes),
                Output::Irradiance => w.irradiance = bytemuck::pod_collect_to_vec(bytes),
            }
            return;
        }
        match output {
            Output::Normal => self.normal = bytemuck::pod_collect_to_vec(bytes),
            Output::Mask => self.mask = bytemuck::pod_collect_to_vec(bytes),
            Output::Point => self.point = bytemuck::pod_collect_to_vec(bytes),
            Output::PathLength => self.path_length = bytemuck::pod_collect_to_vec(bytes),
            Output::Incidence => self.incidence = bytemuck::pod_collect_to_vec(bytes),
            Output::Irradiance => self.irradiance = bytemuck::pod_collect_to_vec(bytes),
        }
    }
}

/// One tile handed to a sink.
#[derive(Debug)]
pub struct Tile {
    /// Index of the tile's first receiver in the whole job.
    pub first: u64,
    /// Receivers in the tile.
    pub count: usize,
    /// Its results.
    pub data: OutputData,
}

/// What to run: the variant's receivers and the fixed parameters.
#[derive(Debug, Clone, Copy)]
pub struct Job<'a> {
    /// Parameters shared by all tiles. `count` is set per tile; each tile's
    /// offset within the job is added to `first`, so that a grid job with
    /// `first` = k covers grid receivers k.. (0 for a whole grid or points).
    pub params: KernelParams,
    /// Total receivers.
    pub total: u64,
    /// Sphere-local receivers (points variants).
    pub receivers: Option<&'a [[f32; 4]]>,
    /// Sphere-local receivers in f64 (points variants of
    /// [`Precision::F64`], which read these instead of `receivers`).
    pub wide_receivers: Option<&'a [[f64; 4]]>,
    /// Grid table (environment grid variants).
    pub table: Option<&'a [[f32; 2]]>,
    /// Grid table in f64 (environment grid variants of [`Precision::F64`]).
    pub wide_table: Option<&'a [[f64; 2]]>,
}

impl<'a> Job<'a> {
    /// A points job: every one of `receivers`, in their precision, with
    /// `params` (whose `count` the runner sets per tile).
    ///
    /// ```
    /// use alhazen::gpu::{Job, pack_receivers};
    /// use alhazen::{KernelParams, Light, LocalPoint, Precision, Setup, Sphere};
    /// use glam::DVec3;
    /// let setup = Setup::new(Sphere::UNIT, Light::Point(DVec3::new(0.0, 0.0, 3.0))).unwrap();
    /// let packed = pack_receivers(&[LocalPoint::from_local(DVec3::new(2.0, 0.0, 2.0))], Precision::F64);
    /// let job = Job::points(KernelParams::points(&setup, 1.0, 0).unwrap(), &packed);
    /// assert_eq!((job.total, job.receivers, job.wide_receivers.map(<[_]>::len)), (1, None, Some(1)));
    /// ```
    pub fn points(params: KernelParams, receivers: &'a PackedReceivers) -> Job<'a> {
        let (narrow, wide) = match receivers {
            PackedReceivers::F32(v) => (Some(&v[..]), None),
            PackedReceivers::F64(v) => (None, Some(&v[..])),
        };
        Job {
            params,
            total: receivers.len() as u64,
            receivers: narrow,
            wide_receivers: wide,
            table: None,
            wide_table: None,
        }
    }
}

/// Timings of one run.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RunStats {
    /// Sum over tiles of GPU time between the pass's timestamps; `None`
    /// when the adapter has no timestamp queries.
    pub kernel_time: Option<Duration>,
    /// Wall time of the whole run, upload and readback included.
    pub wall_time: Duration,
    /// Number of tiles.
    pub tiles: usize,
}

/// Checks that `job` gives what `variant` reads.
pub(crate) fn check_job(variant: &Variant, job: &Job<'_>) -> Result<()> {
    if variant.textures.is_some() {
        return Err(Error::InvalidInput(format!(
            "{}: the GPU solver reads back buffers; texture outputs are for `Kernel` \
             on your device",
            variant.name()
        )));
    }
    match variant.receivers {
        ReceiverKind::Points => {
            let n = match variant.precision {
                Precision::F32 => job.receivers.map_or(0, |r| r.len() as u64),
                Precision::F64 => job.wide_receivers.map_or(0, |r| r.len() as u64),
            };
            if n != job.total {
                return Err(Error::InvalidInput(format!(
                    "job has {} receivers but total is {}",
                    n, job.total
                )));
            }
        }
        ReceiverKind::PlaneGrid | ReceiverKind::EnvGrid => {
            if job.params.first as u64 + job.total > u32::MAX as u64 {
                return Err(Error::InvalidInput(format!(
                    "a grid of {} receivers from {} exceeds 2^32",
                    job.total, job.params.first
                )));
            }
            let table = match variant.precision {
                Precision::F32 => job.table.map(<[_]>::len),
                Precision::F64 => job.wide_table.map(<[_]>::len),
            };
            if variant.receivers == ReceiverKind::EnvGrid {
                let Some(len) = table else {
                    return Err(Error::InvalidInput(
                        "environment grid without its table".into(),
                    ));
                };
                // Every column's entry, then every row's up to the last one run.
                let width = job.params.width.max(1) as u64;
                let need = width + job.params.first as u64 + job.total.div_ceil(width);
                if (len as u64) < need {
                    return Err(Error::InvalidInput(format!(
                        "the environment grid's table has {len} entries; {} rows from row {} \
                         of width {width} need {need}",
                        job.total.div_ceil(width),
                        job.params.first
                    )));
                }
            }
        }
    }
    Ok(())
}
