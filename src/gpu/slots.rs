//! The device resources of [`GpuSolver`](crate::GpuSolver), kept across
//! runs: one [`Slot`] per tile in flight, each with its upload, input,
//! output, readback and uniform buffers, its timestamp queries and a bind
//! group per variant, all grown when a run needs more and never rebuilt
//! otherwise.
//!
//! A slot's readback buffer holds the tile's timestamps at offset 0 and
//! every output of the variant after them ([`ReadLayout`]), so that one map
//! and one poll read a whole tile back.

use std::collections::HashMap;
use std::sync::{Arc, OnceLock};

use crate::error::{Error, Result};
use crate::gpu::bind::KernelBindGroup;
use crate::gpu::device::GpuContext;
use crate::gpu::kernel::{Kernel, KernelBindings};
use crate::gpu::params::KernelParams;
use crate::shader::variant::{Output, Precision, ReceiverKind, Variant};

/// Alignment of each output's region in a readback buffer.
const REGION_ALIGN: u64 = 256;

/// Bytes of the two timestamps at the start of a readback buffer.
const TIMESTAMP_BYTES: u64 = 16;

/// What takes a tile as it is read back: the tile, its mapped readback
/// bytes and its GPU time in timestamp ticks.
pub(crate) type ReadTile<'f> = dyn FnMut(&InFlight, &[u8], Option<u64>) -> Result<()> + 'f;

/// A pending `map_async`: its callback's result arrives here (a lock, not a
/// channel, so that the solver stays `Sync`).
type MapWait = Arc<OnceLock<std::result::Result<(), wgpu::BufferAsyncError>>>;

/// Where each output of a tile lies in a slot's readback buffer, for tiles
/// of up to `capacity` receivers.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ReadLayout {
    /// Byte offset of each output, indexed like [`Output::ALL`]; `None`
    /// for outputs the variant lacks.
    offsets: [Option<u64>; 6],
    /// Bytes per receiver of each output.
    strides: [u64; 6],
    /// Bytes the buffer needs.
    pub(crate) size: u64,
}

impl ReadLayout {
    pub(crate) fn new(variant: &Variant, capacity: u64) -> ReadLayout {
        let mut offsets = [None; 6];
        let mut strides = [0; 6];
        let mut end = REGION_ALIGN;
        for (i, o) in Output::ALL.iter().enumerate() {
            if variant.has(*o) {
                offsets[i] = Some(end);
                strides[i] = variant.stride(*o);
                end = (end + capacity.max(1) * strides[i]).next_multiple_of(REGION_ALIGN);
            }
        }
        ReadLayout {
            offsets,
            strides,
            size: end,
        }
    }

    /// The most receivers per tile whose layout fits in a buffer of
    /// `max_size` bytes: every region but the first adds its receivers'
    /// bytes and at most `REGION_ALIGN` of rounding.
    pub(crate) fn max_capacity(variant: &Variant, max_size: u64) -> u64 {
        let outputs = Output::ALL.iter().filter(|&&o| variant.has(o));
        let stride: u64 = outputs.clone().map(|&o| variant.stride(o)).sum();
        let regions = 1 + outputs.count() as u64;
        max_size.saturating_sub(regions * REGION_ALIGN) / stride.max(1)
    }

    /// The byte range of output `i` for a tile of `count` receivers.
    pub(crate) fn range(&self, i: usize, count: u64) -> Option<std::ops::Range<u64>> {
        self.offsets[i].map(|o| o..o + count * self.strides[i])
    }

    /// The end of the bytes a tile of `count` receivers fills.
    fn end(&self, count: u64) -> u64 {
        (0..6)
            .filter_map(|i| self.range(i, count))
            .map(|r| r.end)
            .max()
            .unwrap_or(TIMESTAMP_BYTES)
            .max(TIMESTAMP_BYTES)
    }
}

/// The state of a slot's upload buffer.
#[derive(Debug)]
enum Upload {
    /// None yet (or a variant without receivers).
    None,
    /// Mapped for writing: the next tile's receivers go straight in.
    Mapped(wgpu::Buffer),
    /// Used by a submitted tile, with a write map pending behind it.
    Pending(wgpu::Buffer, MapWait),
}

