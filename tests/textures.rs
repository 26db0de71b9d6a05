//! Texture outputs against the buffer variant, and packed normals against
//! unpacked ones.

mod common;

use alhazen::gpu::{self, PackedReceivers, PlaneGrid, pack_normal, unpack_normal};
use alhazen::math::compare::angle_between;
use alhazen::{
    Kernel, KernelBindings, KernelParams, Light, MapTextures, Output, ReceiverKind, Setup, Sphere,
    Variant, WorldPoint,
};
use glam::{DVec3, Vec3};

/// The largest angle between a packed normal, decoded, and the unpacked
/// kernel's normal, in radians: measured 6.24e-5 on lavapipe over the
/// 34 148 lit receivers below, and 6.43e-5 for the CPU round trip of
/// 200 000 random directions; the bound has a 25 % margin.
const PACKED_NORMAL_BOUND: f64 = 8e-5;

const WIDTH: u32 = 70;
const HEIGHT: u32 = 37;
const MAPS: [Output; 3] = [Output::Normal, Output::Mask, Output::Irradiance];

fn readback(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    encode: impl FnOnce(&mut wgpu::CommandEncoder, &wgpu::Buffer),
    size: u64,
) -> Vec<u8> {
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("test readback"),
        size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    encode(&mut encoder, &staging);
    queue.submit([encoder.finish()]);
    staging
        .slice(..)
        .map_async(wgpu::MapMode::Read, |r| r.unwrap());
    device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    let view = staging.slice(..).get_mapped_range().unwrap();
    view.to_vec()
}

fn read_buffer(device: &wgpu::Device, queue: &wgpu::Queue, buffer: &wgpu::Buffer) -> Vec<u8> {
    gpu::download(device, queue, buffer).unwrap()
}

/// The texels of a `WIDTH` × `HEIGHT` texture, rows packed.
fn read_texture(device: &wgpu::Device, queue: &wgpu::Queue, texture: &wgpu::Texture) -> Vec<u8> {
    let texel = texture.format().block_copy_size(None).unwrap() as u64;
    let row = texel * u64::from(WIDTH);
    let padded = row.next_multiple_of(u64::from(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT));
    let bytes = readback(
        device,
        queue,
        |e, s| {
            e.copy_texture_to_buffer(
                texture.as_image_copy(),
                wgpu::TexelCopyBufferInfo {
                    buffer: s,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(padded as u32),
                        rows_per_image: None,
                    },
                },
                texture.size(),
            )
        },
        padded * u64::from(HEIGHT),
    );
    bytes
        .chunks(padded as usize)
        .flat_map(|r| r[..row as usize].to_vec())
        .collect()
}

fn setup() -> (Setup, PlaneGrid) {
    let sphere = Sphere::new(DVec3::new(0.0, 0.0, 1.0), 1.0).unwrap();
    let setup = Setup::new(sphere, Light::Point(DVec3::new(1.5, 0.8, 3.0))).unwrap();
    let floor = PlaneGrid {
        corner: WorldPoint(DVec3::new(-4.0, -3.0, 0.0)),
        step_u: DVec3::X * 8.0 / f64::from(WIDTH),
        step_v: DVec3::Y * 6.0 / f64::from(HEIGHT),
        width: WIDTH,
    };
    (setup, floor)
}

/// An f16's value.
fn f16_to_f32(h: u16) -> f32 {
    let sign = if h & 0x8000 != 0 { -1.0 } else { 1.0 };
    let exp = i32::from((h >> 10) & 0x1f);
    let frac = f32::from(h & 0x3ff);
    sign * match exp {
        0 => frac * 2f32.powi(-24),
        31 if frac == 0.0 => f32::INFINITY,
        31 => f32::NAN,
        _ => (1.0 + frac / 1024.0) * 2f32.powi(exp - 15),
    }
}

