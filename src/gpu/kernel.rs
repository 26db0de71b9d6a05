//! The GPU kernel host: pipelines, bind-group layouts and recording into a
//! caller's command encoder.
//!
//! [`Kernel`] is the embedding API. It is built on a `wgpu::Device` that the
//! caller owns and records dispatches into the caller's `CommandEncoder`,
//! reading receivers from and writing results to the caller's buffers. It
//! never submits, never waits for the GPU and holds no global state (the
//! validation of its bind group is read from an error scope, which wgpu's
//! native backends answer at once). Readback and tiling
//! over many receivers are a convenience layer on top, in `runner.rs`
//! ([`GpuSolver`](crate::GpuSolver)). The buffer layouts are in the
//! [`crate::gpu`] module docs.

use std::borrow::Cow;

use glam::DVec3;
use wgpu::util::DeviceExt;

use crate::error::{Error, Result};
use crate::gpu::params::KernelParams;
use crate::gpu::params::{GridTable, local_f32x4};
use crate::problem::LocalPoint;
use crate::shader::bindings::{Binding, Role, reflect};
use crate::shader::validate::validate_wgsl;
use crate::shader::variant::{Output, Precision, Solver, Variant};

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
/// # let variant = alhazen::Variant::new(alhazen::ReceiverKind::Points, &[Output::Mask])?;
/// let input = gpu::receivers_buffer(&gpu.device, &gpu::PackedReceivers::F32(vec![[2.0, 0.0, 2.0, 0.0]]));
/// let mask = gpu::output_buffer(&gpu.device, &variant, Output::Mask, 1);
/// let bindings = KernelBindings::points(&input).with_output(Output::Mask, mask.as_entire_buffer_binding());
/// # Ok::<(), alhazen::Error>(())
/// ```
#[derive(Debug, Default)]
pub struct KernelBindings<'a> {
    /// Sphere-local receivers (points mode, [`KernelBindings::points`]) or
    /// the grid table (environment grid, [`KernelBindings::env_grid`]);
    /// `None` for a plane grid.
    pub receivers: Option<wgpu::BufferBinding<'a>>,
    /// One binding per output of the variant, indexed like [`Output::ALL`].
    pub outputs: [Option<wgpu::BufferBinding<'a>>; 6],
    /// Texture-output variants ([`Variant::with_textures`]): a 2-D view of
    /// a texture with `STORAGE_BINDING` usage, of the variant's format and
    /// at least the grid's size, per map, indexed like [`Output::ALL`].
    pub textures: [Option<&'a wgpu::TextureView>; 6],
}

impl<'a> KernelBindings<'a> {
    /// Bindings of a points kernel whose receivers are the whole of
    /// `receivers` ([`receivers_buffer`]).
    pub fn points(receivers: &'a wgpu::Buffer) -> Self {
        KernelBindings {
            receivers: Some(receivers.as_entire_buffer_binding()),
            ..Default::default()
        }
    }

    /// Bindings of an environment-grid kernel whose grid table is the whole
    /// of `table` ([`grid_table_buffer`]).
    pub fn env_grid(table: &'a wgpu::Buffer) -> Self {
        KernelBindings {
            receivers: Some(table.as_entire_buffer_binding()),
            ..Default::default()
        }
    }

    /// Sets the buffer of one output.
    pub fn with_output(mut self, output: Output, binding: wgpu::BufferBinding<'a>) -> Self {
        self.outputs[output_index(output)] = Some(binding);
        self
    }

    /// Sets the storage texture of one map (texture-output variants).
    pub fn with_texture(mut self, output: Output, view: &'a wgpu::TextureView) -> Self {
        self.textures[output_index(output)] = Some(view);
        self
    }
}

pub(crate) fn output_index(output: Output) -> usize {
    Output::ALL.iter().position(|&o| o == output).unwrap_or(0)
}

/// A compiled kernel variant on a caller's device.
///
/// Receiver `i` of a dispatch is the `i`-th row of the receivers buffer
/// (points), or a receiver the shader generates (grids: column
/// `i % width` of row `first_row + i / width`); the grids' geometry and the
/// environment map's longitude and latitude are in
/// [the `gpu` module's grid conventions](crate::gpu#grid-conventions), and
/// [`grid::receiver_position`](crate::grid::receiver_position) is their
/// CPU twin.
#[derive(Debug)]
pub struct Kernel {
    variant: Variant,
    bindings: Vec<Binding>,
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::ComputePipeline,
}

/// The wgpu format of a storage texture the kernel declares.
pub(crate) fn texture_format(format: naga::StorageFormat) -> Option<wgpu::TextureFormat> {
    match format {
        naga::StorageFormat::Rgba16Float => Some(wgpu::TextureFormat::Rgba16Float),
        naga::StorageFormat::Rgba32Float => Some(wgpu::TextureFormat::Rgba32Float),
        naga::StorageFormat::R32Uint => Some(wgpu::TextureFormat::R32Uint),
        _ => None,
    }
}

fn layout_entry(b: &Binding) -> wgpu::BindGroupLayoutEntry {
    let texture = b.texture.and_then(texture_format);
    let ty = match (b.role, texture) {
        (Role::Output(_), Some(format)) => wgpu::BindingType::StorageTexture {
            access: wgpu::StorageTextureAccess::WriteOnly,
            format,
            view_dimension: wgpu::TextureViewDimension::D2,
        },
        (Role::Params, _) => wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: wgpu::BufferSize::new(b.size),
        },
        (Role::Input | Role::Output(_), _) => wgpu::BindingType::Buffer {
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
        let uniform = KernelParams::uniform_size(variant.precision);
        if let Some(params) = bindings.iter().find(|b| b.role == Role::Params)
            && params.size != uniform
        {
            return Err(Error::Shader {
                variant: variant.name(),
                message: format!(
                    "struct Params is {} bytes, its host twin {uniform}",
                    params.size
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

    /// `alhazen ` and the variant's name: the label of its GPU objects.
    pub(crate) fn label(&self) -> String {
        format!("alhazen {}", self.variant.name())
    }

    /// The bind-group layout (group 0), read from the module: for an
    /// engine that builds its own bind group on it (the binding table is in
    /// the [`crate::gpu`] docs).
    pub fn layout(&self) -> &wgpu::BindGroupLayout {
        &self.layout
    }

    /// The compute pipeline (entry point `main`), for an engine that
    /// dispatches it with its own bind group.
    pub fn pipeline(&self) -> &wgpu::ComputePipeline {
        &self.pipeline
    }

    /// The uniform `params` binding of the layout.
    pub(crate) fn params_binding(&self) -> Option<&Binding> {
        self.bindings.iter().find(|b| b.role == Role::Params)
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

/// Receivers in the layout of the `receivers` binding (points mode), in one
/// precision: `vec4<f32>` (xyz rounded to f32) or, for an f64 end-to-end
/// kernel ([`Precision::F64`]), `vec4<f64>`; w is 0.
#[derive(Debug, Clone, PartialEq)]
pub enum PackedReceivers {
    /// `vec4<f32>`, 16 bytes each.
    F32(Vec<[f32; 4]>),
    /// `vec4<f64>`, 32 bytes each.
    F64(Vec<[f64; 4]>),
}

impl PackedReceivers {
    /// The precision of the layout.
    pub fn precision(&self) -> Precision {
        match self {
            PackedReceivers::F32(_) => Precision::F32,
            PackedReceivers::F64(_) => Precision::F64,
        }
    }

    /// Receivers held.
    pub fn len(&self) -> usize {
        match self {
            PackedReceivers::F32(v) => v.len(),
            PackedReceivers::F64(v) => v.len(),
        }
    }

    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The bytes to upload.
    pub fn as_bytes(&self) -> &[u8] {
        match self {
            PackedReceivers::F32(v) => bytemuck::cast_slice(v),
            PackedReceivers::F64(v) => bytemuck::cast_slice(v),
        }
    }
}

/// Sphere-local receivers packed for the `receivers` binding of a points
/// kernel of `precision`. It takes only [`LocalPoint`]s: world points go
/// through [`Sphere::local`](crate::Sphere::local) first, in f64.
///
/// ```
/// use alhazen::gpu::{PackedReceivers, pack_receivers};
/// use alhazen::{Precision, Sphere, WorldPoint};
/// use glam::DVec3;
/// let sphere = Sphere::new(DVec3::new(10.0, 0.0, 0.0), 2.0).unwrap();
/// let s = sphere.local(WorldPoint(DVec3::new(14.0, 0.0, 4.0)));
/// assert_eq!(pack_receivers(&[s], Precision::F32), PackedReceivers::F32(vec![[2.0, 0.0, 2.0, 0.0]]));
/// let earth = Sphere::new(DVec3::ZERO, 6.371e6).unwrap();
/// let s = earth.local(WorldPoint(DVec3::new(0.0, 0.0, 6.371e6 + 10.0)));
/// let PackedReceivers::F64(wide) = pack_receivers(&[s], Precision::F64) else { unreachable!() };
/// assert_eq!(wide[0][2], 1.0 + 10.0 / 6.371e6);
/// ```
pub fn pack_receivers(local: &[LocalPoint], precision: Precision) -> PackedReceivers {
    match precision {
        Precision::F32 => PackedReceivers::F32(pack_local(local.iter().map(|p| p.get()))),
        Precision::F64 => PackedReceivers::F64(
            local
                .iter()
                .map(|p| p.get().extend(0.0).to_array())
                .collect(),
        ),
    }
}

/// [`pack_receivers`] in f32 of coordinates known to be sphere-local (the
/// crate's own bands).
pub(crate) fn pack_local(local: impl Iterator<Item = DVec3>) -> Vec<[f32; 4]> {
    local.map(|p| local_f32x4(p, 0.0)).collect()
}

/// A storage buffer holding `data` (at least one element of `stride`
/// bytes: a zero-sized binding is invalid). Usage: `STORAGE | COPY_DST`.
fn input_buffer(device: &wgpu::Device, label: &str, data: &[u8], stride: usize) -> wgpu::Buffer {
    let empty = vec![0u8; stride];
    let contents = if data.is_empty() { &empty[..] } else { data };
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
    })
}

/// A storage buffer of packed receivers for the `receivers` binding (one
/// zeroed element when there are none). Usage: `STORAGE | COPY_DST`.
pub fn receivers_buffer(device: &wgpu::Device, receivers: &PackedReceivers) -> wgpu::Buffer {
    let stride = 4 * receivers.precision().bytes() as usize;
    input_buffer(device, "alhazen receivers", receivers.as_bytes(), stride)
}

/// A storage buffer of an environment grid's table for the `grid_table`
/// binding ([`KernelBindings::env_grid`]). Usage: `STORAGE | COPY_DST`.
pub fn grid_table_buffer(device: &wgpu::Device, table: &GridTable) -> wgpu::Buffer {
    let stride = 2 * table.precision().bytes() as usize;
    input_buffer(device, "alhazen grid table", table.as_bytes(), stride)
}

/// A storage buffer for `count` receivers of `output` in `variant`'s
/// precision ([`Variant::stride`]; at least one element). Usage:
/// `STORAGE | COPY_SRC`, so that it can be read back or copied on.
///
/// ```no_run
/// # use alhazen::{GpuContext, Output, Precision, ReceiverKind, Variant};
/// # let gpu = GpuContext::new()?;
/// let variant = Variant::new(ReceiverKind::Points, &[Output::Normal])?.with_precision(Precision::F64);
/// let normals = alhazen::gpu::output_buffer(&gpu.device, &variant, Output::Normal, 10);
/// assert_eq!(normals.size(), 320);
/// # Ok::<(), alhazen::Error>(())
/// ```
pub fn output_buffer(
    device: &wgpu::Device,
    variant: &Variant,
    output: Output,
    count: u32,
) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(&format!("alhazen {} output", output.name())),
        size: u64::from(count.max(1)) * variant.stride(output),
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    })
}
