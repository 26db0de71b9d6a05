//! The reflection maths as a naga_oil module: a user compute shader that
//! does `#import alhazen::reflection::reflection_point`, composed with
//! naga_oil 0.23, validated with naga, run on lavapipe, and compared with
//! the f32 CPU twin and the crate's own kernel on the stress suite.

mod common;

use alhazen::eval::stress;
use alhazen::math::compare::angle_between;
use alhazen::math::real::{V3, V4};
use alhazen::math::{reference, twin};
use alhazen::shader::{REFLECTION_F64_INTERFACE, REFLECTION_INTERFACE, reflection_module};
use alhazen::{Precision, Status};
use glam::Vec3;
use naga_oil::compose::{Composer, NagaModuleDescriptor};
use wgpu::util::DeviceExt;

/// A user's compute shader: its own bindings, workgroup size and names,
/// among them names that the module uses internally (`two_sum`,
/// `BodyTerms`, `MAX_NEWTON_STEPS`), which must not clash with the import.
const USER_SHADER: &str = r#"
#import alhazen::reflection::{reflection_point, Reflection, STATUS_LIT}

struct BodyTerms { weight: f32 }
const MAX_NEWTON_STEPS: u32 = 3u;
fn two_sum(a: f32, b: f32) -> f32 { return a + b; }

struct UserLight { position: vec4<f32> }
@group(0) @binding(0) var<uniform> user_light: UserLight;
@group(0) @binding(1) var<storage, read> probes: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> glints: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> lit: array<u32>;

@compute @workgroup_size(32)
fn shade(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= arrayLength(&probes) { return; }
    let r: Reflection = reflection_point(probes[id.x].xyz, user_light.position);
    let unused = BodyTerms(two_sum(1.0, f32(MAX_NEWTON_STEPS)));
    glints[id.x] = vec4<f32>(r.normal, unused.weight * 0.0);
    lit[id.x] = select(r.status + 10u, 0u, r.status == STATUS_LIT);
}
"#;

/// naga_oil's decoration of the names of an imported module.
const DECORATION: &str = "X_naga_oil_mod_X";

/// The user shader composed with the crate's module, validated by naga, and
/// written back as WGSL for wgpu.
fn composed() -> (naga::Module, String) {
    let mut composer = Composer::default();
    composer
        .add_composable_module(reflection_module(Precision::F32))
        .expect("the module is added");
    let module = composer
        .make_naga_module(NagaModuleDescriptor {
            source: USER_SHADER,
            file_path: "user.wgsl",
            ..Default::default()
        })
        .unwrap_or_else(|e| panic!("{}", e.emit_to_string(&composer)));
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(&module)
    .expect("the composed module validates");
    let wgsl =
        naga::back::wgsl::write_string(&module, &info, naga::back::wgsl::WriterFlags::empty())
            .expect("the composed module writes as WGSL");
    (module, wgsl)
}

#[test]
fn the_module_composes_and_keeps_its_internal_names_to_itself() {
    let (module, wgsl) = composed();
    let functions: Vec<&str> = module
        .functions
        .iter()
        .filter_map(|(_, f)| f.name.as_deref())
        .collect();
    // The user's own `two_sum` is there under its own name; the module's
    // functions, `reflection_point` among them, are all decorated.
    assert!(functions.contains(&"two_sum"), "{functions:?}");
    let decorated: Vec<&&str> = functions
        .iter()
        .filter(|f| f.contains(DECORATION))
        .collect();
    assert!(
        decorated.iter().any(|f| f.starts_with("reflection_point")),
        "{functions:?}"
    );
    assert!(
        decorated.iter().any(|f| f.starts_with("two_sum")),
        "the module's two_sum is reached through reflection_point: {functions:?}"
    );
    assert_eq!(functions.len(), decorated.len() + 1, "{functions:?}");
    let types: Vec<&str> = module
        .types
        .iter()
        .filter_map(|(_, t)| t.name.as_deref())
        .collect();
    assert!(types.contains(&"BodyTerms"), "{types:?}");
    assert!(
        types
            .iter()
            .any(|t| t.starts_with("BodyTerms") && t.contains(DECORATION))
    );
    // What wgpu will compile validates as plain WGSL too.
    alhazen::shader::validate_wgsl("composed", &wgsl).unwrap();
}

/// Every interface item of both modules can be imported by name.
#[test]
fn every_interface_item_imports() {
    for (precision, items, path, ty) in [
        (
            Precision::F32,
            REFLECTION_INTERFACE,
            alhazen::shader::REFLECTION_IMPORT_PATH,
            "f32",
        ),
        (
            Precision::F64,
            REFLECTION_F64_INTERFACE,
            alhazen::shader::REFLECTION_F64_IMPORT_PATH,
            "f64",
        ),
    ] {
        let mut composer =
            Composer::default().with_capabilities(naga::valid::Capabilities::FLOAT64);
        composer
            .add_composable_module(reflection_module(precision))
            .unwrap();
        let [
            point,
            prepared,
            prepare,
            status,
            status_prepared,
            reflection,
            light_type,
            lit,
            shadowed,
            inside,
        ] = items;
        let source = format!(
            "#import {path}::{{{}}}
@group(0) @binding(0) var<storage, read_write> out: array<u32>;
@compute @workgroup_size(1)
fn main() {{
    let s = vec3<{ty}>(2.0, 0.0, 2.0);
    let l = vec4<{ty}>(0.0, 0.0, 3.0, 1.0);
    let p: {light_type} = {prepare}(l);
    let a: {reflection} = {point}(s, l);
    let b: {reflection} = {prepared}(s, p);
    out[0] = a.status + b.status + {status}(s, l) + {status_prepared}(s, p);
    out[1] = {lit} + {shadowed} + {inside};
}}",
            items.join(", ")
        );
        let module = composer
            .make_naga_module(NagaModuleDescriptor {
                source: &source,
                file_path: "interface.wgsl",
                ..Default::default()
            })
            .unwrap_or_else(|e| panic!("{precision:?}: {}", e.emit_to_string(&composer)));
        assert_eq!(module.entry_points.len(), 1);
    }
}

