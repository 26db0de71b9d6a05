//! The GPU kernel host: pipeline variants, bind group layouts and recording
//! into a caller's command encoder.
//!
//! [`Kernel`] is the embedding API. It is built on a `wgpu::Device` that the
//! caller owns and records dispatches into the caller's `CommandEncoder`,
//! reading receivers from and writing results to the caller's buffers. It
//! never submits, never blocks and holds no global state. Readback and tiling
//! over many receivers are a convenience layer on top, in [`crate::gpu`].
//!
//! # Buffer layouts
//!
//! All buffers are storage buffers, indexed by the receiver's index within
//! the dispatch (`0..count`), and bound at offsets that are multiples of the
//! device's `min_storage_buffer_offset_alignment` (256 on most adapters).
//!
//! | binding | name            | element            | stride | content |
//! |---------|-----------------|--------------------|--------|---------|
//! | 0       | params          | [`KernelParams`]   | 160    | uniform |
//! | 1       | receivers       | `vec4<f32>`        | 16     | sphere-local S in xyz, w ignored (points mode) |
//! | 1       | grid table      | `vec2<f32>`        | 8      | (cos, sin) of each column's longitude, then of each row's latitude (environment grid) |
//! | 2       | normal          | `vec4<f32>`        | 16     | N in xyz (NaN unless lit), w = 0 |
//! | 3       | mask            | `u32`              | 4      | 0 lit, 1 shadowed, 2 inside |
//! | 4       | point           | `vec4<f32>`        | 16     | world C + R·N in xyz, w = 1 (NaN unless lit) |
//! | 5       | path_length     | `f32`              | 4      | world path length light → P → S (NaN unless lit) |
//! | 6       | incidence       | `f32`              | 4      | cos θ of the angle of incidence (NaN unless lit) |
//! | 7       | irradiance      | `f32`              | 4      | reflected irradiance at S, normal to the ray (0 unless lit) |
//!
//! Only the bindings of the variant's outputs exist in its layout.

use std::borrow::Cow;

use bytemuck::{Pod, Zeroable};
use glam::DVec3;
use serde::{Deserialize, Serialize};
use wgpu::util::DeviceExt;

use crate::error::{Error, Result};
use crate::scene::{LocalLight, Sphere};
use crate::shader::{KERNEL_WGSL, REFLECTION_WGSL, VARIANTS_WGSL, preprocess, reflection_wgsl_f64};

/// Invocations per workgroup. Keep in sync with `WORKGROUP_SIZE` in `shaders/kernel.wgsl`.
pub const WORKGROUP_SIZE: u32 = 64;

/// Workgroups per dispatch dimension that every adapter supports.
pub const MAX_WORKGROUPS_PER_DIMENSION: u32 = 65535;

/// Uniform parameters of one dispatch.
///
/// Keep in sync with `struct Params` in `shaders/kernel.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct KernelParams {
    /// Sphere-local light, homogeneous: w = 1 point, w = 0 directional.
    /// Set it, and the three prepared fields after it, with
    /// [`KernelParams::set_light`] (or [`KernelParams::points`]): the kernel
    /// reads the prepared fields, not this one, for the solve.
    pub light: [f32; 4],
    /// [`PreparedLight::dir`], w = 0. Set with [`KernelParams::set_light`].
    pub light_dir: [f32; 4],
    /// [`PreparedLight::u`], w = 0.
    pub light_u: [f32; 4],
    /// [`PreparedLight::terms`].
    pub light_terms: [f32; 4],
    /// Grid origin (plane: first cell's corner; env: map centre), sphere-local.
    pub origin: [f32; 4],
    /// Plane: step between columns. Env: map x axis × map radius.
    pub axis_u: [f32; 4],
    /// Plane: step between rows. Env: map y axis × map radius.
    pub axis_v: [f32; 4],
    /// Env: map z (up) axis × map radius.
    pub axis_w: [f32; 4],
    /// World sphere centre (xyz) and radius (w).
    pub sphere: [f32; 4],
    /// Receivers in this dispatch.
    pub count: u32,
    /// Grids: the grid row of the dispatch's first receiver (grid dispatches
    /// cover whole rows: `count` is a multiple of `width`). Points: unused.
    pub first: u32,
    /// Grid columns.
    pub width: u32,
    /// Point light intensity, or directional beam irradiance.
    pub intensity: f32,
}

