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

use crate::error::{Error, Result};
use crate::gpu::device::GpuContext;
use crate::gpu::job::{Job, OutputData, RunStats, Tile, check_job};
use crate::gpu::kernel::{Kernel, MAX_WORKGROUPS_PER_DIMENSION, output_index};
use crate::gpu::params::KernelParams;
use crate::gpu::slots::{InFlight, ReadLayout, ReadTile, Slot};
use crate::shader::variant::{Output, Precision, ReceiverKind, Variant};

/// Upper bound on receivers per tile, whatever the device allows: 4 Mi
/// receivers is 64 MiB per `vec4` output, which keeps host memory bounded.
pub const MAX_TILE_RECEIVERS: u32 = 1 << 22;

/// Kernels compiled on one device, cached by variant, and the device
/// buffers that every run reuses.
///
/// A run is cut into tiles that stay within the device's binding limits,
/// each tile's size set by the widest element of the variant (32 bytes for
/// f64 normals and receivers). [`TILES_IN_FLIGHT`] tiles are in flight at
/// once: while the GPU runs tile k, the host reads tile k − 1 back and
/// writes tile k + 1's receivers straight into its mapped upload buffer.
/// Every output of a tile lies in one readback buffer, mapped with one
/// poll. The buffers, staging buffers and bind groups are kept from run to
/// run and grown only when a run needs larger tiles
/// ([`GpuSolver::resident_bytes`]).
///
/// ```no_run
/// use alhazen::GpuSolver;
/// use alhazen::gpu::Job;
/// use alhazen::Precision;
/// use alhazen::gpu::pack_receivers;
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
/// let receivers = pack_receivers(&[earth.local(WorldPoint(DVec3::new(0.0, 0.0, 6.371e6 + 10.0)))], Precision::F64);
/// let job = Job::points(KernelParams::points(&setup, 1.0, 0)?, &receivers);
/// let (data, stats) = gpu.run_collect(&variant, &job)?;
/// println!("N = {:?} in {:?}", data.wide.normal[0], stats.wall_time);
/// # Ok::<(), alhazen::Error>(())
/// ```
#[derive(Debug)]
pub struct GpuSolver {
    /// The device everything runs on.
    pub context: GpuContext,
    kernels: HashMap<Variant, Kernel>,
    /// Upper bound on receivers per tile; lowered by tests to exercise
    /// tiling. The device's limits and [`MAX_TILE_RECEIVERS`] bound it too.
    pub tile_receivers: u32,
    slots: Vec<Slot>,
    /// The environment grid's table, shared by the slots, and a number
    /// that changes whenever the buffer does.
    table: Option<(wgpu::Buffer, u64)>,
}

// A solver moves between threads and sits behind a Python object.
const _: () = {
    const fn send_sync<T: Send + Sync>() {}
    send_sync::<GpuSolver>();
};

/// Tiles in flight at once in a [`GpuSolver`] run.
pub const TILES_IN_FLIGHT: usize = 2;

/// A run is cut into at least this many tiles, so that uploads and
/// readbacks overlap the kernel, unless the tiles would then fall under
/// [`MIN_PIPELINED_TILE`] receivers.
const PIPELINE_TILES: u64 = 4;

/// The smallest tile a run is cut into for the sake of overlap.
const MIN_PIPELINED_TILE: u64 = 1 << 16;

/// One tile as read back: the mapped bytes of its outputs, in the layout
/// and precision the kernel wrote them.
pub(crate) struct TileBytes<'a> {
    /// Index of the tile's first receiver in the run.
    pub first: u64,
    /// Receivers in the tile.
    pub count: usize,
    bytes: &'a [u8],
    layout: ReadLayout,
}

impl TileBytes<'_> {
    /// The bytes of `output` (empty if the variant lacks it).
    pub fn output(&self, output: Output) -> &[u8] {
        let i = output_index(output);
        match self.layout.range(i, self.count as u64) {
            Some(r) => &self.bytes[r.start as usize..r.end as usize],
            None => &[],
        }
    }
}

/// What fills a tile's upload: the index of its first receiver, and its
/// mapped upload buffer, to be written row by row (all of them).
pub(crate) type Fill<'f> = dyn FnMut(u64, &UploadRows<'_>) -> Result<()> + 'f;

/// Rows a thread writes into a mapped upload at a time: a tile's rows are
/// split among the cores down to pieces of this size.
const UPLOAD_PIECE: usize = 1 << 14;

