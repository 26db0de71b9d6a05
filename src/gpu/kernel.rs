//! The GPU kernel host: pipelines, bind-group layouts and recording into a
//! caller's command encoder.
//!
//! [`Kernel`] is the embedding API. It is built on a `wgpu::Device` that the
//! caller owns and records dispatches into the caller's `CommandEncoder`,
//! reading receivers from and writing results to the caller's buffers. It
//! never submits, never blocks and holds no global state. Readback and tiling
//! over many receivers are a convenience layer on top, in `runner.rs`
//! ([`GpuSolver`](crate::GpuSolver)). The buffer layouts are in the
//! [`crate::gpu`] module docs.

use std::borrow::Cow;

use glam::DVec3;
use wgpu::util::DeviceExt;

use crate::error::{Error, Result};
use crate::gpu::params::KernelParams;
use crate::gpu::params::local_f32x4;
use crate::problem::LocalPoint;
use crate::shader::bindings::{Binding, Role, input_name, reflect};
use crate::shader::validate::validate_wgsl;
use crate::shader::variant::{LightKind, Output, Precision, ReceiverKind, Solver, Variant};

/// Invocations per workgroup: `WORKGROUP_SIZE` in `shaders/kernel.wgsl` (a
/// test checks that they agree).
pub const WORKGROUP_SIZE: u32 = 64;

/// Workgroups per dispatch dimension that every adapter supports.
pub const MAX_WORKGROUPS_PER_DIMENSION: u32 = 65535;

/// Buffers of one dispatch. Each binding must hold at least `count` elements
/// from its offset; outputs the variant lacks must be `None`.
///
/// ```no_run
/// # use alhazen::{GpuContext, Output};
/// # use alhazen::KernelBindings;
/// # use alhazen::gpu;
/// # let gpu = GpuContext::new()?;
/// let input = gpu::receivers_buffer(&gpu.device, &[[2.0, 0.0, 2.0, 0.0]]);
/// let mask = gpu::output_buffer(&gpu.device, Output::Mask, 1);
/// let bindings = KernelBindings::points(&input).with_output(Output::Mask, mask.as_entire_buffer_binding());
/// # Ok::<(), alhazen::Error>(())
/// ```
#[derive(Debug, Default)]
pub struct KernelBindings<'a> {
    /// Sphere-local receivers (points mode) or the grid table (env grid);
    /// `None` for a plane grid.
    pub receivers: Option<wgpu::BufferBinding<'a>>,
    /// One binding per output of the variant, indexed like [`Output::ALL`].
    pub outputs: [Option<wgpu::BufferBinding<'a>>; 6],
}

impl<'a> KernelBindings<'a> {
    /// Bindings whose receivers (or grid table) are the whole of `receivers`.
    pub fn points(receivers: &'a wgpu::Buffer) -> Self {
        KernelBindings {
            receivers: Some(receivers.as_entire_buffer_binding()),
            ..Default::default()
        }
    }

    /// Sets the buffer of one output.
    pub fn with_output(mut self, output: Output, binding: wgpu::BufferBinding<'a>) -> Self {
        self.outputs[output_index(output)] = Some(binding);
        self
    }
}

fn output_index(output: Output) -> usize {
    Output::ALL.iter().position(|&o| o == output).unwrap_or(0)
}

/// A compiled kernel variant on a caller's device.
#[derive(Debug)]
pub struct Kernel {
    variant: Variant,
    bindings: Vec<Binding>,
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::ComputePipeline,
}

fn layout_entry(b: &Binding) -> wgpu::BindGroupLayoutEntry {
    let ty = match b.role {
        Role::Params => wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: wgpu::BufferSize::new(b.size),
        },
        Role::Input | Role::Output(_) => wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage {
                read_only: !b.writable,
            },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
    };
    wgpu::BindGroupLayoutEntry {
        binding: b.binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty,
        count: None,
    }
}

/// Bytes a buffer binding covers.
fn binding_len(b: &wgpu::BufferBinding<'_>) -> u64 {
    b.size
        .map_or(b.buffer.size().saturating_sub(b.offset), |s| s.get())
}