const _: () = assert!(std::mem::size_of::<KernelParams>() == 160);

impl KernelParams {
    /// Parameters for a points dispatch; grids set their fields on top.
    pub fn points(light: &LocalLight, sphere: &Sphere, intensity: f32, count: u32) -> Self {
        let mut params = KernelParams {
            sphere: sphere_f32(sphere),
            count,
            intensity,
            ..Zeroable::zeroed()
        };
        params.set_light(light);
        params
    }

    /// Sets the light and its host-prepared terms together.
    pub fn set_light(&mut self, light: &LocalLight) {
        let prepared = PreparedLight::new(light);
        self.light = light.to_f32();
        self.light_dir = [prepared.dir[0], prepared.dir[1], prepared.dir[2], 0.0];
        self.light_u = [prepared.u[0], prepared.u[1], prepared.u[2], 0.0];
        self.light_terms = prepared.terms;
    }
}

/// What the kernel needs of the light alone, computed once per dispatch on
/// the host in f64 from the f32-rounded light instead of once per receiver.
///
/// Keep in sync with `struct PreparedLight` and `prepare_light` in
/// `shaders/reflection.wgsl`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PreparedLight {
    /// The f32 light xyz times the power of two that brings its largest
    /// component into [0.5, 1) (exact: the same bits as the shader's).
    pub dir: [f32; 3],
    /// Unit vector towards the light.
    pub u: [f32; 3],
    /// 1/d, 1 − 1/d, tan(α/2), 1 − tan(α/2) (see `BodyTerms`).
    pub terms: [f32; 4],
}

impl PreparedLight {
    /// Prepares a sphere-local light as the kernel receives it (f32-rounded).
    pub fn new(light: &LocalLight) -> PreparedLight {
        let rounded = light.rounded_to_f32();
        let xyz = rounded.xyz().as_vec3();
        let m = xyz.abs().max_element();
        // The shader's `pow2_scale`: k = 2^(126 - b) for biased exponent b.
        let b = ((m.to_bits() >> 23) & 0xff).clamp(1, 252);
        let k = f32::from_bits((253 - b) << 23);
        let dir = xyz * k;
        let u = dir.as_dvec3().normalize().as_vec3();
        let t = crate::reference::light_terms(&rounded);
        PreparedLight {
            dir: dir.to_array(),
            u: u.to_array(),
            terms: [
                t.inv as f32,
                t.one_minus_inv as f32,
                t.tan_half_cap as f32,
                t.one_minus_tan_half_cap as f32,
            ],
        }
    }
}

fn sphere_f32(sphere: &Sphere) -> [f32; 4] {
    let c = sphere.centre.as_vec3();
    [c.x, c.y, c.z, sphere.radius as f32]
}

/// Where a kernel's receivers come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReceiverKind {
    /// A storage buffer of sphere-local points (binding 1).
    Points,
    /// A plane grid generated in the shader from `origin`, `axis_u`, `axis_v`.
    PlaneGrid,
    /// An equirectangular environment grid generated in the shader from the
    /// grid table (binding 1) and the map axes.
    EnvGrid,
}

impl ReceiverKind {
    fn feature(self) -> &'static str {
        match self {
            ReceiverKind::Points => "receivers_points",
            ReceiverKind::PlaneGrid => "receivers_plane",
            ReceiverKind::EnvGrid => "receivers_env",
        }
    }
}

/// One kind of per-receiver output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Output {
    /// Unit normal N (`vec4<f32>`, binding 2).
    Normal,
    /// Status only (`u32`, binding 3).
    Mask,
    /// World reflection point C + R·N (`vec4<f32>`, binding 4).
    Point,
    /// Path length |L − P| + |P − S| in world units (`f32`, binding 5). For a
    /// directional light the first leg is measured from the plane through C
    /// normal to the beam.
    PathLength,
    /// cos θ, the cosine of the angle of incidence (`f32`, binding 6).
    Incidence,
    /// Reflected irradiance at the receiver (`f32`, binding 7).
    Irradiance,
}

