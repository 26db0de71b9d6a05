//! Convenience layer over [`Kernel`]: uploads, tiles, dispatches, times and
//! reads back. This is what the CLI, the maps and the tests use; engines that
//! keep results on the GPU use [`Kernel::record`] directly.
//!
//! Work is split into tiles so that any number of receivers runs within the
//! device's storage-binding limit (128 MiB on lavapipe) and the 65535
//! workgroups per dimension, and so that host memory per tile is bounded.
//! Each tile is handed to a sink as soon as it is read back, so a caller can
//! stream a huge grid to disk.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use glam::DVec3;

use crate::error::{Error, Result};
use crate::gpu::device::GpuContext;
use crate::gpu::kernel::{Kernel, KernelBindings, MAX_WORKGROUPS_PER_DIMENSION};
use crate::gpu::params::KernelParams;
use crate::problem::Status;
use crate::shader::variant::{Output, Precision, ReceiverKind, Variant};

/// Upper bound on receivers per tile, whatever the device allows: 4 Mi
/// receivers is 64 MiB per `vec4` output, which keeps host memory bounded.
pub const MAX_TILE_RECEIVERS: u32 = 1 << 22;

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

    /// The normals in f64: widened exactly from f32, or the f64 ones of an
    /// f64 end-to-end run.
    pub fn normals(&self) -> Vec<DVec3> {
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

    fn append(&mut self, other: OutputData) {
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
    }

    fn set_bytes(&mut self, output: Output, precision: Precision, bytes: &[u8]) {
        if precision == Precision::F64 {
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

/// Kernels compiled on one device, cached by variant.
///
/// ```no_run
/// use alhazen::GpuSolver;
/// use alhazen::gpu::Job;
/// use alhazen::Precision;
/// use alhazen::gpu::pack_receivers_f64;
/// use alhazen::{KernelParams, Light, LightKind, Output, ReceiverKind, Setup, Sphere, Variant, WorldPoint};
/// use glam::DVec3;
/// let earth = Sphere::new(DVec3::ZERO, 6.371e6)?;
/// let setup = Setup::new(earth, Light::Point(DVec3::new(0.0, 1e7, 2.4e7)))?;
/// let light = setup.local_light()?;
/// let mut gpu = GpuSolver::open()?;
/// // f64 end to end: f64 receivers in, f64 normals out (needs SHADER_F64).
/// let variant = Variant::new(ReceiverKind::Points, &[Output::Normal, Output::Mask])?
///     .with_light(LightKind::of(&light))
///     .with_precision(Precision::F64);
/// let receivers = pack_receivers_f64(&[earth.local(WorldPoint(DVec3::new(0.0, 0.0, 6.371e6 + 10.0)))]);
/// let job = Job {
///     params: KernelParams::points(&light, &earth, 1.0, 0),
///     total: 1,
///     receivers: None,
///     wide_receivers: Some(&receivers),
///     table: None,
///     wide_table: None,
/// };
/// let (data, stats) = gpu.run_collect(&variant, &job)?;
/// println!("N = {:?} in {:?}", data.wide.normal[0], stats.wall_time);
/// # Ok::<(), alhazen::Error>(())
/// ```
#[derive(Debug)]
pub struct GpuSolver {
    /// The device everything runs on.
    pub context: GpuContext,
    kernels: HashMap<Variant, Kernel>,
    /// Receivers per tile; lowered by tests to exercise tiling.
    pub tile_receivers: u32,
}

impl GpuSolver {
    /// A solver on `context`, with tiles as large as the device allows.
    pub fn new(context: GpuContext) -> GpuSolver {
        let limits = context.device.limits();
        let max_binding = limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size);
        let by_binding = (max_binding / 16).min(u32::MAX as u64) as u32;
        GpuSolver {
            context,
            kernels: HashMap::new(),
            tile_receivers: by_binding.min(MAX_TILE_RECEIVERS),
        }
    }

    /// Opens the default device ([`GpuContext::new`]).
    pub fn open() -> Result<GpuSolver> {
        Ok(GpuSolver::new(GpuContext::new()?))
    }

    /// The kernel for `variant`, compiled on first use; returns the compile
    /// time when it was compiled now.
    pub fn kernel(&mut self, variant: &Variant) -> Result<(&Kernel, Option<Duration>)> {
        let mut compiled = None;
        if !self.kernels.contains_key(variant) {
            let start = Instant::now();
            let kernel = Kernel::new(&self.context.device, variant)?;
            compiled = Some(start.elapsed());
            self.kernels.insert(variant.clone(), kernel);
        }
        let kernel = self
            .kernels
            .get(variant)
            .ok_or_else(|| Error::Gpu("kernel cache".into()))?;
        Ok((kernel, compiled))
    }

    /// Number of compiled variants in the cache.
    pub fn cached_variants(&self) -> usize {
        self.kernels.len()
    }

    /// Runs `job` tile by tile and hands each tile to `sink` in order.
    pub fn run(
        &mut self,
        variant: &Variant,
        job: &Job<'_>,
        mut sink: impl FnMut(Tile) -> Result<()>,
    ) -> Result<RunStats> {
        let start = Instant::now();
        check_job(variant, job)?;
        let mut tile_len = self.tile_receivers.max(1) as u64;
        if variant.receivers != ReceiverKind::Points {
            // Grid tiles are whole rows, at most 65535 of them.
            let width = job.params.width.max(1) as u64;
            let rows = (tile_len / width).clamp(1, MAX_WORKGROUPS_PER_DIMENSION as u64);
            tile_len = rows * width;
        }
        self.kernel(variant)?;
        let kernel = &self.kernels[variant];
        let buffers = TileBuffers::new(&self.context, variant, job, job.total.min(tile_len));
        let mut stats = RunStats {
            kernel_time: buffers.queries.is_some().then_some(Duration::ZERO),
            ..Default::default()
        };
        let mut first = 0u64;
        while first < job.total {
            let count = (job.total - first).min(tile_len);
            let (data, ticks) = buffers.run_tile(&self.context, kernel, job, first, count)?;
            if let (Some(total), Some(t)) = (stats.kernel_time.as_mut(), ticks) {
                *total += t;
            }
            sink(Tile {
                first,
                count: count as usize,
                data,
            })?;
            stats.tiles += 1;
            first += count;
        }
        stats.wall_time = start.elapsed();
        Ok(stats)
    }

    /// Runs `job` and concatenates all tiles.
    pub fn run_collect(
        &mut self,
        variant: &Variant,
        job: &Job<'_>,
    ) -> Result<(OutputData, RunStats)> {
        let mut all = OutputData::default();
        let stats = self.run(variant, job, |tile| {
            all.append(tile.data);
            Ok(())
        })?;
        Ok((all, stats))
    }
}

/// The device buffers of a run, reused by every tile: the input (receivers
/// or grid table), one storage and one staging buffer per output, and the
/// timestamp queries when the device has them.
struct TileBuffers {
    label: String,
    input: Option<wgpu::Buffer>,
    outputs: Vec<(Output, wgpu::Buffer, wgpu::Buffer)>,
    queries: Option<(wgpu::QuerySet, wgpu::Buffer, wgpu::Buffer)>,
}

impl TileBuffers {
    fn new(ctx: &GpuContext, variant: &Variant, job: &Job<'_>, tile_cap: u64) -> TileBuffers {
        let device = &ctx.device;
        let label = format!("alhazen {}", variant.name());
        let input = match (variant.receivers, job.receivers, job.table) {
            (ReceiverKind::Points, _, _) => Some(storage(
                device,
                &label,
                tile_cap.max(1) * variant.receiver_stride(),
                true,
            )),
            (ReceiverKind::EnvGrid, _, _) => {
                let bytes: &[u8] = match variant.precision {
                    Precision::F32 => bytemuck::cast_slice(job.table.unwrap_or(&[])),
                    Precision::F64 => bytemuck::cast_slice(job.wide_table.unwrap_or(&[])),
                };
                let buffer = storage(device, &label, (bytes.len() as u64).max(16), true);
                ctx.queue.write_buffer(&buffer, 0, bytes);
                Some(buffer)
            }
            _ => None,
        };
        let outputs = variant
            .outputs
            .iter()
            .map(|&o| {
                let size = tile_cap.max(1) * variant.stride(o);
                (
                    o,
                    storage(device, &label, size, false),
                    staging(device, &label, size),
                )
            })
            .collect();
        let queries = ctx.has_timestamps().then(|| {
            let set = device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some(&label),
                ty: wgpu::QueryType::Timestamp,
                count: 2,
            });
            let resolve = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(&label),
                size: 16,
                usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            });
            (set, resolve, staging(device, &label, 16))
        });
        TileBuffers {
            label,
            input,
            outputs,
            queries,
        }
    }

    /// Uploads, records, submits and reads back one tile of `count`
    /// receivers from `first`; returns its results and GPU time.
    fn run_tile(
        &self,
        ctx: &GpuContext,
        kernel: &Kernel,
        job: &Job<'_>,
        first: u64,
        count: u64,
    ) -> Result<(OutputData, Option<Duration>)> {
        let variant = kernel.variant();
        let receivers = variant.receivers;
        let range = first as usize..(first + count) as usize;
        if let (Some(buffer), ReceiverKind::Points) = (&self.input, receivers) {
            let bytes: &[u8] = match variant.precision {
                Precision::F32 => bytemuck::cast_slice(&job.receivers.unwrap_or(&[])[range]),
                Precision::F64 => bytemuck::cast_slice(&job.wide_receivers.unwrap_or(&[])[range]),
            };
            ctx.queue.write_buffer(buffer, 0, bytes);
        }
        let mut params = job.params;
        params.count = count as u32;
        // Grids: the tile's first row, counted from the job's first row.
        if receivers != ReceiverKind::Points {
            params.first = job.params.first + (first / job.params.width.max(1) as u64) as u32;
        }
        let mut bindings = KernelBindings {
            receivers: self.input.as_ref().map(|b| b.as_entire_buffer_binding()),
            ..Default::default()
        };
        for (o, buffer, _) in &self.outputs {
            bindings = bindings.with_output(*o, buffer.as_entire_buffer_binding());
        }
        let device = &ctx.device;
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some(&self.label),
        });
        match &self.queries {
            Some((set, _, _)) => {
                kernel.record_timed(device, &mut encoder, &params, &bindings, set, 0)?
            }
            None => kernel.record(device, &mut encoder, &params, &bindings)?,
        }
        for (o, buffer, stage) in &self.outputs {
            encoder.copy_buffer_to_buffer(buffer, 0, stage, 0, count * variant.stride(*o));
        }
        if let Some((set, resolve, stage)) = &self.queries {
            encoder.resolve_query_set(set, 0..2, resolve, 0);
            encoder.copy_buffer_to_buffer(resolve, 0, stage, 0, 16);
        }
        ctx.queue.submit([encoder.finish()]);
        let mut data = OutputData::default();
        for (o, _, stage) in &self.outputs {
            let bytes = read_buffer(ctx, stage, count * variant.stride(*o))?;
            data.set_bytes(*o, variant.precision, &bytes);
        }
        let time = match &self.queries {
            Some((_, _, stage)) => {
                let ticks: [u64; 2] = bytemuck::pod_read_unaligned(&read_buffer(ctx, stage, 16)?);
                let ns = ticks[1].saturating_sub(ticks[0]) as f64
                    * ctx.queue.get_timestamp_period() as f64;
                Some(Duration::from_secs_f64(ns * 1e-9))
            }
            None => None,
        };
        Ok((data, time))
    }
}