/// One f16 ulp at `v` (f16 has 10 fraction bits; subnormals step 2^-24).
fn f16_ulp(v: f32) -> f32 {
    let e = v.abs().log2().floor().max(-14.0);
    2f32.powf(e - 10.0)
}

/// The buffer variant's maps (normal vec4, mask u32, irradiance f32) over
/// the whole grid, from `record`.
fn buffer_maps(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    setup: &Setup,
    floor: &PlaneGrid,
) -> [Vec<u8>; 3] {
    let variant = Variant::new(ReceiverKind::PlaneGrid, &MAPS).unwrap();
    let kernel = Kernel::new(device, &variant).unwrap();
    let buffers = MAPS.map(|o| gpu::output_buffer(device, &variant, o, WIDTH * HEIGHT));
    let mut bindings = KernelBindings::default();
    for (o, b) in MAPS.iter().zip(&buffers) {
        bindings = bindings.with_output(*o, b.as_entire_buffer_binding());
    }
    let params = KernelParams::plane_grid(setup, 10.0, floor, 0..HEIGHT).unwrap();
    let mut encoder = device.create_command_encoder(&Default::default());
    kernel
        .record(device, &mut encoder, &params, &bindings)
        .unwrap();
    queue.submit([encoder.finish()]);
    buffers.map(|b| read_buffer(device, queue, &b))
}

/// The texture variant's maps, dispatched in two bands of rows through a
/// persistent bind group, read back.
fn texture_maps(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    setup: &Setup,
    floor: &PlaneGrid,
    format: MapTextures,
) -> [Vec<u8>; 3] {
    let variant = Variant::new(ReceiverKind::PlaneGrid, &MAPS)
        .unwrap()
        .with_textures(format);
    let kernel = Kernel::new(device, &variant).unwrap();
    let float = match format {
        MapTextures::Rgba16Float => wgpu::TextureFormat::Rgba16Float,
        MapTextures::Rgba32Float => wgpu::TextureFormat::Rgba32Float,
    };
    let textures = MAPS.map(|o| {
        device.create_texture(&wgpu::TextureDescriptor {
            label: Some("test map"),
            size: wgpu::Extent3d {
                width: WIDTH,
                height: HEIGHT,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: if o == Output::Mask {
                wgpu::TextureFormat::R32Uint
            } else {
                float
            },
            usage: wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        })
    });
    let views = textures
        .each_ref()
        .map(|t| t.create_view(&Default::default()));
    let mut bindings = KernelBindings::default();
    for (o, v) in MAPS.iter().zip(&views) {
        bindings = bindings.with_texture(*o, v);
    }
    let group = kernel.bind(device, &bindings).unwrap();
    for rows in [0..20, 20..HEIGHT] {
        let params = KernelParams::plane_grid(setup, 10.0, floor, rows).unwrap();
        let mut encoder = device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            group.dispatch(queue, &mut pass, &params).unwrap();
        }
        queue.submit([encoder.finish()]);
    }
    // A band past the textures' last row is refused.
    let params = KernelParams::plane_grid(setup, 10.0, floor, 30..HEIGHT + 1).unwrap();
    let mut encoder = device.create_command_encoder(&Default::default());
    let mut pass = encoder.begin_compute_pass(&Default::default());
    let e = group
        .dispatch(queue, &mut pass, &params)
        .unwrap_err()
        .to_string();
    assert!(e.contains("texture is 70 × 37"), "{e}");
    drop(pass);
    textures.map(|t| read_texture(device, queue, &t))
}

