//! An engine's own shader that prepends `REFLECTION_WGSL` and calls
//! `reflection_point` itself, with its own bindings and workgroup size.

mod common;

use alhazen::compare::angle_between;
use alhazen::reference::reflection_point;
use alhazen::scene::{LocalLight, Status};
use alhazen::shader::{REFLECTION_WGSL, validate_wgsl};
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
    let glints: Vec<[f32; 4]> =
        bytemuck::pod_collect_to_vec(&alhazen::gpu::download(&gpu.context, &output).unwrap());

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