/// A tile that has been submitted and not yet read back.
#[derive(Debug)]
pub(crate) struct InFlight {
    pub(crate) submission: wgpu::SubmissionIndex,
    /// Index of the tile's first receiver in the run.
    pub(crate) first: u64,
    pub(crate) count: u64,
    pub(crate) layout: ReadLayout,
    mapped: MapWait,
}

/// The resources of one tile in flight.
#[derive(Debug)]
pub(crate) struct Slot {
    label: String,
    upload: Upload,
    input: Option<wgpu::Buffer>,
    outputs: [Option<wgpu::Buffer>; 6],
    readback: Option<wgpu::Buffer>,
    uniform: wgpu::Buffer,
    queries: Option<(wgpu::QuerySet, wgpu::Buffer)>,
    /// Built for the buffers above; cleared when one of them grows.
    bind_groups: HashMap<Variant, KernelBindGroup>,
    /// The bind groups were built with this shared table buffer.
    table_id: u64,
    pub(crate) in_flight: Option<InFlight>,
    /// Buffers created for tiles so far.
    pub(crate) created: u64,
}

fn buffer(ctx: &GpuContext, label: &str, size: u64, usage: wgpu::BufferUsages) -> wgpu::Buffer {
    ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size.max(4).next_multiple_of(wgpu::COPY_BUFFER_ALIGNMENT),
        usage,
        mapped_at_creation: usage.contains(wgpu::BufferUsages::MAP_WRITE),
    })
}

/// `slot` if it holds at least `size` bytes, else a new buffer of `size`.
fn grown(
    ctx: &GpuContext,
    slot: &mut Option<wgpu::Buffer>,
    label: &str,
    size: u64,
    usage: wgpu::BufferUsages,
) -> bool {
    if slot.as_ref().is_some_and(|b| b.size() >= size) {
        return false;
    }
    if let Some(old) = slot.take() {
        old.destroy();
    }
    *slot = Some(buffer(ctx, label, size, usage));
    true
}

