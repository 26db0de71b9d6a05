//! An engine's own shader that prepends `REFLECTION_WGSL` and calls
//! `reflection_point` itself, with its own bindings and workgroup size.

mod common;

use alhazen::math::compare::angle_between;
use alhazen::math::reference::reflection_point;
use alhazen::shader::{REFLECTION_WGSL, validate_wgsl};
use alhazen::{LocalLight, Status};
use glam::{DVec3, DVec4};
use wgpu::util::DeviceExt;

/// The composed shader computes the same f32 maths as the crate's kernel.
const MAX_ANGULAR_ERROR: f64 = 1e-5;

const ENGINE_SHADER: &str = r#"
struct EngineLight { position: vec4<f32> }
@group(0) @binding(0) var<uniform> engine_light: EngineLight;
@group(0) @binding(1) var<storage, read> probes: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> glints: array<vec4<f32>>;

@compute @workgroup_size(32)
fn shade(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= arrayLength(&probes) { return; }
    let r = reflection_point(probes[id.x].xyz, engine_light.position);
    glints[id.x] = vec4<f32>(r.normal, f32(r.status));
}
"#;

#[test]
fn reflection_function_composes_into_an_engine_shader() {
    let source = format!("{REFLECTION_WGSL}\n{ENGINE_SHADER}");
    validate_wgsl("engine shader", &source).unwrap();
    let Some(gpu) = common::gpu("reflection_function_composes_into_an_engine_shader") else {
        return;
    };
    let device = &gpu.context.device;
    let queue = &gpu.context.queue;
    let mut rng = common::Rng(21);
    let light = DVec4::new(2.0, 3.0, -1.0, 1.0);
    let probes: Vec<[f32; 4]> = (0..1000)
        .map(|_| {
            let p = rng.in_cube(6.0).as_vec3();
            [p.x, p.y, p.z, 0.0]
        })
        .collect();
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("engine shader"),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("engine pipeline"),
        layout: None,
        module: &module,
        entry_point: Some("shade"),
        compilation_options: Default::default(),
        cache: None,
    });
    let light_f32 = light.as_vec4().to_array();
    let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("engine light"),
        contents: bytemuck::cast_slice(&light_f32),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let input = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("engine probes"),
        contents: bytemuck::cast_slice(&probes),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let size = (probes.len() * 16) as u64;
    let output = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("engine glints"),
        size,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("engine bind group"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: uniform.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: input.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: output.as_entire_binding(),
            },
        ],
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let mut pass = encoder.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.dispatch_workgroups((probes.len() as u32).div_ceil(32), 1, 1);
    }
    queue.submit([encoder.finish()]);
    let glints: Vec<[f32; 4]> = alhazen::gpu::download_pod(device, queue, &output).unwrap();

    let local_light = LocalLight(light.as_vec4().as_dvec4());
    let mut lit = 0;
    for (p, g) in probes.iter().zip(&glints) {
        let s = DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
        let r = reflection_point(s, &local_light);
        assert_eq!(g[3] as u8, r.status.code(), "status at {s}");
        if r.status == Status::Lit {
            lit += 1;
            let n = DVec3::new(g[0] as f64, g[1] as f64, g[2] as f64);
            let e = angle_between(n, r.normal);
            assert!(e <= MAX_ANGULAR_ERROR, "at {s}: {e:e} rad");
        }
    }
    assert!(lit > 100, "the test needs lit probes, got {lit}");
}

/// `Kernel::record` checks the caller's buffers against the layout it read
/// from the shader: too small, missing or extra bindings are refused before
/// anything is recorded.
#[test]
fn record_refuses_bindings_that_do_not_fit_the_dispatch() {
    use alhazen::KernelBindings;
    use alhazen::Variant;
    use alhazen::gpu;
    use alhazen::gpu::PackedReceivers;
    use alhazen::{Kernel, KernelParams, Light, Output, ReceiverKind, Setup, Sphere};
    let Some(gpu) = common::gpu("record_refuses_bindings_that_do_not_fit_the_dispatch") else {
        return;
    };
    let device = &gpu.context.device;
    let variant = Variant::new(ReceiverKind::Points, &[Output::Normal, Output::Mask]).unwrap();
    let kernel = Kernel::new(device, &variant).unwrap();
    assert_eq!(kernel.binding(Output::Normal), Some(2));
    assert_eq!(kernel.binding(Output::Point), None);
    let setup = Setup::new(Sphere::UNIT, Light::Point(DVec3::new(0.0, 0.0, 3.0))).unwrap();
    let receivers =
        gpu::receivers_buffer(device, &PackedReceivers::F32(vec![[2.0, 0.0, 2.0, 0.0]; 4]));
    let normal = gpu::output_buffer(device, &variant, Output::Normal, 4);
    let mask = gpu::output_buffer(device, &variant, Output::Mask, 3); // one short
    let with_point = Variant::new(ReceiverKind::Points, &[Output::Point]).unwrap();
    let point = gpu::output_buffer(device, &with_point, Output::Point, 4);
    let record = |count: u32, bindings: &KernelBindings<'_>| {
        let params = KernelParams::points(&setup, 1.0, count).unwrap();
        let mut encoder = device.create_command_encoder(&Default::default());
        kernel.record(device, &mut encoder, &params, bindings)
    };
    let good = || {
        KernelBindings::points(&receivers)
            .with_output(Output::Normal, normal.as_entire_buffer_binding())
            .with_output(Output::Mask, mask.as_entire_buffer_binding())
    };
    record(3, &good()).unwrap();
    let e = record(4, &good()).unwrap_err().to_string();
    assert!(e.contains("out_mask") && e.contains("12 bytes"), "{e}");
    let e = record(5, &good()).unwrap_err().to_string();
    assert!(e.contains("`receivers` binding holds 64 bytes"), "{e}");
    let missing = KernelBindings::points(&receivers)
        .with_output(Output::Normal, normal.as_entire_buffer_binding());
    assert!(
        record(1, &missing)
            .unwrap_err()
            .to_string()
            .contains("mask output binding is missing")
    );
    let extra = good().with_output(Output::Point, point.as_entire_buffer_binding());
    assert!(
        record(1, &extra)
            .unwrap_err()
            .to_string()
            .contains("no point output")
    );
    // A directional light on a pipeline compiled for a point light.
    let sun = Setup::new(Sphere::UNIT, Light::Directional(DVec3::Z)).unwrap();
    let params = KernelParams::points(&sun, 1.0, 1).unwrap();
    let mut encoder = device.create_command_encoder(&Default::default());
    assert!(
        kernel
            .record(device, &mut encoder, &params, &good())
            .is_err()
    );
}
