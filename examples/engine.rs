//! A small renderer that owns its wgpu device and embeds alhazen twice:
//!
//! 1. [`alhazen::Kernel`] computes the light reflected by a mirrored ball onto
//!    the floor (a plane grid of receivers, irradiance output) into an
//!    `rgba16float` storage texture the renderer owns, bound once
//!    ([`alhazen::Kernel::bind`]) and dispatched into the renderer's own
//!    compute pass; the camera dispatch in the same pass samples that
//!    texture on the floor quad, with no copy and no readback;
//! 2. the renderer's own camera shader prepends [`alhazen::shader::REFLECTION_WGSL`]
//!    and calls `reflection_point` for the camera itself, which puts the point
//!    light's glint on the ball exactly where the law of reflection says;
//! 3. a [`alhazen::GpuSolver`] made on the same device
//!    ([`alhazen::GpuSolver::from_device`]) answers one query on the host:
//!    where the camera sees the glint, printed in world coordinates.
//!
//! Only the final image is read back, to write the PNG.
//!
//! Run: `cargo run --example engine --release -- --size 480 --out engine.png`

use std::path::PathBuf;

use anyhow::{Context, Result, anyhow};
use bytemuck::{Pod, Zeroable};
use glam::{DVec3, Vec3};
use wgpu::util::DeviceExt;

use alhazen::KernelBindings;
use alhazen::gpu::PlaneGrid;
use alhazen::{
    Backend, GpuSolver, Kernel, KernelParams, Light, MapTextures, Normals, Output, ReceiverKind,
    Setup, Sphere, Variant, WorldPoint,
};

/// Floor grid resolution for the reflected-light texture.
const FLOOR_RES: u32 = 384;
/// Half size of the floor square, world units.
const FLOOR_HALF: f32 = 8.0;

/// Keep in sync with `struct Camera` in `CAMERA_SHADER`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct CameraUniform {
    eye: [f32; 4],
    forward: [f32; 4],
    right: [f32; 4],
    up: [f32; 4],
    light: [f32; 4],
    sphere: [f32; 4],
    floor: [f32; 4],
    size: [u32; 4],
}
const _: () = assert!(std::mem::size_of::<CameraUniform>() == 128);

const CAMERA_SHADER: &str = r#"
// Keep in sync with `CameraUniform` in examples/engine.rs.
struct Camera {
    eye: vec4<f32>, forward: vec4<f32>, right: vec4<f32>, up: vec4<f32>,
    light: vec4<f32>,   // world position, w = intensity
    sphere: vec4<f32>,  // centre, radius
    floor: vec4<f32>,   // half size, resolution, reflected-light gain, 0
    size: vec4<u32>,    // width, height
}
@group(0) @binding(0) var<uniform> cam: Camera;
@group(0) @binding(1) var floor_light: texture_2d<f32>;
@group(0) @binding(2) var<storage, read_write> pixels: array<u32>;
@group(0) @binding(3) var floor_sampler: sampler;

fn sphere_hit(o: vec3<f32>, d: vec3<f32>) -> f32 {
    let oc = o - cam.sphere.xyz;
    let b = dot(oc, d);
    let c = dot(oc, oc) - cam.sphere.w * cam.sphere.w;
    let disc = b * b - c;
    if disc < 0.0 { return -1.0; }
    let t = -b - sqrt(disc);
    return select(-1.0, t, t > 1e-4);
}

fn floor_colour(p: vec3<f32>) -> vec3<f32> {
    let half = cam.floor.x;
    if abs(p.x) > half || abs(p.y) > half { return vec3<f32>(0.05); }
    let check = (i32(floor(p.x)) + i32(floor(p.y))) & 1;
    let albedo = select(vec3<f32>(0.55, 0.55, 0.6), vec3<f32>(0.35, 0.35, 0.4), check == 1);
    let to_light = cam.light.xyz - p;
    let dist = length(to_light);
    let l = to_light / dist;
    var direct = cam.light.w * max(l.z, 0.0) / (dist * dist);
    if sphere_hit(p, l) > 0.0 { direct = 0.0; }
    // Light reflected by the ball onto the floor: alhazen's texture (texel
    // (col, row) is grid cell (col, row), irradiance in r), filtered.
    let uv = (p.xy + vec2<f32>(half)) / (2.0 * half);
    let reflected = textureSampleLevel(floor_light, floor_sampler, uv, 0.0).r * cam.floor.z;
    return albedo * (0.04 + direct) + vec3<f32>(1.0, 0.85, 0.55) * reflected;
}