impl Kernel {
    /// Compiles `variant` on `device`, with the bind-group layout read from
    /// its naga module. Validation errors are returned, not sent to the
    /// device's uncaptured-error handler.
    ///
    /// ```no_run
    /// use alhazen::{GpuContext, Kernel, Output, ReceiverKind, Variant};
    /// let gpu = GpuContext::new()?;
    /// let kernel = Kernel::new(&gpu.device, &Variant::new(ReceiverKind::Points, &[Output::Mask])?)?;
    /// assert_eq!(kernel.binding(Output::Mask), Some(3));
    /// # Ok::<(), alhazen::Error>(())
    /// ```
    ///
    /// It blocks (on `pollster`) only for the device's validation result;
    /// [`Kernel::new_async`] awaits it instead.
    pub fn new(device: &wgpu::Device, variant: &Variant) -> Result<Kernel> {
        pollster::block_on(Self::new_async(device, variant))
    }

    /// [`Kernel::new`] without blocking: the future resolves when the
    /// device has validated the pipeline, for async engines and the web,
    /// where a thread cannot block on the GPU.
    ///
    /// ```no_run
    /// use alhazen::{GpuContext, Kernel, Output, ReceiverKind, Variant};
    /// # async fn make(gpu: &GpuContext) -> alhazen::Result<Kernel> {
    /// let variant = Variant::new(ReceiverKind::Points, &[Output::Normal])?;
    /// Kernel::new_async(&gpu.device, &variant).await
    /// # }
    /// ```
    pub async fn new_async(device: &wgpu::Device, variant: &Variant) -> Result<Kernel> {
        variant.check()?;
        let wants_f64 = variant.solver == Solver::F64 || variant.precision == Precision::F64;
        if wants_f64 && !device.features().contains(wgpu::Features::SHADER_F64) {
            return Err(Error::MissingFeature(
                "SHADER_F64 (for the f64 kernel)".into(),
            ));
        }
        let label = format!("alhazen {}", variant.name());
        let source = variant.wgsl()?;
        // Validate with naga first: a clear message naming the variant,
        // rather than a device error; the layout comes from the same module.
        let module = validate_wgsl(&variant.name(), &source)?;
        let bindings = reflect(&variant.name(), &module)?;
        if let Some(params) = bindings.iter().find(|b| b.role == Role::Params)
            && params.size != std::mem::size_of::<KernelParams>() as u64
        {
            return Err(Error::Shader {
                variant: variant.name(),
                message: format!(
                    "struct Params is {} bytes, KernelParams {}",
                    params.size,
                    std::mem::size_of::<KernelParams>()
                ),
            });
        }
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(&label),
            source: wgpu::ShaderSource::Wgsl(Cow::Owned(source)),
        });
        let entries: Vec<_> = bindings.iter().map(layout_entry).collect();
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(&label),
            entries: &entries,
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(&label),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let constants = variant.overrides();
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(&label),
            layout: Some(&pipeline_layout),
            module: &shader,
            entry_point: Some("main"),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants: &constants,
                ..Default::default()
            },
            cache: None,
        });
        if let Some(error) = scope.pop().await {
            return Err(Error::Gpu(format!("{label}: {error}")));
        }
        Ok(Kernel {
            variant: variant.clone(),
            bindings,
            layout,
            pipeline,
        })
    }

    /// The variant this kernel was compiled for.
    pub fn variant(&self) -> &Variant {
        &self.variant
    }

    /// The bindings of its layout, as read from the module.
    pub fn bindings(&self) -> &[Binding] {
        &self.bindings
    }

    /// The binding number of an output, if the variant has it.
    pub fn binding(&self, output: Output) -> Option<u32> {
        self.bindings
            .iter()
            .find(|b| b.role == Role::Output(output))
            .map(|b| b.binding)
    }

    /// Records one dispatch over `params.count` receivers into `encoder`.
    ///
    /// ```no_run
    /// use alhazen::KernelBindings;
    /// use alhazen::gpu;
    /// use alhazen::{GpuContext, Kernel, KernelParams, Light, Output, ReceiverKind, Setup, Sphere, Variant, WorldPoint};
    /// use glam::DVec3;
    /// let gpu = GpuContext::new()?;
    /// let sphere = Sphere::new(DVec3::new(10.0, 0.0, 0.0), 2.0)?;
    /// let setup = Setup::new(sphere, Light::Point(DVec3::new(10.0, 0.0, 6.0)))?;
    /// let kernel = Kernel::new(&gpu.device, &Variant::new(ReceiverKind::Points, &[Output::Mask])?)?;
    /// let input = gpu::receivers_buffer(
    ///     &gpu.device,
    ///     &gpu::pack_receivers(&[sphere.local(WorldPoint(DVec3::new(14.0, 0.0, 4.0)))]),
    /// );
    /// let mask = gpu::output_buffer(&gpu.device, Output::Mask, 1);
    /// let bindings = KernelBindings::points(&input).with_output(Output::Mask, mask.as_entire_buffer_binding());
    /// let params = KernelParams::points(&setup.local_light()?, &sphere, 1.0, 1);
    /// let mut encoder = gpu.device.create_command_encoder(&Default::default());
    /// kernel.record(&gpu.device, &mut encoder, &params, &bindings)?;
    /// gpu.queue.submit([encoder.finish()]);
    /// # Ok::<(), alhazen::Error>(())
    /// ```
    ///
    /// Creates one 160-byte uniform buffer for `params` (mapped at creation,
    /// so no queue write is needed) and one bind group. `count` may be up to
    /// 65535 × 65535 × 64. Every binding must hold `count` elements (the
    /// grid table: `width` + the rows up to the last one dispatched), or it
    /// is refused, as is a binding the variant does not have (a receivers
    /// buffer for a plane grid, an output it lacks); all must be within the
    /// device's storage-binding limit, which [`crate::gpu::GpuSolver`]
    /// ensures by tiling. An empty dispatch (`count` 0) records an empty
    /// pass and checks no sizes.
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

    /// Elements binding `b` must hold for a dispatch of `params`.
    fn needed_elements(&self, b: &Binding, params: &KernelParams) -> u64 {
        match (b.role, self.variant.receivers) {
            (Role::Input, ReceiverKind::EnvGrid) => {
                let rows = (params.count / params.width.max(1)) as u64;
                params.width as u64 + params.first as u64 + rows
            }
            _ => params.count as u64,
        }
    }

    /// The bind-group entry of one reflected binding, checked for size.
    fn entry<'b>(
        &self,
        b: &Binding,
        params: &KernelParams,
        bindings: &KernelBindings<'b>,
        uniform: &'b wgpu::Buffer,
    ) -> Result<wgpu::BindGroupEntry<'b>> {
        let label = format!("alhazen {}", self.variant.name());
        let buffer = match b.role {
            Role::Params => uniform.as_entire_buffer_binding(),
            Role::Input => bindings.receivers.clone().ok_or_else(|| {
                Error::InvalidInput(format!("{label}: the `{}` binding is missing", b.name))
            })?,
            Role::Output(o) => bindings.outputs[output_index(o)].clone().ok_or_else(|| {
                Error::InvalidInput(format!(
                    "{label}: the {} output binding is missing",
                    o.name()
                ))
            })?,
        };
        if b.role != Role::Params && params.count > 0 {
            let need = self.needed_elements(b, params) * b.size;
            let have = binding_len(&buffer);
            if have < need {
                return Err(Error::InvalidInput(format!(
                    "{label}: the `{}` binding holds {have} bytes; {} receivers need {need}",
                    b.name, params.count
                )));
            }
        }
        Ok(wgpu::BindGroupEntry {
            binding: b.binding,
            resource: wgpu::BindingResource::Buffer(buffer),
        })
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
            label: Some(&format!("alhazen {}", self.variant.name())),
            contents: bytemuck::bytes_of(params),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let bind_group = self.bind_group(device, &uniform, params, bindings)?;
        self.record_bound(encoder, params, &bind_group, timestamp_writes)
    }

    /// The bind group of `bindings` with `uniform` (a buffer of one
    /// [`KernelParams`]) as the params, each binding checked against a
    /// dispatch of `params`. A runner that keeps its buffers builds it once
    /// and records every dispatch whose parameters it writes into `uniform`
    /// and whose count the bindings hold with [`Kernel::record_bound`].
    pub(crate) fn bind_group(
        &self,
        device: &wgpu::Device,
        uniform: &wgpu::Buffer,
        params: &KernelParams,
        bindings: &KernelBindings<'_>,
    ) -> Result<wgpu::BindGroup> {
        let label = format!("alhazen {}", self.variant.name());
        for (output, binding) in Output::ALL.iter().zip(&bindings.outputs) {
            if binding.is_some() && !self.variant.has(*output) {
                return Err(Error::InvalidInput(format!(
                    "{label}: this variant has no {} output",
                    output.name()
                )));
            }
        }
        if bindings.receivers.is_some() && input_name(self.variant.receivers).is_none() {
            return Err(Error::InvalidInput(format!(
                "{label}: a plane grid reads no receivers buffer"
            )));
        }
        let entries = self
            .bindings
            .iter()
            .map(|b| self.entry(b, params, bindings, uniform))
            .collect::<Result<Vec<_>>>()?;
        Ok(device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(&label),
            layout: &self.layout,
            entries: &entries,
        }))
    }

    /// Records one dispatch over `params.count` receivers with a bind group
    /// of [`Kernel::bind_group`], whose uniform holds `params`.
    pub(crate) fn record_bound(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        params: &KernelParams,
        bind_group: &wgpu::BindGroup,
        timestamp_writes: Option<wgpu::ComputePassTimestampWrites<'_>>,
    ) -> Result<()> {
        let label = format!("alhazen {}", self.variant.name());
        let directional = params.light[3] == 0.0;
        if directional != (self.variant.light == LightKind::Directional) {
            return Err(Error::InvalidInput(format!(
                "{label}: compiled for a {:?} light, given light w = {}",
                self.variant.light, params.light[3]
            )));
        }
        let (x, y) = if params.count == 0 {
            (0, 0)
        } else if self.variant.receivers == ReceiverKind::Points {
            workgroup_grid(params.count)?
        } else {
            grid_workgroups(params)?
        };
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(&label),
            timestamp_writes,
        });
        if params.count > 0 {
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, bind_group, &[]);
            pass.dispatch_workgroups(x, y, 1);
        }
        Ok(())
    }
}