/// A tile's mapped upload buffer: `rows` rows of `N` bytes from offset 0,
/// written through views of disjoint ranges, so that the cores can share
/// the work.
pub(crate) struct UploadRows<'a> {
    buffer: &'a wgpu::Buffer,
    /// Rows in the tile.
    pub rows: usize,
}

impl UploadRows<'_> {
    /// Writes `row(k)` into row `k` of the upload for every row of the tile,
    /// on all cores. Returns the first row that `row` refuses, with why
    /// (that row is zeroed).
    pub fn write<const N: usize, E: Send>(
        &self,
        row: &(dyn Fn(usize) -> std::result::Result<[u8; N], E> + Sync),
    ) -> Result<Option<(usize, E)>> {
        self.write_range(0..self.rows, row)
    }

    fn write_range<const N: usize, E: Send>(
        &self,
        rows: std::ops::Range<usize>,
        row: &(dyn Fn(usize) -> std::result::Result<[u8; N], E> + Sync),
    ) -> Result<Option<(usize, E)>> {
        if rows.len() > UPLOAD_PIECE {
            let mid = rows.start + rows.len() / 2;
            let (a, b) = rayon::join(
                || self.write_range(rows.start..mid, row),
                || self.write_range(mid..rows.end, row),
            );
            return Ok(a?.or(b?));
        }
        let bytes = (rows.start * N) as u64..(rows.end * N) as u64;
        if bytes.is_empty() {
            return Ok(None);
        }
        let mut view = self
            .buffer
            .slice(bytes)
            .get_mapped_range_mut()
            .map_err(|e| Error::Gpu(format!("upload: {e}")))?;
        let (out, _) = view.slice(..).into_chunks::<N>();
        let mut refused = None;
        out.write_iter(rows.map(|k| {
            row(k).unwrap_or_else(|e| {
                refused.get_or_insert((k, e));
                [0; N]
            })
        }));
        Ok(refused)
    }

    /// Copies `bytes` (the whole tile) into the upload.
    pub fn copy(&self, bytes: &[u8]) -> Result<()> {
        let mut view = self
            .buffer
            .slice(..bytes.len().max(4) as u64)
            .get_mapped_range_mut()
            .map_err(|e| Error::Gpu(format!("upload: {e}")))?;
        view.slice(..bytes.len()).copy_from_slice(bytes);
        Ok(())
    }
}

/// What takes each tile as it is read back, in order.
pub(crate) type Read<'f> = dyn FnMut(TileBytes<'_>) -> Result<()> + 'f;

impl GpuSolver {
    /// A solver on `context`, with tiles as large as the device allows.
    pub fn new(context: GpuContext) -> GpuSolver {
        GpuSolver {
            context,
            kernels: HashMap::new(),
            tile_receivers: MAX_TILE_RECEIVERS,
            slots: Vec::new(),
            table: None,
        }
    }

    /// Opens the default device ([`GpuContext::new`]).
    pub fn open() -> Result<GpuSolver> {
        Ok(GpuSolver::new(GpuContext::new()?))
    }

