//! Reading a buffer back to the host on a caller's device and queue: a
//! convenience for examples, tests and tools. [`Kernel::record`](crate::Kernel::record)
//! itself never reads back, and [`GpuSolver`](crate::GpuSolver) reads its
//! tiles back through its own mapped staging buffers.

use crate::error::{Error, Result};
use crate::gpu::device::DEFAULT_POLL_TIMEOUT;

/// Copies a whole `COPY_SRC` buffer back to the host: one copy into a new
/// staging buffer, one submit on `queue`, and a blocking wait of at most
/// [`DEFAULT_POLL_TIMEOUT`]. The bytes are the buffer's as the GPU left them
/// after the work submitted before. A buffer without `COPY_SRC`, or whose
/// size is not a multiple of [`wgpu::COPY_BUFFER_ALIGNMENT`] (which wgpu
/// cannot copy), is an [`Error::Readback`].
///
/// ```no_run
/// # fn main() -> alhazen::Result<()> {
/// let gpu = alhazen::GpuContext::new()?; // or your engine's device and queue
/// let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
///     label: Some("my output"),
///     size: 16,
///     usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
///     mapped_at_creation: false,
/// });
/// let bytes = alhazen::gpu::download(&gpu.device, &gpu.queue, &buffer)?;
/// assert_eq!(bytes.len(), 16);
/// # Ok(())
/// # }
/// ```
pub fn download(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    buffer: &wgpu::Buffer,
) -> Result<Vec<u8>> {
    let size = buffer.size();
    if !buffer.usage().contains(wgpu::BufferUsages::COPY_SRC) {
        return Err(Error::Readback(
            "the buffer has no COPY_SRC usage, so it cannot be copied back".into(),
        ));
    }
    if !size.is_multiple_of(wgpu::COPY_BUFFER_ALIGNMENT) {
        return Err(Error::Readback(format!(
            "the buffer's size, {size} bytes, is not a multiple of {}, so it cannot be copied back",
            wgpu::COPY_BUFFER_ALIGNMENT
        )));
    }
    let stage = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("alhazen download"),
        size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("alhazen download"),
    });
    encoder.copy_buffer_to_buffer(buffer, 0, &stage, 0, size);
    queue.submit([encoder.finish()]);
    if size == 0 {
        return Ok(Vec::new());
    }
    let slice = stage.slice(..size);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    device.poll(wgpu::PollType::Wait {
        submission_index: None,
        timeout: Some(DEFAULT_POLL_TIMEOUT),
    })?;
    rx.recv()
        .map_err(|e| Error::Readback(e.to_string()))?
        .map_err(|e| Error::Readback(e.to_string()))?;
    let bytes = slice
        .get_mapped_range()
        .map_err(|e| Error::Readback(e.to_string()))?
        .to_vec();
    stage.unmap();
    Ok(bytes)
}

/// [`download`] as elements of `T` (`u32` for the mask, `[f32; 4]` for
/// normals and points, `f32` for the scalar outputs; see the layouts in
/// [`crate::gpu`]). A buffer whose size is not a whole number of `T` is an
/// error.
///
/// ```no_run
/// # fn main() -> alhazen::Result<()> {
/// let gpu = alhazen::GpuContext::new()?;
/// let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
///     label: Some("my normals"),
///     size: 4 * 16,
///     usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
///     mapped_at_creation: false,
/// });
/// let normals: Vec<[f32; 4]> = alhazen::gpu::download_pod(&gpu.device, &gpu.queue, &buffer)?;
/// assert_eq!(normals.len(), 4);
/// # Ok(())
/// # }
/// ```
pub fn download_pod<T: bytemuck::Pod>(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    buffer: &wgpu::Buffer,
) -> Result<Vec<T>> {
    let bytes = download(device, queue, buffer)?;
    let element = std::mem::size_of::<T>();
    if element == 0 || bytes.len() % element != 0 {
        return Err(Error::Readback(format!(
            "{} bytes are not a whole number of {element}-byte elements",
            bytes.len()
        )));
    }
    Ok(bytemuck::pod_collect_to_vec(&bytes))
}