/// The 2-D workgroup grid for `count` receivers: x ≤ 65535 columns.
pub fn workgroup_grid(count: u32) -> Result<(u32, u32)> {
    let groups = count.div_ceil(WORKGROUP_SIZE);
    let x = groups.clamp(1, MAX_WORKGROUPS_PER_DIMENSION);
    let y = groups.div_ceil(x);
    if y > MAX_WORKGROUPS_PER_DIMENSION {
        return Err(Error::InvalidInput(format!(
            "{count} receivers exceed one dispatch"
        )));
    }
    Ok((x, y))
}

/// The workgroup grid of a grid dispatch: x along a row, y over rows.
pub fn grid_workgroups(params: &KernelParams) -> Result<(u32, u32)> {
    if params.width == 0 || !params.count.is_multiple_of(params.width) {
        return Err(Error::InvalidInput(format!(
            "a grid dispatch covers whole rows: count {} is not a multiple of width {}",
            params.count, params.width
        )));
    }
    let x = params.width.div_ceil(WORKGROUP_SIZE);
    let y = params.count / params.width;
    if x > MAX_WORKGROUPS_PER_DIMENSION || y > MAX_WORKGROUPS_PER_DIMENSION {
        return Err(Error::InvalidInput(format!(
            "a grid dispatch of {} × {y} exceeds 65535 workgroups per dimension",
            params.width
        )));
    }
    Ok((x, y))
}

