//! A kernel's bind group on the caller's buffers, validated once, with the
//! uniform it owns, and the dispatch into a compute pass the caller already
//! has ([`KernelBindGroup`]).

use wgpu::util::DeviceExt;

use crate::error::{Error, Result};
use crate::gpu::kernel::{Kernel, KernelBindings, grid_workgroups, output_index, workgroup_grid};
use crate::gpu::params::KernelParams;
use crate::shader::bindings::{Binding, Role, input_name};
use crate::shader::variant::{LightKind, Output, Precision, ReceiverKind};

/// One storage binding of a bind group, as validated.
#[derive(Debug, Clone)]
struct Bound {
    /// The WGSL name, for messages.
    name: String,
    /// Bytes the binding covers from its offset.
    bytes: u64,
    /// The element stride (from the module).
    stride: u64,
    /// The environment grid's table (its length depends on rows, not count).
    table: bool,
    /// A storage texture of this width and height (then `bytes` and
    /// `stride` are 0).
    texels: Option<(u32, u32)>,
}

/// A [`Kernel`]'s bind group on the caller's buffers, with its own uniform
/// buffer for the [`KernelParams`], made once by [`Kernel::bind`] and
/// dispatched every frame with [`KernelBindGroup::dispatch`].
///
/// Everything that can be checked without the parameters (the bindings the
/// variant has, offset alignment, ranges, at least one element per binding,
/// buffer usages) is checked when it is made; a dispatch checks only that
/// the bindings hold its receivers and that its light is the kind the
/// pipeline was compiled for, and makes no buffer or bind group (the
/// queue's write of the parameters stages their bytes, as every
/// `Queue::write_buffer` does).
#[derive(Debug)]
pub struct KernelBindGroup {
    label: String,
    light: LightKind,
    receivers: ReceiverKind,
    precision: Precision,
    pipeline: wgpu::ComputePipeline,
    bind_group: wgpu::BindGroup,
    uniform: wgpu::Buffer,
    bound: Vec<Bound>,
}

/// Bytes a buffer binding covers.
fn binding_len(b: &wgpu::BufferBinding<'_>) -> u64 {
    b.size
        .map_or(b.buffer.size().saturating_sub(b.offset), |s| s.get())
}

impl Kernel {
    /// A persistent bind group of this kernel on `bindings`, with a uniform
    /// buffer of its own (`UNIFORM | COPY_DST`, the size of the variant's
    /// `struct Params`). Each binding is checked here, once: the bindings
    /// must be exactly those the variant has, each offset a multiple of the
    /// device's `min_storage_buffer_offset_alignment`, each range inside
    /// its buffer, at least one element long and within
    /// `max_storage_buffer_binding_size`; a buffer without `STORAGE` usage
    /// is a device validation error, caught in an error scope and returned.
    ///
    /// ```no_run
    /// use alhazen::gpu::{self, PlaneGrid};
    /// use alhazen::{GpuContext, Kernel, KernelBindings, KernelParams, Light, Output, ReceiverKind, Setup, Sphere, Variant, WorldPoint};
    /// use glam::DVec3;
    /// let gpu = GpuContext::new()?;
    /// let variant = Variant::new(ReceiverKind::PlaneGrid, &[Output::Irradiance])?;
    /// let kernel = Kernel::new(&gpu.device, &variant)?;
    /// let irradiance = gpu::output_buffer(&gpu.device, &variant, Output::Irradiance, 64 * 64);
    /// let group = kernel.bind(
    ///     &gpu.device,
    ///     &KernelBindings::default().with_output(Output::Irradiance, irradiance.as_entire_buffer_binding()),
    /// )?;
    /// let sphere = Sphere::new(DVec3::new(0.0, 0.0, 1.0), 1.0)?;
    /// let floor = PlaneGrid {
    ///     corner: WorldPoint(DVec3::new(-4.0, -4.0, 0.0)),
    ///     step_u: DVec3::X / 8.0,
    ///     step_v: DVec3::Y / 8.0,
    ///     width: 64,
    /// };
    /// for frame in 0..3 {
    ///     let light = DVec3::new(2.0 + frame as f64 * 0.1, 1.0, 3.0);
    ///     let setup = Setup::new(sphere, Light::Point(light))?;
    ///     let params = KernelParams::plane_grid(&setup, 10.0, &floor, 0..64)?;
    ///     let mut encoder = gpu.device.create_command_encoder(&Default::default());
    ///     {
    ///         let mut pass = encoder.begin_compute_pass(&Default::default());
    ///         group.dispatch(&gpu.queue, &mut pass, &params)?;
    ///         // … the engine's own dispatches in the same pass …
    ///     }
    ///     gpu.queue.submit([encoder.finish()]);
    /// }
    /// # Ok::<(), alhazen::Error>(())
    /// ```
    pub fn bind(
        &self,
        device: &wgpu::Device,
        bindings: &KernelBindings<'_>,
    ) -> Result<KernelBindGroup> {
        let size = self.params_binding().map_or(0, |b| b.size);
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(&self.label()),
            size: size.max(16),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        self.bind_with_uniform(device, bindings, uniform)
    }