#[test]
fn texture_maps_equal_the_buffer_maps() {
    let Some(gpu) = common::gpu("texture_maps_equal_the_buffer_maps") else {
        return;
    };
    let (device, queue) = (&gpu.context.device, &gpu.context.queue);
    let (setup, floor) = setup();
    let [normal, mask, irradiance] = buffer_maps(device, queue, &setup, &floor);
    let normal: &[[f32; 4]] = bytemuck::cast_slice(&normal);
    let irradiance: &[f32] = bytemuck::cast_slice(&irradiance);
    let lit = bytemuck::cast_slice::<u8, u32>(&mask)
        .iter()
        .filter(|&&m| m == 0)
        .count();
    assert!(lit > 50, "the test needs lit cells, got {lit}");
    assert!(irradiance.iter().any(|&e| e > 0.0));

    // rgba32float and r32uint: bit for bit.
    let [t_normal, t_mask, t_irradiance] =
        texture_maps(device, queue, &setup, &floor, MapTextures::Rgba32Float);
    assert_eq!(t_mask, mask);
    assert_eq!(t_normal, bytemuck::cast_slice::<[f32; 4], u8>(normal));
    let texels: &[[f32; 4]] = bytemuck::cast_slice(&t_irradiance);
    for (t, &e) in texels.iter().zip(irradiance) {
        assert_eq!(t[0].to_bits(), e.to_bits());
        assert_eq!(t[1..], [0.0, 0.0, 1.0]);
    }

    // rgba16float: within one f16 ulp of the f32 value (NaN where NaN).
    let [h_normal, h_mask, h_irradiance] =
        texture_maps(device, queue, &setup, &floor, MapTextures::Rgba16Float);
    assert_eq!(h_mask, mask);
    let halves = |bytes: &[u8]| -> Vec<f32> {
        bytemuck::cast_slice::<u8, u16>(bytes)
            .iter()
            .map(|&h| f16_to_f32(h))
            .collect()
    };
    let (h_normal, h_irradiance) = (halves(&h_normal), halves(&h_irradiance));
    let mut worst: f32 = 0.0;
    let mut check = |h: f32, f: f32| {
        if f.is_nan() {
            assert!(h.is_nan(), "f16 {h} for NaN");
        } else {
            let ulps = (h - f).abs() / f16_ulp(f);
            assert!(ulps <= 1.0, "f16 {h} for {f}: {ulps} ulp");
            worst = worst.max(ulps);
        }
    };
    for (i, n) in normal.iter().enumerate() {
        for c in 0..4 {
            check(h_normal[4 * i + c], n[c]);
        }
        check(h_irradiance[4 * i], irradiance[i]);
        assert_eq!(h_irradiance[4 * i + 1..4 * i + 4], [0.0, 0.0, 1.0]);
    }
    eprintln!("rgba16float: at most {worst} f16 ulp from the f32 maps");
}