/// Sphere-local receivers rounded to f32 and padded to `vec4<f32>`, the
/// layout of the `receivers` binding in points mode. It takes only
/// [`LocalPoint`]s: world points go through
/// [`Sphere::local`](crate::Sphere::local) first.
///
/// ```
/// use alhazen::gpu::pack_receivers;
/// use alhazen::{Sphere, WorldPoint};
/// use glam::DVec3;
/// let sphere = Sphere::new(DVec3::new(10.0, 0.0, 0.0), 2.0).unwrap();
/// let packed = pack_receivers(&[sphere.local(WorldPoint(DVec3::new(14.0, 0.0, 4.0)))]);
/// assert_eq!(packed, [[2.0, 0.0, 2.0, 0.0]]);
/// ```
pub fn pack_receivers(local: &[LocalPoint]) -> Vec<[f32; 4]> {
    pack_local(local.iter().map(|p| p.get()))
}

/// Sphere-local receivers in f64, padded to `vec4<f64>`: the `receivers`
/// binding of an f64 end-to-end points kernel ([`Precision::F64`]).
///
/// ```
/// use alhazen::gpu::pack_receivers_f64;
/// use alhazen::{Sphere, WorldPoint};
/// use glam::DVec3;
/// let earth = Sphere::new(DVec3::ZERO, 6.371e6).unwrap();
/// let s = earth.local(WorldPoint(DVec3::new(0.0, 0.0, 6.371e6 + 10.0)));
/// assert_eq!(pack_receivers_f64(&[s])[0][2], 1.0 + 10.0 / 6.371e6);
/// ```
pub fn pack_receivers_f64(local: &[LocalPoint]) -> Vec<[f64; 4]> {
    local
        .iter()
        .map(|p| p.get().extend(0.0).to_array())
        .collect()
}