impl Slot {
    pub(crate) fn new(ctx: &GpuContext, index: usize) -> Slot {
        let label = format!("alhazen tile slot {index}");
        let uniform = buffer(
            ctx,
            &label,
            KernelParams::uniform_size(Precision::F64)
                .max(KernelParams::uniform_size(Precision::F32)),
            wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        );
        let queries = ctx.has_timestamps().then(|| {
            let set = ctx.device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some(&label),
                ty: wgpu::QueryType::Timestamp,
                count: 2,
            });
            let resolve = buffer(
                ctx,
                &label,
                TIMESTAMP_BYTES,
                wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            );
            (set, resolve)
        });
        Slot {
            label,
            upload: Upload::None,
            input: None,
            outputs: Default::default(),
            readback: None,
            uniform,
            queries,
            bind_groups: HashMap::new(),
            table_id: 0,
            in_flight: None,
            created: 0,
        }
    }

    /// Device bytes the slot holds.
    pub(crate) fn bytes(&self) -> u64 {
        let upload = match &self.upload {
            Upload::None => 0,
            Upload::Mapped(b) | Upload::Pending(b, _) => b.size(),
        };
        let sizes = self.outputs.iter().chain([&self.input, &self.readback]);
        upload + sizes.flatten().map(wgpu::Buffer::size).sum::<u64>()
    }

    /// Grows the buffers for tiles of up to `capacity` receivers of
    /// `variant`; a grown buffer drops the bind groups built on the old one.
    pub(crate) fn reserve(&mut self, ctx: &GpuContext, variant: &Variant, capacity: u64) {
        use wgpu::BufferUsages as U;
        let cap = capacity.max(1);
        let label = self.label.clone();
        let mut made = 0;
        if variant.receivers == ReceiverKind::Points {
            let bytes = cap * variant.receiver_stride();
            made += u64::from(grown(
                ctx,
                &mut self.input,
                &label,
                bytes,
                U::STORAGE | U::COPY_DST,
            ));
            let small = match &self.upload {
                Upload::None => true,
                Upload::Mapped(b) | Upload::Pending(b, _) => b.size() < bytes,
            };
            if small {
                // A pending map is settled by the caller, which waited for
                // every tile in flight before reserving.
                if let Upload::Mapped(b) | Upload::Pending(b, _) = &self.upload {
                    b.destroy();
                }
                self.upload =
                    Upload::Mapped(buffer(ctx, &label, bytes, U::MAP_WRITE | U::COPY_SRC));
                made += 1;
            }
        }
        for (i, o) in Output::ALL.iter().enumerate() {
            if variant.has(*o) {
                let bytes = cap * variant.stride(*o);
                made += u64::from(grown(
                    ctx,
                    &mut self.outputs[i],
                    &label,
                    bytes,
                    U::STORAGE | U::COPY_SRC,
                ));
            }
        }
        let layout = ReadLayout::new(variant, cap);
        made += u64::from(grown(
            ctx,
            &mut self.readback,
            &label,
            layout.size,
            U::MAP_READ | U::COPY_DST,
        ));
        if made > 0 {
            self.bind_groups.clear();
        }
        self.created += made;
    }

    /// The bind group of `kernel` on this slot's buffers (and `table`, the
    /// environment grid's, numbered `table_id`), built on first use.
    pub(crate) fn bind_group(
        &mut self,
        ctx: &GpuContext,
        kernel: &Kernel,
        check: &KernelParams,
        table: Option<(&wgpu::Buffer, u64)>,
    ) -> Result<()> {
        let variant = kernel.variant();
        if let Some((_, id)) = table
            && id != self.table_id
        {
            self.bind_groups.clear();
            self.table_id = id;
        }
        if self.bind_groups.contains_key(variant) {
            return Ok(());
        }
        let receivers = match variant.receivers {
            ReceiverKind::Points => self.input.as_ref(),
            ReceiverKind::EnvGrid => table.map(|t| t.0),
            ReceiverKind::PlaneGrid => None,
        };
        let mut bindings = KernelBindings {
            receivers: receivers.map(|b| b.as_entire_buffer_binding()),
            ..Default::default()
        };
        for (o, b) in Output::ALL.iter().zip(&self.outputs) {
            if let (true, Some(b)) = (variant.has(*o), b) {
                bindings = bindings.with_output(*o, b.as_entire_buffer_binding());
            }
        }
        let group = kernel.bind_with_uniform(&ctx.device, &bindings, self.uniform.clone())?;
        group.check(check)?;
        self.bind_groups.insert(variant.clone(), group);
        Ok(())
    }

    /// The upload buffer mapped for writing, waiting for its map if the
    /// tile that used it has just been read back.
    pub(crate) fn upload_buffer(&mut self, ctx: &GpuContext) -> Result<&wgpu::Buffer> {
        if let Upload::Pending(..) = self.upload {
            let Upload::Pending(b, wait) = std::mem::replace(&mut self.upload, Upload::None) else {
                unreachable!("matched above")
            };
            settle(ctx, &wait)?;
            self.upload = Upload::Mapped(b);
        }
        match &self.upload {
            Upload::Mapped(b) => Ok(b),
            _ => Err(Error::Gpu(format!("{}: no upload buffer", self.label))),
        }
    }

    /// Records and submits one tile of `params.count` receivers from
    /// `first`; its upload (`upload_bytes`, 0 without receivers) has been
    /// written. The tile is then in flight until [`Slot::finish`].
    pub(crate) fn submit(
        &mut self,
        ctx: &GpuContext,
        kernel: &Kernel,
        params: &KernelParams,
        first: u64,
        upload_bytes: u64,
        layout: ReadLayout,
    ) -> Result<()> {
        let count = params.count as u64;
        let mut encoder = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some(&self.label),
            });
        let upload = match std::mem::replace(&mut self.upload, Upload::None) {
            Upload::Mapped(b) if upload_bytes > 0 => Some(b),
            other => {
                self.upload = other;
                None
            }
        };
        if let Some(up) = &upload {
            let input = self
                .input
                .as_ref()
                .ok_or_else(|| Error::Gpu(format!("{}: no input buffer", self.label)))?;
            up.unmap();
            encoder.copy_buffer_to_buffer(up, 0, input, 0, upload_bytes);
        }
        let bind_group = self
            .bind_groups
            .get(kernel.variant())
            .ok_or_else(|| Error::Gpu(format!("{}: bind group not built", self.label)))?;
        let writes = self
            .queries
            .as_ref()
            .map(|(set, _)| wgpu::ComputePassTimestampWrites {
                query_set: set,
                beginning_of_pass_write_index: Some(0),
                end_of_pass_write_index: Some(1),
            });
        kernel.record_bound(&mut encoder, params, bind_group, writes)?;
        let readback = self.record_readback(&mut encoder, count, &layout)?;
        params.write_to(&ctx.queue, &self.uniform, kernel.variant().precision);
        let submission = ctx.queue.submit([encoder.finish()]);
        let mapped = map(readback, wgpu::MapMode::Read, layout.end(count));
        if let Some(up) = upload {
            let wait = map(&up, wgpu::MapMode::Write, up.size());
            self.upload = Upload::Pending(up, wait);
        }
        self.in_flight = Some(InFlight {
            submission,
            first,
            count,
            layout,
            mapped,
        });
        Ok(())
    }

    /// Records the copies of a tile's outputs and timestamps into the
    /// readback buffer, which it returns.
    fn record_readback(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        count: u64,
        layout: &ReadLayout,
    ) -> Result<&wgpu::Buffer> {
        let readback = self
            .readback
            .as_ref()
            .ok_or_else(|| Error::Gpu(format!("{}: no readback buffer", self.label)))?;
        for (i, out) in self.outputs.iter().enumerate() {
            if let (Some(range), Some(out)) = (layout.range(i, count), out)
                && count > 0
            {
                encoder.copy_buffer_to_buffer(
                    out,
                    0,
                    readback,
                    range.start,
                    range.end - range.start,
                );
            }
        }
        if let Some((set, resolve)) = &self.queries {
            encoder.resolve_query_set(set, 0..2, resolve, 0);
            encoder.copy_buffer_to_buffer(resolve, 0, readback, 0, TIMESTAMP_BYTES);
        }
        Ok(readback)
    }

    /// Waits for the tile in flight, hands its mapped readback to `read`
    /// (the tile, its bytes, and its GPU time in timestamp ticks), then
    /// unmaps it. Nothing happens without a tile in flight.
    pub(crate) fn finish(&mut self, ctx: &GpuContext, read: &mut ReadTile<'_>) -> Result<()> {
        let Some(tile) = self.in_flight.take() else {
            return Ok(());
        };
        let readback = self
            .readback
            .as_ref()
            .ok_or_else(|| Error::Gpu(format!("{}: no readback buffer", self.label)))?;
        ctx.device.poll(wgpu::PollType::Wait {
            submission_index: Some(tile.submission.clone()),
            timeout: Some(ctx.poll_timeout),
        })?;
        settle(ctx, &tile.mapped)?;
        let end = tile.layout.end(tile.count);
        let result = match readback.slice(..end).get_mapped_range() {
            Ok(view) => {
                let ticks = self.queries.as_ref().map(|_| {
                    let t: [u64; 2] = bytemuck::pod_read_unaligned(&view[..16]);
                    t[1].saturating_sub(t[0])
                });
                read(&tile, &view, ticks)
            }
            Err(e) => Err(Error::Readback(format!("{}: {e}", self.label))),
        };
        readback.unmap();
        result
    }
}