fn check_job(variant: &Variant, job: &Job<'_>) -> Result<()> {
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
                Precision::F32 => job.table.is_some(),
                Precision::F64 => job.wide_table.is_some(),
            };
            if variant.receivers == ReceiverKind::EnvGrid && !table {
                return Err(Error::InvalidInput(
                    "environment grid without its table".into(),
                ));
            }
        }
    }
    Ok(())
}

fn storage(device: &wgpu::Device, label: &str, size: u64, input: bool) -> wgpu::Buffer {
    let usage = if input {
        wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST
    } else {
        wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC
    };
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size.next_multiple_of(4),
        usage,
        mapped_at_creation: false,
    })
}

fn staging(device: &wgpu::Device, label: &str, size: u64) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size.next_multiple_of(4),
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// Maps the first `len` bytes of a staging buffer, copies them out and unmaps.
fn read_buffer(ctx: &GpuContext, buffer: &wgpu::Buffer, len: u64) -> Result<Vec<u8>> {
    if len == 0 {
        return Ok(Vec::new());
    }
    let slice = buffer.slice(..len);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    ctx.wait()?;
    rx.recv()
        .map_err(|e| Error::Readback(e.to_string()))?
        .map_err(|e| Error::Readback(e.to_string()))?;
    let bytes = slice
        .get_mapped_range()
        .map_err(|e| Error::Readback(e.to_string()))?
        .to_vec();
    buffer.unmap();
    Ok(bytes)
}

/// Copies a whole `COPY_SRC` buffer back to the host: one submit and a
/// blocking wait. A convenience for examples and tests; [`Kernel::record`]
/// itself never reads back.
pub fn download(context: &GpuContext, buffer: &wgpu::Buffer) -> Result<Vec<u8>> {
    let size = buffer.size();
    let stage = staging(&context.device, "alhazen download", size);
    let mut encoder = context
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("alhazen download"),
        });
    encoder.copy_buffer_to_buffer(buffer, 0, &stage, 0, size);
    context.queue.submit([encoder.finish()]);
    read_buffer(context, &stage, size)
}