#[test]
fn packed_normals_are_within_their_bound_of_the_unpacked_kernel() {
    // The CPU round trip over many directions.
    let mut rng = common::Rng(6);
    let mut cpu_worst: f64 = 0.0;
    for _ in 0..200_000 {
        let d = rng.direction().as_vec3();
        let back = Vec3::from(unpack_normal(pack_normal(d.to_array())));
        cpu_worst = cpu_worst.max(angle_between(d.as_dvec3(), back.as_dvec3()));
    }
    assert!(
        cpu_worst <= PACKED_NORMAL_BOUND,
        "CPU round trip {cpu_worst:e} rad"
    );

    let Some(gpu) = common::gpu("packed_normals_are_within_their_bound_of_the_unpacked_kernel")
    else {
        return;
    };
    let (device, queue) = (&gpu.context.device, &gpu.context.queue);
    let setup = Setup::new(Sphere::UNIT, Light::Point(DVec3::new(0.5, -1.0, 2.5))).unwrap();
    let receivers: Vec<[f32; 4]> = (0..40_000)
        .map(|_| {
            let p = (rng.direction() * rng.range(1.01, 6.0)).as_vec3();
            [p.x, p.y, p.z, 0.0]
        })
        .collect();
    let count = receivers.len() as u32;
    let input = gpu::receivers_buffer(device, &PackedReceivers::F32(receivers));
    let run = |variant: &Variant| {
        let kernel = Kernel::new(device, variant).unwrap();
        let normal = gpu::output_buffer(device, variant, Output::Normal, count);
        let mask = gpu::output_buffer(device, variant, Output::Mask, count);
        let bindings = KernelBindings::points(&input)
            .with_output(Output::Normal, normal.as_entire_buffer_binding())
            .with_output(Output::Mask, mask.as_entire_buffer_binding());
        let params = KernelParams::points(&setup, 1.0, count).unwrap();
        let mut encoder = device.create_command_encoder(&Default::default());
        kernel
            .record(device, &mut encoder, &params, &bindings)
            .unwrap();
        queue.submit([encoder.finish()]);
        (
            read_buffer(device, queue, &normal),
            read_buffer(device, queue, &mask),
        )
    };
    let plain = Variant::new(ReceiverKind::Points, &[Output::Normal, Output::Mask]).unwrap();
    let (normal, mask) = run(&plain);
    let (packed, packed_mask) = run(&plain.clone().with_packed_normals());
    assert_eq!(mask, packed_mask);
    let normal: &[[f32; 4]] = bytemuck::cast_slice(&normal);
    let packed: &[u32] = bytemuck::cast_slice(&packed);
    let mask: &[u32] = bytemuck::cast_slice(&mask);
    let (mut lit, mut worst) = (0, 0f64);
    for i in 0..count as usize {
        if mask[i] == 0 {
            lit += 1;
            let n = Vec3::from_slice(&normal[i][..3]).as_dvec3();
            let p = Vec3::from(unpack_normal(packed[i])).as_dvec3();
            worst = worst.max(angle_between(n, p));
        } else {
            assert_eq!(packed[i], 0, "receiver {i} is not lit");
        }
    }
    assert!(lit > 10_000, "the test needs lit receivers, got {lit}");
    eprintln!(
        "packed normals: at most {worst:e} rad from the unpacked kernel over {lit} lit receivers; CPU round trip {cpu_worst:e}"
    );
    assert!(worst <= PACKED_NORMAL_BOUND, "{worst:e} rad");
}

/// The GPU solver reads packed normals back as they are (`packed_normal`),
/// and `normals()` decodes them, within the bound of the unpacked run's.
#[test]
fn the_gpu_solver_reads_packed_normals_back() {
    let Some(mut gpu) = common::gpu("the_gpu_solver_reads_packed_normals_back") else {
        return;
    };
    let setup = Setup::new(Sphere::UNIT, Light::Point(DVec3::new(0.0, 2.0, 2.0))).unwrap();
    let mut rng = common::Rng(8);
    let local: Vec<_> = (0..5000)
        .map(|_| alhazen::LocalPoint::from_local(rng.direction() * rng.range(1.1, 4.0)))
        .collect();
    let packed = gpu::pack_receivers(&local, alhazen::Precision::F32);
    let job = gpu::Job::points(KernelParams::points(&setup, 1.0, 0).unwrap(), &packed);
    let plain = Variant::new(ReceiverKind::Points, &[Output::Normal, Output::Mask]).unwrap();
    let (unpacked, _) = gpu.run_collect(&plain, &job).unwrap();
    let (data, _) = gpu
        .run_collect(&plain.clone().with_packed_normals(), &job)
        .unwrap();
    assert!(data.normal.is_empty());
    assert_eq!(data.packed_normal.len(), local.len());
    assert_eq!(data.mask, unpacked.mask);
    let mut lit = 0;
    for ((n, p), m) in unpacked
        .normals()
        .iter()
        .zip(data.normals())
        .zip(&data.mask)
    {
        if *m == 0 {
            lit += 1;
            assert!(angle_between(*n, p) <= PACKED_NORMAL_BOUND);
        }
        // NaN exactly where not lit, as the unpacked normals.
        assert_eq!(p.is_nan(), *m != 0, "{p} with status {m}");
    }
    assert!(lit > 1000, "{lit} lit");
    assert!(
        lit < local.len(),
        "no receiver is unlit: the NaN check is empty"
    );
}