    /// A solver on a device and queue that the caller made (an engine's
    /// own): [`GpuSolver::new`] on [`GpuContext::from_device`]. Its
    /// buffers and pipelines live on that device, beside the engine's.
    ///
    /// ```no_run
    /// # fn main() -> alhazen::Result<()> {
    /// # let engine = alhazen::GpuContext::new()?;
    /// # let (device, queue) = (&engine.device, &engine.queue);
    /// // `device` and `queue`: your engine's `wgpu::Device` and `wgpu::Queue`.
    /// let mut solver = alhazen::GpuSolver::from_device(device.clone(), queue.clone());
    /// # Ok(())
    /// # }
    /// ```
    pub fn from_device(device: wgpu::Device, queue: wgpu::Queue) -> GpuSolver {
        GpuSolver::new(GpuContext::from_device(device, queue))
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

    /// Bytes of device buffers kept between runs: the tiles' upload, input,
    /// output and readback buffers and the grid table. A run that fits in
    /// them allocates none.
    ///
    /// ```no_run
    /// let gpu = alhazen::GpuSolver::open()?;
    /// assert_eq!(gpu.resident_bytes(), 0); // nothing run yet
    /// # Ok::<(), alhazen::Error>(())
    /// ```
    pub fn resident_bytes(&self) -> u64 {
        let table = self.table.as_ref().map_or(0, |t| t.0.size());
        table + self.slots.iter().map(Slot::bytes).sum::<u64>()
    }

    /// Device buffers created for runs so far (tile buffers and grid
    /// tables): it stays put from run to run once the largest tile has been
    /// seen, as [`GpuSolver::resident_bytes`] does.
    ///
    /// ```no_run
    /// let gpu = alhazen::GpuSolver::open()?;
    /// assert_eq!(gpu.buffers_created(), 0);
    /// # Ok::<(), alhazen::Error>(())
    /// ```
    pub fn buffers_created(&self) -> u64 {
        let tables = self.table.as_ref().map_or(0, |t| t.1);
        tables + self.slots.iter().map(|s| s.created).sum::<u64>()
    }

    /// Receivers per tile of a run of `total` receivers of `variant` on
    /// grids of `width` columns: within the binding limit at the variant's
    /// widest stride, the buffer limit for the readback of all its outputs
    /// and [`GpuSolver::tile_receivers`], and cut so that a
    /// large run has several tiles in flight; whole rows for grids.
    pub fn tile_len(&self, variant: &Variant, width: u32, total: u64) -> u64 {
        let limits = self.context.device.limits();
        let max_binding = limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size);
        let points = variant.receivers == ReceiverKind::Points;
        let stride = variant
            .outputs
            .iter()
            .map(|&o| variant.stride(o))
            .chain(points.then(|| variant.receiver_stride()))
            .max()
            .unwrap_or(16);
        let cap = (max_binding / stride)
            .min(ReadLayout::max_capacity(variant, limits.max_buffer_size))
            .min(self.tile_receivers as u64)
            .min(MAX_TILE_RECEIVERS as u64)
            .max(1);
        let len = cap.min(total.div_ceil(PIPELINE_TILES).max(MIN_PIPELINED_TILE));
        if points {
            return len;
        }
        let width = width.max(1) as u64;
        (len / width).clamp(1, MAX_WORKGROUPS_PER_DIMENSION as u64) * width
    }