    /// [`Kernel::bind`] with `uniform` (at least the size of `struct Params`,
    /// usage `UNIFORM`) as the params buffer: [`Kernel::record`] passes one
    /// initialised with its parameters, and the tile runner its slot's.
    pub(crate) fn bind_with_uniform(
        &self,
        device: &wgpu::Device,
        bindings: &KernelBindings<'_>,
        uniform: wgpu::Buffer,
    ) -> Result<KernelBindGroup> {
        let label = self.label();
        self.check_presence(bindings)?;
        let limits = device.limits();
        let align = u64::from(limits.min_storage_buffer_offset_alignment);
        let max = limits.max_storage_buffer_binding_size;
        let mut bound = Vec::new();
        let mut entries = Vec::new();
        for b in self.bindings() {
            let resource = match (b.role, b.texture) {
                (Role::Params, _) => {
                    wgpu::BindingResource::Buffer(uniform.as_entire_buffer_binding())
                }
                (Role::Output(o), Some(_)) => {
                    let view = bindings.textures[output_index(o)].ok_or_else(|| {
                        Error::InvalidInput(format!(
                            "{label}: the {} output texture is missing",
                            o.name()
                        ))
                    })?;
                    let size = view.texture().size();
                    bound.push(Bound {
                        name: b.name.clone(),
                        bytes: 0,
                        stride: 0,
                        table: false,
                        texels: Some((size.width, size.height)),
                    });
                    wgpu::BindingResource::TextureView(view)
                }
                _ => {
                    let buffer = self.binding_of(b, bindings)?;
                    bound.push(check_range(&label, b, &buffer, align, max)?);
                    wgpu::BindingResource::Buffer(buffer)
                }
            };
            entries.push(wgpu::BindGroupEntry {
                binding: b.binding,
                resource,
            });
        }
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(&label),
            layout: self.layout(),
            entries: &entries,
        });
        if let Some(error) = pollster::block_on(scope.pop()) {
            return Err(Error::InvalidInput(format!("{label}: {error}")));
        }
        Ok(KernelBindGroup {
            label,
            light: self.variant().light,
            receivers: self.variant().receivers,
            precision: self.variant().precision,
            pipeline: self.pipeline().clone(),
            bind_group,
            uniform,
            bound,
        })
    }

    /// Refuses outputs the variant lacks and a receivers buffer for a plane
    /// grid.
    pub(crate) fn check_presence(&self, bindings: &KernelBindings<'_>) -> Result<()> {
        let variant = self.variant();
        let textures = variant.textures.is_some();
        for (i, output) in Output::ALL.iter().enumerate() {
            let (buffer, texture) = (&bindings.outputs[i], &bindings.textures[i]);
            let wrong = if (buffer.is_some() || texture.is_some()) && !variant.has(*output) {
                Some("has no")
            } else if buffer.is_some() && textures {
                Some("writes into a texture, not a buffer, its")
            } else if texture.is_some() && !textures {
                Some("writes into a buffer, not a texture, its")
            } else {
                None
            };
            if let Some(wrong) = wrong {
                return Err(Error::InvalidInput(format!(
                    "{}: this variant {wrong} {} output",
                    self.label(),
                    output.name()
                )));
            }
        }
        if bindings.receivers.is_some() && input_name(variant.receivers).is_none() {
            return Err(Error::InvalidInput(format!(
                "{}: a plane grid reads no receivers buffer",
                self.label()
            )));
        }
        Ok(())
    }

    /// The caller's buffer for storage binding `b`, or an error naming it.
    fn binding_of<'b>(
        &self,
        b: &Binding,
        bindings: &KernelBindings<'b>,
    ) -> Result<wgpu::BufferBinding<'b>> {
        let missing = match b.role {
            Role::Output(o) => {
                let found = bindings.outputs[output_index(o)].clone();
                found.ok_or_else(|| format!("the {} output binding is missing", o.name()))
            }
            _ => {
                let found = bindings.receivers.clone();
                found.ok_or_else(|| format!("the `{}` binding is missing", b.name))
            }
        };
        missing.map_err(|m| Error::InvalidInput(format!("{}: {m}", self.label())))
    }
}