impl Output {
    /// All outputs, in binding order.
    pub const ALL: [Output; 6] = [
        Output::Normal,
        Output::Mask,
        Output::Point,
        Output::PathLength,
        Output::Incidence,
        Output::Irradiance,
    ];

    /// The binding index of this output.
    pub fn binding(self) -> u32 {
        match self {
            Output::Normal => 2,
            Output::Mask => 3,
            Output::Point => 4,
            Output::PathLength => 5,
            Output::Incidence => 6,
            Output::Irradiance => 7,
        }
    }

    /// Bytes per receiver in this output's buffer.
    pub fn stride(self) -> u64 {
        match self {
            Output::Normal | Output::Point => 16,
            _ => 4,
        }
    }

    /// Name, as used in scene files and output file names.
    pub fn name(self) -> &'static str {
        match self {
            Output::Normal => "normal",
            Output::Mask => "mask",
            Output::Point => "point",
            Output::PathLength => "path_length",
            Output::Incidence => "incidence",
            Output::Irradiance => "irradiance",
        }
    }

    fn feature(self) -> &'static str {
        match self {
            Output::Normal => "out_normal",
            Output::Mask => "out_mask",
            Output::Point => "out_point",
            Output::PathLength => "out_path_length",
            Output::Incidence => "out_incidence",
            Output::Irradiance => "out_irradiance",
        }
    }

    /// True when this output needs N, i.e. a solve.
    pub fn needs_solve(self) -> bool {
        self != Output::Mask
    }
}

/// Which kind of light a variant is compiled for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LightKind {
    /// A point light at a finite position.
    #[default]
    Point,
    /// A light at infinity.
    Directional,
}

impl LightKind {
    /// The kind of a sphere-local light.
    pub fn of(light: &LocalLight) -> LightKind {
        if light.is_directional() {
            LightKind::Directional
        } else {
            LightKind::Point
        }
    }
}

/// How the kernel finds the root. All but the default exist for the
/// error-against-run-time report. In scene files and on the command line a
/// solver is its [`Solver::name`]: `robust`, `newton-K`, `closed-form`,
/// `f64` or `store-only`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum Solver {
    /// The default: factored residual, bracketed Newton to convergence, f32.
    #[default]
    Robust,
    /// The same residual and guess with exactly this many Newton steps,
    /// clamped to the bracket, no convergence test.
    FixedNewton(u8),
    /// Eberly's scaled quartic solved in closed form (Ferrari) in f32.
    ClosedForm,
    /// The robust method in f64 (needs `Features::SHADER_F64`); f32 in and out.
    F64,
    /// Writes the same outputs without solving anything: the timing floor.
    StoreOnly,
}

impl TryFrom<String> for Solver {
    type Error = String;

    fn try_from(name: String) -> Result<Solver, String> {
        Solver::from_name(&name).ok_or_else(|| {
            format!(
                "unknown solver '{name}': robust, newton-1 … newton-16, closed-form, f64 or store-only"
            )
        })
    }
}

impl From<Solver> for String {
    fn from(solver: Solver) -> String {
        solver.name()
    }
}

impl Solver {
    /// Name, as used on the command line and in reports.
    pub fn name(self) -> String {
        match self {
            Solver::Robust => "robust".into(),
            Solver::FixedNewton(k) => format!("newton-{k}"),
            Solver::ClosedForm => "closed-form".into(),
            Solver::F64 => "f64".into(),
            Solver::StoreOnly => "store-only".into(),
        }
    }

    /// Parses a [`Solver::name`].
    pub fn from_name(name: &str) -> Option<Solver> {
        match name {
            "robust" => Some(Solver::Robust),
            "closed-form" => Some(Solver::ClosedForm),
            "f64" => Some(Solver::F64),
            "store-only" => Some(Solver::StoreOnly),
            _ => name
                .strip_prefix("newton-")
                .and_then(|k| k.parse().ok())
                .filter(|&k| (1..=16).contains(&k))
                .map(Solver::FixedNewton),
        }
    }

    fn feature(self) -> &'static str {
        match self {
            Solver::Robust => "solver_robust",
            Solver::FixedNewton(_) => "solver_fixed",
            Solver::ClosedForm => "solver_closed_form",
            Solver::F64 => "solver_f64",
            Solver::StoreOnly => "store_only",
        }
    }
}