/// [`pack_receivers`] of coordinates known to be sphere-local (the crate's
/// own bands).
pub(crate) fn pack_local(local: impl Iterator<Item = DVec3>) -> Vec<[f32; 4]> {
    local.map(|p| local_f32x4(p, 0.0)).collect()
}

/// A storage buffer of receivers for the `receivers` binding, in the layout of
/// [`pack_receivers`]. Usage: `STORAGE | COPY_DST`.
pub fn receivers_buffer(device: &wgpu::Device, receivers: &[[f32; 4]]) -> wgpu::Buffer {
    // A zero-sized binding is invalid; keep one element for empty input.
    let contents: &[u8] = if receivers.is_empty() {
        &[0; 16]
    } else {
        bytemuck::cast_slice(receivers)
    };
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("alhazen receivers"),
        contents,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
    })
}

/// A storage buffer of f64 receivers ([`pack_receivers_f64`]) for an f64
/// end-to-end points kernel. Usage: `STORAGE | COPY_DST`.
pub fn receivers_buffer_f64(device: &wgpu::Device, receivers: &[[f64; 4]]) -> wgpu::Buffer {
    let contents: &[u8] = if receivers.is_empty() {
        &[0; 32]
    } else {
        bytemuck::cast_slice(receivers)
    };
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("alhazen receivers f64"),
        contents,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
    })
}

/// A storage buffer for `count` receivers of `output` in `variant`'s
/// precision ([`Variant::stride`]). Usage: `STORAGE | COPY_SRC`.
pub fn variant_output_buffer(
    device: &wgpu::Device,
    variant: &Variant,
    output: Output,
    count: u32,
) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(&format!("alhazen {} output", output.name())),
        size: count.max(1) as u64 * variant.stride(output),
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    })
}

/// A storage buffer for `count` f32 receivers of `output`. Usage:
/// `STORAGE | COPY_SRC`, so that it can be read back or copied on.
pub fn output_buffer(device: &wgpu::Device, output: Output, count: u32) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(&format!("alhazen {} output", output.name())),
        size: count.max(1) as u64 * output.stride(),
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    })
}