impl Kernel {
    /// Records one dispatch over `params.count` receivers into `encoder`.
    ///
    /// ```no_run
    /// use alhazen::KernelBindings;
    /// use alhazen::gpu;
    /// use alhazen::{GpuContext, Kernel, KernelParams, Light, Output, Precision, ReceiverKind, Setup, Sphere, Variant, WorldPoint};
    /// use glam::DVec3;
    /// let gpu = GpuContext::new()?;
    /// let sphere = Sphere::new(DVec3::new(10.0, 0.0, 0.0), 2.0)?;
    /// let setup = Setup::new(sphere, Light::Point(DVec3::new(10.0, 0.0, 6.0)))?;
    /// let variant = Variant::new(ReceiverKind::Points, &[Output::Mask])?;
    /// let kernel = Kernel::new(&gpu.device, &variant)?;
    /// let input = gpu::receivers_buffer(
    ///     &gpu.device,
    ///     &gpu::pack_receivers(&[sphere.local(WorldPoint(DVec3::new(14.0, 0.0, 4.0)))], Precision::F32),
    /// );
    /// let mask = gpu::output_buffer(&gpu.device, &variant, Output::Mask, 1);
    /// let bindings = KernelBindings::points(&input).with_output(Output::Mask, mask.as_entire_buffer_binding());
    /// let params = KernelParams::points(&setup, 1.0, 1)?;
    /// let mut encoder = gpu.device.create_command_encoder(&Default::default());
    /// kernel.record(&gpu.device, &mut encoder, &params, &bindings)?;
    /// gpu.queue.submit([encoder.finish()]);
    /// # Ok::<(), alhazen::Error>(())
    /// ```
    ///
    /// Opens a compute pass of its own. Each call creates a uniform buffer
    /// for `params` (the size of the variant's `struct Params`, mapped at
    /// creation, so no queue write is needed) and a bind group, checked as
    /// [`Kernel::bind`] checks them; an engine that dispatches every frame
    /// makes a [`KernelBindGroup`] once instead and dispatches it into its
    /// own pass. `count` may be up to 65535 × 65535 × 64. Every binding must
    /// hold `count` elements (the grid table: `width` + the rows up to the
    /// last one dispatched), or it is refused, as is a binding the variant
    /// does not have (a receivers buffer for a plane grid, an output it
    /// lacks); all must be within the device's storage-binding limit, which
    /// [`crate::gpu::GpuSolver`] ensures by tiling. An empty dispatch
    /// (`count` 0) records an empty pass.
    pub fn record(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        params: &KernelParams,
        bindings: &KernelBindings<'_>,
    ) -> Result<()> {
        self.record_pass(device, encoder, params, bindings, None)
    }