/// Everything that selects a compiled pipeline.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Variant {
    /// Where receivers come from.
    pub receivers: ReceiverKind,
    /// Outputs, sorted and without duplicates.
    pub outputs: Vec<Output>,
    /// Point or directional light.
    pub light: LightKind,
    /// Root finder.
    pub solver: Solver,
}

impl Variant {
    /// A variant with the given receivers and outputs and the default solver.
    pub fn new(receivers: ReceiverKind, outputs: &[Output]) -> Result<Variant> {
        let mut outputs = outputs.to_vec();
        outputs.sort();
        outputs.dedup();
        if outputs.is_empty() {
            return Err(Error::InvalidInput(
                "a kernel needs at least one output".into(),
            ));
        }
        Ok(Variant {
            receivers,
            outputs,
            light: LightKind::default(),
            solver: Solver::default(),
        })
    }

    /// The same variant for another kind of light.
    pub fn with_light(mut self, light: LightKind) -> Variant {
        self.light = light;
        self
    }

    /// The same variant with another solver.
    pub fn with_solver(mut self, solver: Solver) -> Variant {
        self.solver = solver;
        self
    }

    /// True when this variant contains an output.
    pub fn has(&self, output: Output) -> bool {
        self.outputs.contains(&output)
    }

    /// Preprocessor features of this variant.
    pub fn features(&self) -> Vec<&'static str> {
        let mut features = vec![self.receivers.feature()];
        features.extend(self.outputs.iter().map(|o| o.feature()));
        if self.outputs.iter().any(|o| o.needs_solve()) {
            features.push("needs_solve");
        }
        if self
            .outputs
            .iter()
            .any(|o| !matches!(o, Output::Normal | Output::Mask))
        {
            features.push("needs_world");
        }
        if self.light == LightKind::Directional {
            features.push("light_directional");
        }
        features.push(self.solver.feature());
        features
    }

    /// A short name, used in labels and reports.
    pub fn name(&self) -> String {
        let outputs: Vec<_> = self.outputs.iter().map(|o| o.name()).collect();
        format!(
            "{:?}/{:?}/{}/{}",
            self.receivers,
            self.light,
            outputs.join("+"),
            self.solver.name()
        )
    }

    /// The complete WGSL of this variant: the maths followed by the
    /// specialised entry shader.
    pub fn wgsl(&self) -> Result<String> {
        let features = self.features();
        let mut source = preprocess(REFLECTION_WGSL, &features)?;
        match self.solver {
            Solver::FixedNewton(k) => {
                source.push_str(&format!("\nconst FIXED_NEWTON_STEPS: i32 = {k};\n"));
                source.push_str(&preprocess(VARIANTS_WGSL, &features)?);
            }
            Solver::ClosedForm => source.push_str(&preprocess(VARIANTS_WGSL, &features)?),
            Solver::F64 => source.push_str(&reflection_wgsl_f64()?),
            Solver::Robust | Solver::StoreOnly => {}
        }
        source.push('\n');
        source.push_str(&preprocess(KERNEL_WGSL, &features)?);
        Ok(source)
    }
}

/// Buffers of one dispatch. Each binding must hold at least `count` elements
/// from its offset; outputs the variant lacks must be `None`.
#[derive(Debug, Default)]
pub struct KernelBindings<'a> {
    /// Sphere-local receivers (points mode) or the grid table (env grid).
    pub receivers: Option<wgpu::BufferBinding<'a>>,
    /// One binding per output of the variant, indexed like [`Output::ALL`].
    pub outputs: [Option<wgpu::BufferBinding<'a>>; 6],
}

impl<'a> KernelBindings<'a> {
    /// Bindings whose receivers (binding 1) are the whole of `receivers`.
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
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::ComputePipeline,
}

