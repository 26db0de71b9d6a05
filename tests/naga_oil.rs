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
use alhazen::{LocalLight, Precision, Status};
use glam::Vec3;
use naga_oil::compose::{Composer, NagaModuleDescriptor};
use wgpu::util::DeviceExt;

/// A user's compute shader: its own bindings, workgroup size and names,
/// among them names that the module uses internally (`two_sum`,
/// `BodyTerms`, `MAX_NEWTON_STEPS`), which must not clash with the import.
const USER_SHADER: &str = r#"
#import alhazen::reflection::{reflection_point, reflection_point_prepared, prepared_light, Reflection, STATUS_LIT}

struct BodyTerms { weight: f32 }
const MAX_NEWTON_STEPS: u32 = 3u;
fn two_sum(a: f32, b: f32) -> f32 { return a + b; }

// The light as given, and as the host prepared it in f64.
struct UserLight { position: vec4<f32>, dir: vec4<f32>, u: vec4<f32>, terms: vec4<f32> }
@group(0) @binding(0) var<uniform> user_light: UserLight;
@group(0) @binding(1) var<storage, read> probes: array<vec4<f32>>;
// Per receiver: reflection_point's normal and status, then
// reflection_point_prepared's on the host-prepared light.
@group(0) @binding(2) var<storage, read_write> glints: array<vec4<f32>>;