fn background(o: vec3<f32>, d: vec3<f32>) -> vec3<f32> {
    if d.z < 0.0 {
        return floor_colour(o + d * (-o.z / d.z));
    }
    return mix(vec3<f32>(0.6, 0.7, 0.85), vec3<f32>(0.15, 0.25, 0.5), d.z);
}

@compute @workgroup_size(8, 8)
fn render(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= cam.size.x || id.y >= cam.size.y { return; }
    let aspect = f32(cam.size.x) / f32(cam.size.y);
    let ndc = (vec2<f32>(id.xy) + 0.5) / vec2<f32>(cam.size.xy) * 2.0 - 1.0;
    let d = normalize(cam.forward.xyz + ndc.x * aspect * 0.5 * cam.right.xyz - ndc.y * 0.5 * cam.up.xyz);
    let o = cam.eye.xyz;
    var colour: vec3<f32>;
    let t = sphere_hit(o, d);
    if t > 0.0 {
        let p = o + t * d;
        let n = (p - cam.sphere.xyz) / cam.sphere.w;
        colour = 0.9 * background(p, reflect(d, n));
        // The glint: alhazen's reflection point for the camera as receiver.
        let s_local = (o - cam.sphere.xyz) / cam.sphere.w;
        let l_local = (cam.light.xyz - cam.sphere.xyz) / cam.sphere.w;
        let r = reflection_point(s_local, vec4<f32>(l_local, 1.0));
        if r.status == STATUS_LIT {
            let c = dot(n, r.normal);
            colour += vec3<f32>(6.0) * smoothstep(0.9975, 0.9992, c);
        }
    } else {
        colour = background(o, d);
    }
    let mapped = clamp(colour / (colour + vec3<f32>(1.0)) * 1.6, vec3<f32>(0.0), vec3<f32>(1.0));
    let rgb = vec3<u32>(pow(mapped, vec3<f32>(1.0 / 2.2)) * 255.0 + 0.5);
    pixels[id.y * cam.size.x + id.x] = rgb.x | (rgb.y << 8u) | (rgb.z << 16u) | (255u << 24u);
}
"#;

fn parse_args() -> Result<(u32, PathBuf)> {
    let mut size = 480;
    let mut out = PathBuf::from("engine.png");
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--size" => size = args.next().context("--size N")?.parse()?,
            "--out" => out = args.next().context("--out PATH")?.into(),
            other => return Err(anyhow!("unknown argument {other}")),
        }
    }
    Ok((size.max(8), out))
}