fn storage_entry(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

impl Kernel {
    /// Compiles `variant` on `device`. Validation errors are returned, not
    /// sent to the device's uncaptured-error handler.
    pub fn new(device: &wgpu::Device, variant: &Variant) -> Result<Kernel> {
        if variant.solver == Solver::F64 && !device.features().contains(wgpu::Features::SHADER_F64)
        {
            return Err(Error::MissingFeature(
                "SHADER_F64 (for the f64 kernel)".into(),
            ));
        }
        let source = variant.wgsl()?;
        // Validate with naga first: a clear message naming the variant,
        // rather than a device error.
        crate::shader::validate_wgsl(&variant.name(), &source)?;
        let label = format!("alhazen {}", variant.name());
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(&label),
            source: wgpu::ShaderSource::Wgsl(Cow::Owned(source)),
        });
        let mut entries = vec![
            // 0: KernelParams, one small uniform per dispatch.
            wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: wgpu::BufferSize::new(
                        std::mem::size_of::<KernelParams>() as u64
                    ),
                },
                count: None,
            },
        ];
        // 1: receivers (points) or grid table (env grid), read only.
        if variant.receivers != ReceiverKind::PlaneGrid {
            entries.push(storage_entry(1, true));
        }
        // 2..=7: one read-write storage buffer per requested output.
        entries.extend(
            variant
                .outputs
                .iter()
                .map(|o| storage_entry(o.binding(), false)),
        );
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(&label),
            entries: &entries,
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(&label),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(&label),
            layout: Some(&pipeline_layout),
            module: &module,
            entry_point: Some("main"),
            compilation_options: Default::default(),
            cache: None,
        });
        if let Some(error) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!("{label}: {error}")));
        }
        Ok(Kernel {
            variant: variant.clone(),
            layout,
            pipeline,
        })
    }

    /// The variant this kernel was compiled for.
    pub fn variant(&self) -> &Variant {
        &self.variant
    }

    /// Records one dispatch over `params.count` receivers into `encoder`.
    ///
    /// Creates one 160-byte uniform buffer for `params` (mapped at creation,
    /// so no queue write is needed) and one bind group. `count` may be up to
    /// 65535 × 65535 × 64; the bindings must be large enough and within the
    /// device's storage-binding limit, which [`crate::gpu`] ensures by tiling.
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
        let label = format!("alhazen {}", self.variant.name());
        let directional = params.light[3] == 0.0;
        if directional != (self.variant.light == LightKind::Directional) {
            return Err(Error::InvalidInput(format!(
                "{label}: compiled for a {:?} light, given light w = {}",
                self.variant.light, params.light[3]
            )));
        }
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(&label),
            contents: bytemuck::bytes_of(params),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let mut entries = vec![wgpu::BindGroupEntry {
            binding: 0,
            resource: uniform.as_entire_binding(),
        }];
        if self.variant.receivers != ReceiverKind::PlaneGrid {
            let receivers = bindings.receivers.clone().ok_or_else(|| {
                Error::InvalidInput(format!("{label}: the receivers binding is missing"))
            })?;
            entries.push(wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::Buffer(receivers),
            });
        }
        for (index, output) in Output::ALL.iter().enumerate() {
            match (&bindings.outputs[index], self.variant.has(*output)) {
                (Some(binding), true) => entries.push(wgpu::BindGroupEntry {
                    binding: output.binding(),
                    resource: wgpu::BindingResource::Buffer(binding.clone()),
                }),
                (None, false) => {}
                (None, true) => {
                    return Err(Error::InvalidInput(format!(
                        "{label}: the {} output binding is missing",
                        output.name()
                    )));
                }
                (Some(_), false) => {
                    return Err(Error::InvalidInput(format!(
                        "{label}: this variant has no {} output",
                        output.name()
                    )));
                }
            }
        }
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(&label),
            layout: &self.layout,
            entries: &entries,
        });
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
            pass.set_bind_group(0, &bind_group, &[]);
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
/// layout of binding 1 in points mode.
pub fn pack_receivers(local: &[DVec3]) -> Vec<[f32; 4]> {
    local
        .iter()
        .map(|p| {
            let v = p.as_vec3();
            [v.x, v.y, v.z, 0.0]
        })
        .collect()
}

/// A storage buffer of receivers for binding 1, in the layout of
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

/// A storage buffer for `count` receivers of `output`. Usage:
/// `STORAGE | COPY_SRC`, so that it can be read back or copied on.
pub fn output_buffer(device: &wgpu::Device, output: Output, count: u32) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(&format!("alhazen {} output", output.name())),
        size: count.max(1) as u64 * output.stride(),
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    })
}