    /// Like [`Kernel::record`], and writes GPU timestamps at the start and
    /// end of the compute pass into `query_set` at `first_query` and
    /// `first_query + 1`. Needs `Features::TIMESTAMP_QUERY`.
    pub fn record_timed(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        params: &KernelParams,
        bindings: &KernelBindings<'_>,
        query_set: &wgpu::QuerySet,
        first_query: u32,
    ) -> Result<()> {
        let writes = wgpu::ComputePassTimestampWrites {
            query_set,
            beginning_of_pass_write_index: Some(first_query),
            end_of_pass_write_index: Some(first_query + 1),
        };
        self.record_pass(device, encoder, params, bindings, Some(writes))
    }

    fn record_pass(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        params: &KernelParams,
        bindings: &KernelBindings<'_>,
        timestamp_writes: Option<wgpu::ComputePassTimestampWrites<'_>>,
    ) -> Result<()> {
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(&self.label()),
            contents: params.uniform(self.variant().precision).as_bytes(),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let group = self.bind_with_uniform(device, bindings, uniform)?;
        self.record_bound(encoder, params, &group, timestamp_writes)
    }

    /// Checks a dispatch of `params` against `group` (whose uniform holds
    /// `params`) and records it in a compute pass of its own.
    pub(crate) fn record_bound(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        params: &KernelParams,
        group: &KernelBindGroup,
        timestamp_writes: Option<wgpu::ComputePassTimestampWrites<'_>>,
    ) -> Result<()> {
        let groups = group.check(params)?;
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(group.label()),
            timestamp_writes,
        });
        group.record_checked(&mut pass, groups);
        Ok(())
    }
}

/// Checks one storage binding's offset, range and length.
fn check_range(
    label: &str,
    b: &Binding,
    buffer: &wgpu::BufferBinding<'_>,
    align: u64,
    max: u64,
) -> Result<Bound> {
    let err = |m: String| {
        Err(Error::InvalidInput(format!(
            "{label}: the `{}` binding {m}",
            b.name
        )))
    };
    if !buffer.offset.is_multiple_of(align) {
        return err(format!(
            "is at offset {}, not a multiple of the device's \
             min_storage_buffer_offset_alignment {align}",
            buffer.offset
        ));
    }
    let bytes = binding_len(buffer);
    if buffer.offset.saturating_add(bytes) > buffer.buffer.size() {
        return err(format!(
            "covers bytes {}..{} of a {}-byte buffer",
            buffer.offset,
            buffer.offset.saturating_add(bytes),
            buffer.buffer.size()
        ));
    }
    if bytes < b.size {
        return err(format!(
            "holds {bytes} bytes, less than one {}-byte element",
            b.size
        ));
    }
    if bytes > max {
        return err(format!(
            "holds {bytes} bytes, over the device's max_storage_buffer_binding_size {max}"
        ));
    }
    Ok(Bound {
        name: b.name.clone(),
        bytes,
        stride: b.size,
        table: b.role == Role::Input && input_name(ReceiverKind::EnvGrid) == Some(&b.name),
        texels: None,
    })
}

impl KernelBindGroup {
    /// Writes `params` into this bind group's uniform through `queue` and
    /// records the dispatch over `params.count()` receivers into `pass`,
    /// which the caller began and ends (its other dispatches may come before
    /// and after). Creates nothing on the device.
    ///
    /// The write takes effect at the start of the next `queue.submit`, before
    /// the command buffers it submits: every dispatch of this bind group in
    /// one submission reads the parameters written last. For several
    /// dispatches with different parameters in one submission, make one bind
    /// group per dispatch.
    ///
    /// Errors, before anything is written or recorded: a binding that holds
    /// fewer elements than the dispatch needs (the grid table: `width` + the
    /// rows up to the last one dispatched), a light of the other kind than
    /// the pipeline's, a grid dispatch of partial rows or a dispatch over
    /// 65535 workgroups per dimension. A dispatch of 0 receivers records
    /// nothing.
    pub fn dispatch(
        &self,
        queue: &wgpu::Queue,
        pass: &mut wgpu::ComputePass<'_>,
        params: &KernelParams,
    ) -> Result<()> {
        let groups = self.check(params)?;
        params.write_to(queue, &self.uniform, self.precision);
        self.record_checked(pass, groups);
        Ok(())
    }