/// The composed shader's results on `receivers` with one light: (normal,
/// status) per receiver.
fn run_composed(
    gpu: &alhazen::GpuContext,
    wgsl: &str,
    receivers: &[Vec3],
    light: [f32; 4],
) -> Vec<(Vec3, u32)> {
    let device = &gpu.device;
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("user shader (naga_oil)"),
        source: wgpu::ShaderSource::Wgsl(wgsl.into()),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("user pipeline (naga_oil)"),
        layout: None,
        module: &module,
        entry_point: Some("shade"),
        compilation_options: Default::default(),
        cache: None,
    });
    let probes: Vec<[f32; 4]> = receivers.iter().map(|s| [s.x, s.y, s.z, 0.0]).collect();
    let init = |label: &str, contents: &[u8], usage| {
        device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents,
            usage,
        })
    };
    let uniform = init(
        "user light",
        bytemuck::cast_slice(&light),
        wgpu::BufferUsages::UNIFORM,
    );
    let input = init(
        "user probes",
        bytemuck::cast_slice(&probes),
        wgpu::BufferUsages::STORAGE,
    );
    let output = |label: &str, size: u64| {
        device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        })
    };
    let n = receivers.len() as u64;
    let glints = output("user glints", n * 16);
    let lit = output("user status", n * 4);
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("user bind group"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[&uniform, &input, &glints, &lit]
            .iter()
            .enumerate()
            .map(|(i, b)| wgpu::BindGroupEntry {
                binding: i as u32,
                resource: b.as_entire_binding(),
            })
            .collect::<Vec<_>>(),
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let mut pass = encoder.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.dispatch_workgroups((n as u32).div_ceil(32), 1, 1);
    }
    gpu.queue.submit([encoder.finish()]);
    let normals: Vec<[f32; 4]> =
        alhazen::gpu::download_pod(&gpu.device, &gpu.queue, &glints).unwrap();
    let status: Vec<u32> = alhazen::gpu::download_pod(&gpu.device, &gpu.queue, &lit).unwrap();
    normals
        .iter()
        .zip(status)
        .map(|(g, s)| (Vec3::new(g[0], g[1], g[2]), if s == 0 { 0 } else { s - 10 }))
        .collect()
}

/// Bit for bit against the f32 twin, wherever the crate's kernel is; and
/// the same statuses as the kernel and normals within the kernel's own
/// bound (1e-6 rad against its twin, `tests/gpu_vs_cpu.rs`) of its normals.
#[test]
fn the_composed_shader_matches_the_f32_twin_where_the_kernel_does() {
    let Some(mut gpu) =
        common::gpu("the_composed_shader_matches_the_f32_twin_where_the_kernel_does")
    else {
        return;
    };
    let (_, wgsl) = composed();
    let suite = stress::suite().unwrap();
    let (mut lit, mut kernel_equal, mut composed_equal, mut both) = (0, 0, 0, 0);
    let mut worst = 0.0f64;
    for case in &suite {
        let receivers: Vec<Vec3> = case.receivers.iter().map(|s| s.as_vec3()).collect();
        let light = case.light.rounded_to_f32();
        let light_f32 = light.0.as_vec4();
        let kernel = stress::gpu_solve(&mut gpu, &case.receivers, &light).unwrap();
        let composed = run_composed(&gpu.context, &wgsl, &receivers, light_f32.to_array());
        let l = V4::new(light_f32.x, light_f32.y, light_f32.z, light_f32.w);
        for (i, s) in receivers.iter().enumerate() {
            // The composed shader prepares the light in f32, as its twin
            // `twin::reflection_point` does; the kernel gets it prepared on
            // the host (`reference::reflection_point_f32`).
            let own_twin = twin::reflection_point(V3::from(*s), l);
            let (kernel_twin, kernel_twin_status) = reference::reflection_point_f32(*s, &light);
            let (k_normal, k_status) = kernel[i];
            let (c_normal, c_status) = composed[i];
            assert_eq!(
                c_status,
                own_twin.status.code() as u32,
                "case {:?} receiver {s}: status against the twin",
                case.category
            );
            if k_status != Status::Lit || kernel_twin_status != Status::Lit {
                continue;
            }
            lit += 1;
            let bits = |v: Vec3| v.to_array().map(f32::to_bits);
            let k_eq = bits(k_normal.as_vec3()) == bits(kernel_twin);
            let c_eq = bits(c_normal) == bits(Vec3::from(own_twin.normal));
            kernel_equal += k_eq as usize;
            composed_equal += c_eq as usize;
            both += (k_eq && c_eq) as usize;
            assert!(
                !k_eq || c_eq,
                "case {:?} receiver {s}: the kernel equals its twin bit for bit, the composed shader \
                 gives {c_normal} against its twin's {:?}",
                case.category,
                Vec3::from(own_twin.normal)
            );
            worst = worst.max(angle_between(c_normal.as_dvec3(), k_normal));
        }
    }
    eprintln!(
        "{lit} lit stress receivers: the kernel equals its f32 twin bit for bit on {kernel_equal}, \
         the composed shader its own on {composed_equal} (both {both}); composed vs kernel at most \
         {worst:e} rad"
    );
    assert!(lit > 1000, "the suite needs lit receivers, got {lit}");
    assert!(worst <= 1e-6, "composed vs kernel {worst:e} rad");
}