/// Starts mapping the first `len` bytes of `buffer`; the returned lock
/// gets the result once the GPU is done with it and the device is polled.
fn map(buffer: &wgpu::Buffer, mode: wgpu::MapMode, len: u64) -> MapWait {
    let wait = MapWait::default();
    let done = Arc::clone(&wait);
    buffer.slice(..len.max(4)).map_async(mode, move |r| {
        let _ = done.set(r);
    });
    wait
}

/// Waits for a pending map's callback: it has come once the submission
/// that used the buffer is done, else a wait for the whole queue brings it.
fn settle(ctx: &GpuContext, wait: &MapWait) -> Result<()> {
    if wait.get().is_none() {
        ctx.wait()?;
    }
    match wait.get() {
        Some(r) => r.clone().map_err(|e| Error::Readback(e.to_string())),
        None => Err(Error::Readback("a buffer map did not complete".into())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_largest_readback_fits_its_limit() {
        let every = Output::ALL;
        for precision in [Precision::F32, Precision::F64] {
            for outputs in [&every[..1], &every[1..2], &every[..]] {
                let variant = Variant::new(ReceiverKind::Points, outputs)
                    .unwrap()
                    .with_precision(precision);
                for max in [1 << 20, 256 << 20, (1 << 30) + 17] {
                    let cap = ReadLayout::max_capacity(&variant, max);
                    assert!(
                        ReadLayout::new(&variant, cap).size <= max,
                        "{variant:?} {max}"
                    );
                    assert!(
                        ReadLayout::new(&variant, cap + 128).size > max,
                        "{variant:?} {max}"
                    );
                }
            }
        }
    }
}