    /// The uniform buffer this bind group reads its parameters from.
    pub fn uniform(&self) -> &wgpu::Buffer {
        &self.uniform
    }

    /// The largest `count` the buffer bindings hold (the grid table aside,
    /// which depends on the rows, and textures, which are checked against
    /// the grid's columns and rows); `u64::MAX` when every output is a
    /// texture.
    ///
    /// ```no_run
    /// # use alhazen::{GpuContext, Kernel, KernelBindings, Output, ReceiverKind, Variant};
    /// # use alhazen::gpu;
    /// # let gpu = GpuContext::new()?;
    /// # let variant = Variant::new(ReceiverKind::PlaneGrid, &[Output::Mask])?;
    /// # let kernel = Kernel::new(&gpu.device, &variant)?;
    /// let mask = gpu::output_buffer(&gpu.device, &variant, Output::Mask, 100);
    /// let group = kernel.bind(&gpu.device, &KernelBindings::default().with_output(Output::Mask, mask.as_entire_buffer_binding()))?;
    /// assert_eq!(group.capacity(), 100);
    /// # Ok::<(), alhazen::Error>(())
    /// ```
    pub fn capacity(&self) -> u64 {
        let counts = self.bound.iter().filter(|b| !b.table && b.texels.is_none());
        counts.map(|b| b.bytes / b.stride).min().unwrap_or(u64::MAX)
    }

    /// Checks a dispatch of `params` against the bindings and the pipeline:
    /// its workgroup grid, `(0, 0)` for an empty one.
    pub(crate) fn check(&self, params: &KernelParams) -> Result<(u32, u32)> {
        let directional = params.light[3] == 0.0;
        if directional != (self.light == LightKind::Directional) {
            return Err(Error::InvalidInput(format!(
                "{}: compiled for a {:?} light, given light w = {}",
                self.label, self.light, params.light[3]
            )));
        }
        if params.count == 0 {
            return Ok((0, 0));
        }
        for b in &self.bound {
            if let Some((w, h)) = b.texels {
                let rows = params.count / params.width.max(1);
                let last = u64::from(params.first) + u64::from(rows);
                if params.width > w || last > u64::from(h) {
                    return Err(Error::InvalidInput(format!(
                        "{}: the `{}` texture is {w} × {h}; the dispatch writes {} columns \
                         and rows {}..{last}",
                        self.label, b.name, params.width, params.first
                    )));
                }
                continue;
            }
            let elements = if b.table {
                let rows = u64::from(params.count / params.width.max(1));
                u64::from(params.width) + u64::from(params.first) + rows
            } else {
                u64::from(params.count)
            };
            let need = elements * b.stride;
            if b.bytes < need {
                return Err(Error::InvalidInput(format!(
                    "{}: the `{}` binding holds {} bytes; {} receivers need {need}",
                    self.label, b.name, b.bytes, params.count
                )));
            }
        }
        if self.receivers == ReceiverKind::Points {
            workgroup_grid(params.count)
        } else {
            grid_workgroups(params)
        }
    }

    /// Records a dispatch of the workgroup grid `groups` (from
    /// [`KernelBindGroup::check`]) into `pass`; the uniform already holds
    /// the parameters.
    pub(crate) fn record_checked(&self, pass: &mut wgpu::ComputePass<'_>, groups: (u32, u32)) {
        if groups.0 > 0 && groups.1 > 0 {
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &self.bind_group, &[]);
            pass.dispatch_workgroups(groups.0, groups.1, 1);
        }
    }

    /// The label of its kernel, for passes the crate opens around it.
    pub(crate) fn label(&self) -> &str {
        &self.label
    }
}