@compute @workgroup_size(32)
fn shade(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= arrayLength(&probes) { return; }
    let s = probes[id.x].xyz;
    let r: Reflection = reflection_point(s, user_light.position);
    let unused = BodyTerms(two_sum(1.0, f32(MAX_NEWTON_STEPS)));
    let lit = r.status == STATUS_LIT;
    glints[2u * id.x] = vec4<f32>(r.normal, f32(r.status) + unused.weight * 0.0);
    let prepared = prepared_light(user_light.dir.xyz, user_light.u.xyz, user_light.terms);
    let p = reflection_point_prepared(s, prepared);
    glints[2u * id.x + 1u] = vec4<f32>(p.normal, f32(p.status));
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
            host_prepared,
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
    let q: {light_type} = {host_prepared}(p.dir, p.u, vec4<{ty}>(0.0, 1.0, 1.0, 0.0));
    let a: {reflection} = {point}(s, l);
    let b: {reflection} = {prepared}(s, p);
    out[0] = a.status + b.status + {status}(s, l) + {status_prepared}(s, q);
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

/// The composed shader's results on `receivers` with one light: per
/// receiver, (normal, status) of `reflection_point` and of
/// `reflection_point_prepared` on the host-prepared light.
fn run_composed(
    gpu: &alhazen::GpuContext,
    wgsl: &str,
    receivers: &[Vec3],
    light: &LocalLight,
) -> Vec<[(Vec3, u32); 2]> {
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
    let [dir, u, terms] = reference::prepared_light_uniform(light);
    let uniform: [[f32; 4]; 4] = [light.0.as_vec4().to_array(), dir, u, terms];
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
        bytemuck::cast_slice(&uniform),
        wgpu::BufferUsages::UNIFORM,
    );
    let input = init(
        "user probes",
        bytemuck::cast_slice(&probes),
        wgpu::BufferUsages::STORAGE,
    );
    let n = receivers.len() as u64;
    let glints = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("user glints"),
        size: n * 32,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("user bind group"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[&uniform, &input, &glints]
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
    let out: Vec<[f32; 4]> = alhazen::gpu::download_pod(&gpu.device, &gpu.queue, &glints).unwrap();
    let one = |g: &[f32; 4]| (Vec3::new(g[0], g[1], g[2]), g[3] as u32);
    out.chunks_exact(2)
        .map(|pair| [one(&pair[0]), one(&pair[1])])
        .collect()
}

/// On the stress suite, with the light as the kernel gets it (prepared on
/// the host: `reflection_point_prepared` and `prepared_light`), the composed
/// shader gives the kernel's statuses and lit normals bit for bit, so it
/// equals the kernel's f32 twin bit for bit on every lit receiver where the
/// kernel does. With the light
/// prepared in f32 on the GPU (`reflection_point`), its statuses are its
/// twin's but in the boundary band, and its normals are within
/// `MAX_F32_PREPARED_ANGLE` of the kernel's.
#[test]
fn the_composed_shader_matches_the_f32_twin_where_the_kernel_does() {
    let Some(mut gpu) =
        common::gpu("the_composed_shader_matches_the_f32_twin_where_the_kernel_does")
    else {
        return;
    };
    let (_, wgsl) = composed();
    let suite = stress::suite().unwrap();
    let (mut lit, mut kernel_equal, mut prepared_equal, mut own_equal, mut band) = (0, 0, 0, 0, 0);
    let mut worst = 0.0f64;
    for case in &suite {
        let receivers: Vec<Vec3> = case.receivers.iter().map(|s| s.as_vec3()).collect();
        let light = case.light.rounded_to_f32();
        let l = light.0.as_vec4();
        let kernel = stress::gpu_solve(&mut gpu, &case.receivers, &light).unwrap();
        let composed = run_composed(&gpu.context, &wgsl, &receivers, &light);
        for (i, s) in receivers.iter().enumerate() {
            let [(c_normal, c_status), (p_normal, p_status)] = composed[i];
            let (k_normal, k_status) = kernel[i];
            let what = format!("case {:?} receiver {s}", case.category);
            assert_eq!(
                p_status,
                k_status.code() as u32,
                "{what}: status against the kernel"
            );
            // reflection_point prepares the light itself in f32, as its
            // twin `twin::reflection_point` does.
            let own_twin = twin::reflection_point(V3::from(*s), V4::new(l.x, l.y, l.z, l.w));
            if c_status != own_twin.status.code() as u32 {
                // As for the kernel (tests/gpu_vs_cpu.rs): only in the
                // boundary band, where the status changes within 64
                // rounding units of the inputs.
                let c = stress::condition(s.as_dvec3(), &light).unwrap();
                assert!(
                    c.in_status_band,
                    "{what}: status {c_status}, its twin's {:?}",
                    own_twin.status
                );
                band += 1;
            }
            let (kernel_twin, kernel_twin_status) = reference::reflection_point_f32(*s, &light);
            if k_status != Status::Lit || kernel_twin_status != Status::Lit {
                continue;
            }
            lit += 1;
            let bits = |v: Vec3| v.to_array().map(f32::to_bits);
            let k_eq = bits(k_normal.as_vec3()) == bits(kernel_twin);
            let p_eq = bits(p_normal) == bits(kernel_twin);
            assert_eq!(
                bits(p_normal),
                bits(k_normal.as_vec3()),
                "{what}: the composed shader on the host-prepared light against the kernel"
            );
            kernel_equal += k_eq as usize;
            prepared_equal += p_eq as usize;
            assert!(
                !k_eq || p_eq,
                "{what}: the kernel equals its twin {kernel_twin} bit for bit, the composed shader gives {p_normal}"
            );
            if c_status == 0 {
                own_equal += (bits(c_normal) == bits(Vec3::from(own_twin.normal))) as usize;
                worst = worst.max(angle_between(c_normal.as_dvec3(), k_normal));
            }
        }
    }
    eprintln!(
        "{lit} lit stress receivers; bit for bit with the kernel's f32 twin: the kernel {kernel_equal}, \
         the composed shader on the host-prepared light {prepared_equal}; reflection_point (light \
         prepared in f32 on the GPU) equals its own twin on {own_equal}, is within {worst:e} rad of \
         the kernel, and has {band} status mismatches in the boundary band"
    );
    assert!(lit > 1000, "the suite needs lit receivers, got {lit}");
    assert!(
        worst <= MAX_F32_PREPARED_ANGLE,
        "reflection_point vs kernel {worst:e} rad"
    );
}

/// `reflection_point` with the light prepared in f32 on the GPU against the
/// kernel (light prepared on the host in f64), over the stress suite's lit
/// receivers: measured 1.8e-6 rad on lavapipe (light near the surface).
const MAX_F32_PREPARED_ANGLE: f64 = 5e-6;