fn main() -> Result<()> {
    let (width, out) = parse_args()?;
    let height = width * 3 / 4;

    // The engine owns its device; alhazen only borrows it.
    let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle();
    descriptor.backends = alhazen::gpu::requested_backends()?;
    let instance = wgpu::Instance::new(descriptor);
    let adapter = pollster::block_on(instance.request_adapter(&Default::default()))
        .context("no GPU adapter (install lavapipe: apt-get install mesa-vulkan-drivers)")?;
    let (device, queue) = pollster::block_on(adapter.request_device(&Default::default()))?;

    let sphere = Sphere::new(DVec3::new(0.0, 0.0, 1.0), 1.0)?;
    let light_pos = DVec3::new(2.2, 1.2, 3.0);
    let setup = Setup::new(sphere, Light::Point(light_pos))?;
    let intensity = 20.0f32;

    // 1. Reflected light on the floor, with alhazen's kernel, into our texture.
    let variant = Variant::new(ReceiverKind::PlaneGrid, &[Output::Irradiance])?
        .with_textures(MapTextures::Rgba16Float);
    let kernel = Kernel::new(&device, &variant)?;
    let cell = 2.0 * FLOOR_HALF as f64 / FLOOR_RES as f64;
    let floor = PlaneGrid {
        corner: WorldPoint(DVec3::new(-FLOOR_HALF as f64, -FLOOR_HALF as f64, 0.0)),
        step_u: DVec3::X * cell,
        step_v: DVec3::Y * cell,
        width: FLOOR_RES,
    };
    let params = KernelParams::plane_grid(&setup, intensity, &floor, 0..FLOOR_RES)?;
    let floor_light = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("engine floor light"),
        size: wgpu::Extent3d {
            width: FLOOR_RES,
            height: FLOOR_RES,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba16Float,
        usage: wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::TEXTURE_BINDING,
        view_formats: &[],
    });
    let floor_view = floor_light.create_view(&Default::default());
    // Bound once: an engine keeps this and dispatches it every frame.
    let floor_group = kernel.bind(
        &device,
        &KernelBindings::default().with_texture(Output::Irradiance, &floor_view),
    )?;
    let floor_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("engine floor light"),
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        ..Default::default()
    });

    // 2. The camera view, in our own shader that calls alhazen's WGSL function.
    let source = format!("{}\n{CAMERA_SHADER}", alhazen::shader::REFLECTION_WGSL);
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("engine camera"),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("engine camera"),
        layout: None,
        module: &module,
        entry_point: Some("render"),
        compilation_options: Default::default(),
        cache: None,
    });
    let eye = Vec3::new(-1.0, -6.0, 4.0);
    let target = Vec3::new(0.0, 0.0, 0.9);
    let forward = (target - eye).normalize();
    let right = forward.cross(Vec3::Z).normalize();
    let up = right.cross(forward);
    let c = sphere.centre.as_vec3();
    let camera = CameraUniform {
        eye: eye.extend(0.0).to_array(),
        forward: forward.extend(0.0).to_array(),
        right: right.extend(0.0).to_array(),
        up: up.extend(0.0).to_array(),
        light: light_pos.as_vec3().extend(intensity).to_array(),
        sphere: [c.x, c.y, c.z, sphere.radius as f32],
        floor: [FLOOR_HALF, FLOOR_RES as f32, 1.0, 0.0],
        size: [width, height, 0, 0],
    };
    // 3. The convenience solver on our device, for one host-side query: the
    // glint's world point, C + R·N for the camera as the receiver.
    let mut solver = GpuSolver::from_device(device.clone(), queue.clone());
    let solved = alhazen::solve(&setup, &[eye.as_dvec3()], Backend::Gpu, Some(&mut solver))?;
    match (&solved.normals, solved.status[0]) {
        (Normals::F32(n), 0) => {
            let glint = sphere.centre + sphere.radius * Vec3::from(n[0]).as_dvec3();
            println!("the camera sees the glint at {glint:.4}");
        }
        (_, status) => println!("the camera sees no glint (status {status})"),
    }
    let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("engine camera uniform"),
        contents: bytemuck::bytes_of(&camera),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let image_size = (width * height * 4) as u64;
    let pixels = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("engine pixels"),
        size: image_size,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let readback = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("engine readback"),
        size: image_size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("engine camera"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: uniform.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::TextureView(&floor_view),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: pixels.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 3,
                resource: wgpu::BindingResource::Sampler(&floor_sampler),
            },
        ],
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    {
        // One pass of ours: alhazen's dispatch writes the texture, ours
        // samples it (wgpu orders the two dispatches).
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("engine frame"),
            timestamp_writes: None,
        });
        floor_group.dispatch(&queue, &mut pass, &params)?;
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.dispatch_workgroups(width.div_ceil(8), height.div_ceil(8), 1);
    }
    encoder.copy_buffer_to_buffer(&pixels, 0, &readback, 0, image_size);
    // The engine's one submit, for both the kernel and its own pass.
    queue.submit([encoder.finish()]);

    let (tx, rx) = std::sync::mpsc::channel();
    readback.slice(..).map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    device.poll(wgpu::PollType::wait_indefinitely())?;
    rx.recv()??;
    let bytes = readback.slice(..).get_mapped_range()?.to_vec();
    let img = image::RgbaImage::from_raw(width, height, bytes).context("image size")?;
    img.save(&out)
        .with_context(|| format!("writing {}", out.display()))?;
    println!("wrote {} ({width}x{height})", out.display());
    Ok(())
}