    /// Runs `job` tile by tile and hands each tile to `sink` in order.
    pub fn run(
        &mut self,
        variant: &Variant,
        job: &Job<'_>,
        mut sink: impl FnMut(Tile) -> Result<()>,
    ) -> Result<RunStats> {
        check_job(variant, job)?;
        let stride = variant.receiver_stride() as usize;
        let receivers: &[u8] = match variant.precision {
            Precision::F32 => bytemuck::cast_slice(job.receivers.unwrap_or(&[])),
            Precision::F64 => bytemuck::cast_slice(job.wide_receivers.unwrap_or(&[])),
        };
        let table: Option<&[u8]> = match variant.precision {
            Precision::F32 => job.table.map(bytemuck::cast_slice),
            Precision::F64 => job.wide_table.map(bytemuck::cast_slice),
        };
        let mut fill = |first: u64, upload: &UploadRows<'_>| {
            let start = first as usize * stride;
            upload.copy(&receivers[start..start + upload.rows * stride])
        };
        let mut read = |tile: TileBytes<'_>| {
            let mut data = OutputData::default();
            for &o in &variant.outputs {
                data.set_bytes(o, variant, tile.output(o));
            }
            sink(Tile {
                first: tile.first,
                count: tile.count,
                data,
            })
        };
        self.run_tiles(variant, &job.params, job.total, table, &mut fill, &mut read)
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

    /// The table of an environment grid in the shared buffer, grown if
    /// needed: the buffer and its number.
    fn upload_table(&mut self, bytes: &[u8]) -> (&wgpu::Buffer, u64) {
        let ctx = &self.context;
        let size = (bytes.len() as u64).max(16).next_multiple_of(4);
        if self.table.as_ref().is_none_or(|t| t.0.size() < size) {
            let id = self.table.take().map_or(1, |(old, id)| {
                old.destroy();
                id + 1
            });
            let buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("alhazen grid table"),
                size,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            self.table = Some((buffer, id));
        }
        let (buffer, id) = self.table.as_ref().expect("set above");
        ctx.queue.write_buffer(buffer, 0, bytes);
        (buffer, *id)
    }

    /// Everything a run of tiles of up to `capacity` receivers needs, made
    /// or grown where missing: the kernel, the grid table, the slots, their
    /// buffers and bind groups.
    fn prepare(
        &mut self,
        variant: &Variant,
        params: &KernelParams,
        capacity: u64,
        table: Option<&[u8]>,
    ) -> Result<()> {
        self.kernel(variant)?;
        let table = match (variant.receivers, table) {
            (ReceiverKind::EnvGrid, Some(bytes)) => Some(self.upload_table(bytes).1),
            _ => None,
        };
        while self.slots.len() < TILES_IN_FLIGHT {
            let slot = Slot::new(&self.context, self.slots.len());
            self.slots.push(slot);
        }
        let table = table.zip(self.table.as_ref()).map(|(id, t)| (&t.0, id));
        // The bindings are checked once, for the largest tile.
        let mut check = *params;
        check.count = capacity as u32;
        check.first = 0;
        let kernel = &self.kernels[variant];
        for slot in self.slots.iter_mut() {
            slot.reserve(&self.context, variant, capacity);
            slot.bind_group(&self.context, kernel, &check, table)?;
        }
        Ok(())
    }

    /// The pipelined run: `total` receivers of `variant` with `params` (its
    /// `count` set per tile, and `first` advanced per tile for grids),
    /// receivers written by `fill` into each tile's upload (points) or read
    /// from `table` (environment grids), each tile handed to `read` as it
    /// comes back, in order. On an error, the tiles in flight are waited
    /// for and dropped, and the buffers stay usable.
    pub(crate) fn run_tiles(
        &mut self,
        variant: &Variant,
        params: &KernelParams,
        total: u64,
        table: Option<&[u8]>,
        fill: &mut Fill<'_>,
        read: &mut Read<'_>,
    ) -> Result<RunStats> {
        let start = Instant::now();
        let tile_len = self.tile_len(variant, params.width, total);
        let capacity = total.min(tile_len);
        self.prepare(variant, params, capacity, table)?;
        let GpuSolver {
            context: ctx,
            kernels,
            slots,
            ..
        } = self;
        let kernel = &kernels[variant];
        let mut ticks = ctx.has_timestamps().then_some(0u64);
        let tiles = pipeline(
            ctx,
            kernel,
            slots,
            Tiles {
                params,
                total,
                tile_len,
                layout: ReadLayout::new(variant, capacity),
            },
            fill,
            &mut |tile: &InFlight, bytes: &[u8], t: Option<u64>| {
                if let (Some(sum), Some(t)) = (ticks.as_mut(), t) {
                    *sum += t;
                }
                read(TileBytes {
                    first: tile.first,
                    count: tile.count as usize,
                    bytes,
                    layout: tile.layout,
                })
            },
        );
        let tiles = match tiles {
            Ok(n) => n,
            Err(e) => {
                for slot in slots.iter_mut() {
                    let _ = slot.finish(ctx, &mut |_, _, _| Ok(()));
                }
                return Err(e);
            }
        };
        let period = ctx.queue.get_timestamp_period() as f64;
        Ok(RunStats {
            kernel_time: ticks.map(|t| Duration::from_secs_f64(t as f64 * period * 1e-9)),
            wall_time: start.elapsed(),
            tiles,
        })
    }
}

/// How a run is cut into tiles.
struct Tiles<'a> {
    params: &'a KernelParams,
    total: u64,
    tile_len: u64,
    layout: ReadLayout,
}

/// Submits every tile, each in the next slot once that slot's previous
/// tile is read back, then reads back the last ones: the number of tiles.
fn pipeline(
    ctx: &GpuContext,
    kernel: &Kernel,
    slots: &mut [Slot],
    tiles: Tiles<'_>,
    fill: &mut Fill<'_>,
    read: &mut ReadTile<'_>,
) -> Result<usize> {
    let variant = kernel.variant();
    let points = variant.receivers == ReceiverKind::Points;
    let width = tiles.params.width.max(1) as u64;
    let (mut first, mut k) = (0u64, 0usize);
    while first < tiles.total {
        let count = (tiles.total - first).min(tiles.tile_len);
        let slot = &mut slots[k % slots.len()];
        slot.finish(ctx, read)?;
        let upload_bytes = if points {
            count * variant.receiver_stride()
        } else {
            0
        };
        if upload_bytes > 0 {
            let upload = UploadRows {
                buffer: slot.upload_buffer(ctx)?,
                rows: count as usize,
            };
            fill(first, &upload)?;
        }
        let mut params = *tiles.params;
        params.count = count as u32;
        if !points {
            // Grids: the tile's first row, counted from the job's first row.
            params.first = tiles.params.first + (first / width) as u32;
        }
        slot.submit(ctx, kernel, &params, first, upload_bytes, tiles.layout)?;
        first += count;
        k += 1;
    }
    for j in 0..slots.len() {
        let n = slots.len();
        slots[(k + j) % n].finish(ctx, read)?;
    }
    Ok(k)
}
