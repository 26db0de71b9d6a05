//! Bring your own device: `GpuSolver::from_device` and
//! `GpuContext::from_device` on a device the caller made, the readback
//! helpers on `(&Device, &Queue)`, and `Kernel::new_async`.

mod common;

use alhazen::gpu::{download, download_pod};
use alhazen::{Backend, GpuContext, GpuSolver, Kernel, Light, Output, ReceiverKind, Setup, Sphere};
use alhazen::{Normals, Variant};
use glam::DVec3;
use wgpu::util::DeviceExt;

fn receivers() -> Vec<DVec3> {
    let mut rng = common::Rng(22);
    (0..500).map(|_| rng.in_cube(6.0)).collect()
}

#[test]
fn a_solver_on_the_callers_device_gives_the_shared_solvers_bits() {
    let Some(mut shared) =
        common::gpu("a_solver_on_the_callers_device_gives_the_shared_solvers_bits")
    else {
        return;
    };
    // The "engine's" device and queue: handles, passed as clones.
    let (device, queue) = (shared.context.device.clone(), shared.context.queue.clone());
    let mut own = GpuSolver::from_device(device, queue);
    assert!(own.context.adapter.is_none());
    assert_eq!(own.context.info.name, shared.context.info.name);
    assert_eq!(own.context.info.backend, shared.context.info.backend);
    assert_eq!(
        own.context.has_timestamps(),
        shared.context.has_timestamps()
    );
    let sphere = Sphere::new(DVec3::new(0.5, -0.25, 0.0), 1.5).unwrap();
    let setup = Setup::new(sphere, Light::Point(DVec3::new(2.0, 3.0, -1.0))).unwrap();
    let points = receivers();
    let a = alhazen::solve(&setup, &points, Backend::Gpu, Some(&mut own)).unwrap();
    let b = alhazen::solve(&setup, &points, Backend::Gpu, Some(&mut shared)).unwrap();
    let cpu = alhazen::solve(&setup, &points, Backend::Cpu, None).unwrap();
    assert_eq!(a.status, b.status);
    let bits = |n: &Normals| match n {
        Normals::F32(v) => v
            .iter()
            .flatten()
            .map(|x| x.to_bits() as u64)
            .collect::<Vec<_>>(),
        Normals::F64(v) => v.iter().flatten().map(|x| x.to_bits()).collect(),
    };
    assert_eq!(bits(&a.normals), bits(&b.normals));
    let lit = a.status.iter().filter(|&&s| s == 0).count();
    let differ = a
        .status
        .iter()
        .zip(&cpu.status)
        .filter(|(x, y)| x != y)
        .count();
    assert!(
        lit > 50 && differ == 0,
        "{lit} lit, {differ} statuses differ from the CPU's"
    );
}

#[test]
fn the_async_kernel_and_the_readback_helpers_work_on_device_and_queue() {
    let Some(gpu) =
        common::gpu("the_async_kernel_and_the_readback_helpers_work_on_device_and_queue")
    else {
        return;
    };
    let context = GpuContext::from_device(gpu.context.device.clone(), gpu.context.queue.clone());
    let (device, queue) = (&context.device, &context.queue);
    let variant = Variant::new(ReceiverKind::Points, &[Output::Normal, Output::Mask]).unwrap();
    let blocking = Kernel::new(device, &variant).unwrap();
    let awaited = pollster::block_on(Kernel::new_async(device, &variant)).unwrap();
    for output in [Output::Normal, Output::Mask, Output::Point] {
        assert_eq!(awaited.binding(output), blocking.binding(output));
    }
    // A buffer's contents come back as bytes and as elements.
    let mask = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("test mask"),
        contents: bytemuck::cast_slice(&[7u32, 8, 9]),
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
    });
    // The whole buffer, 20 bytes (not a whole number of vec4).
    let twenty = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("test 20-byte buffer"),
        size: 20,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    assert_eq!(download(device, queue, &twenty).unwrap().len(), 20);
    // What wgpu cannot copy is an error, not a validation panic: a size
    // that is not a multiple of 4, and a buffer without COPY_SRC.
    let odd = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("test 6-byte buffer"),
        size: 6,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let e = download(device, queue, &odd).unwrap_err();
    assert!(e.to_string().contains("6 bytes"), "{e}");
    let no_copy = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("test buffer without COPY_SRC"),
        size: 16,
        usage: wgpu::BufferUsages::STORAGE,
        mapped_at_creation: false,
    });
    let e = download(device, queue, &no_copy).unwrap_err();
    assert!(e.to_string().contains("COPY_SRC"), "{e}");
    assert_eq!(
        download_pod::<u32>(device, queue, &mask).unwrap(),
        [7, 8, 9]
    );
    assert_eq!(download(device, queue, &mask).unwrap().len(), 12);
    // 12 bytes are not a whole number of vec4<f32>.
    let e = download_pod::<[f32; 4]>(device, queue, &mask).unwrap_err();
    assert!(e.to_string().contains("12 bytes"), "{e}");
}
