//! `Kernel::bind` and `KernelBindGroup::dispatch`: a persistent bind group,
//! validated once, dispatched into the caller's compute pass.

mod common;

use alhazen::gpu::PackedReceivers;
use alhazen::gpu::{self, PlaneGrid};
use alhazen::{
    Kernel, KernelBindGroup, KernelBindings, KernelParams, Light, Output, Precision, ReceiverKind,
    Setup, Sphere, Variant, WorldPoint,
};
use glam::DVec3;

/// Every byte of `buffer` (`COPY_SRC`), read back.
fn read(device: &wgpu::Device, queue: &wgpu::Queue, buffer: &wgpu::Buffer) -> Vec<u8> {
    alhazen::gpu::download(device, queue, buffer).unwrap()
}

/// Dispatches `group` with `params` alone in a pass of a new encoder and
/// submits it.
fn dispatch(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    group: &KernelBindGroup,
    params: &KernelParams,
) -> alhazen::Result<()> {
    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let mut pass = encoder.begin_compute_pass(&Default::default());
        group.dispatch(queue, &mut pass, params)?;
    }
    queue.submit([encoder.finish()]);
    Ok(())
}

fn storage(device: &wgpu::Device, size: u64) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("test storage"),
        size,
        usage: wgpu::BufferUsages::STORAGE
            | wgpu::BufferUsages::COPY_SRC
            | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// Receivers, normals and masks bound at aligned non-zero offsets of larger
/// buffers give the same bytes as the same buffers bound whole.
#[test]
fn bindings_at_aligned_offsets_give_the_results_at_offset_zero() {
    let Some(gpu) = common::gpu("bindings_at_aligned_offsets_give_the_results_at_offset_zero")
    else {
        return;
    };
    let (device, queue) = (&gpu.context.device, &gpu.context.queue);
    let variant = Variant::new(ReceiverKind::Points, &[Output::Normal, Output::Mask]).unwrap();
    let kernel = Kernel::new(device, &variant).unwrap();
    let mut rng = common::Rng(22);
    let count = 1000u32;
    let receivers: Vec<[f32; 4]> = (0..count)
        .map(|_| {
            let p = rng.in_cube(5.0).as_vec3();
            [p.x, p.y, p.z, 0.0]
        })
        .collect();
    let setup = Setup::new(Sphere::UNIT, Light::Point(DVec3::new(1.0, 2.0, 3.0))).unwrap();
    let params = KernelParams::points(&setup, 1.0, count).unwrap();

    let input = gpu::receivers_buffer(device, &PackedReceivers::F32(receivers.clone()));
    let normal = gpu::output_buffer(device, &variant, Output::Normal, count);
    let mask = gpu::output_buffer(device, &variant, Output::Mask, count);
    let whole = KernelBindings::points(&input)
        .with_output(Output::Normal, normal.as_entire_buffer_binding())
        .with_output(Output::Mask, mask.as_entire_buffer_binding());
    dispatch(
        device,
        queue,
        &kernel.bind(device, &whole).unwrap(),
        &params,
    )
    .unwrap();

    let align = u64::from(device.limits().min_storage_buffer_offset_alignment);
    let (in_bytes, n_bytes, m_bytes) = (16 * count as u64, 16 * count as u64, 4 * count as u64);
    // Offsets of 1, 3 and 2 alignments, with room after each range.
    let (in_at, n_at, m_at) = (align, 3 * align, 2 * align);
    let big_input = storage(device, in_at + in_bytes + align);
    queue.write_buffer(&big_input, in_at, bytemuck::cast_slice(&receivers));
    let big_normal = storage(device, n_at + n_bytes + align);
    let big_mask = storage(device, m_at + m_bytes + align);
    fn at(buffer: &wgpu::Buffer, offset: u64, size: u64) -> wgpu::BufferBinding<'_> {
        wgpu::BufferBinding {
            buffer,
            offset,
            size: wgpu::BufferSize::new(size),
        }
    }
    let shifted = KernelBindings {
        receivers: Some(at(&big_input, in_at, in_bytes)),
        ..Default::default()
    }
    .with_output(Output::Normal, at(&big_normal, n_at, n_bytes))
    .with_output(Output::Mask, at(&big_mask, m_at, m_bytes));
    let group = kernel.bind(device, &shifted).unwrap();
    assert_eq!(group.capacity(), count as u64);
    dispatch(device, queue, &group, &params).unwrap();

    let expected_normal = read(device, queue, &normal);
    let expected_mask = read(device, queue, &mask);
    let masks: &[u32] = bytemuck::cast_slice(&expected_mask);
    assert!(
        masks.contains(&0) && masks.contains(&1),
        "lit and shadowed receivers"
    );
    let got_normal = read(device, queue, &big_normal);
    let got_mask = read(device, queue, &big_mask);
    let range = |at: u64, len: u64| at as usize..(at + len) as usize;
    assert_eq!(got_normal[range(n_at, n_bytes)], expected_normal[..]);
    assert_eq!(got_mask[range(m_at, m_bytes)], expected_mask[..]);
    // Nothing was written outside the bound ranges.
    assert!(got_mask[..m_at as usize].iter().all(|&b| b == 0));
    assert!(
        got_normal[(n_at + n_bytes) as usize..]
            .iter()
            .all(|&b| b == 0)
    );
}

/// Misuse returns an error with a message, not a device error sent to the
/// uncaptured-error handler (which panics).
#[test]
fn misaligned_small_and_unusable_bindings_are_errors() {
    let Some(gpu) = common::gpu("misaligned_small_and_unusable_bindings_are_errors") else {
        return;
    };
    let device = &gpu.context.device;
    let queue = &gpu.context.queue;
    let variant = Variant::new(ReceiverKind::PlaneGrid, &[Output::Normal]).unwrap();
    let kernel = Kernel::new(device, &variant).unwrap();
    let align = u64::from(device.limits().min_storage_buffer_offset_alignment);
    let buffer = storage(device, (4 * align).max(1024));
    let bind = |offset: u64, size: Option<u64>, buffer: &wgpu::Buffer| {
        let binding = wgpu::BufferBinding {
            buffer,
            offset,
            size: size.and_then(wgpu::BufferSize::new),
        };
        let bindings = KernelBindings::default().with_output(Output::Normal, binding);
        kernel.bind(device, &bindings).map(|_| ())
    };
    bind(align, Some(align), &buffer).unwrap();
    let e = bind(16, Some(align), &buffer).unwrap_err().to_string();
    assert!(
        e.contains("`out_normal` binding is at offset 16")
            && e.contains("min_storage_buffer_offset_alignment"),
        "{e}"
    );
    let e = bind(0, Some(8), &buffer).unwrap_err().to_string();
    assert!(
        e.contains("holds 8 bytes, less than one 16-byte element"),
        "{e}"
    );
    let e = bind(align, Some(buffer.size()), &buffer)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(&format!("of a {}-byte buffer", buffer.size())),
        "{e}"
    );
    // A buffer without STORAGE usage: wgpu's own validation, in a scope.
    let not_storage = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("test not storage"),
        size: 256,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let e = bind(0, None, &not_storage).unwrap_err().to_string();
    assert!(
        e.contains("alhazen") && e.to_lowercase().contains("usage"),
        "{e}"
    );

    // Bound for 16 receivers: a dispatch of 17 is refused, 16 is not.
    let group = kernel
        .bind(
            device,
            &KernelBindings::default().with_output(
                Output::Normal,
                wgpu::BufferBinding {
                    buffer: &buffer,
                    offset: 0,
                    size: wgpu::BufferSize::new(16 * 16),
                },
            ),
        )
        .unwrap();
    assert_eq!(group.capacity(), 16);
    let sphere = Sphere::UNIT;
    let light = Setup::new(sphere, Light::Point(DVec3::new(0.0, 0.0, 3.0))).unwrap();
    let grid = |width: u32| PlaneGrid {
        corner: WorldPoint(DVec3::new(-2.0, -2.0, -1.5)),
        step_u: DVec3::X * 0.25,
        step_v: DVec3::Y * 0.25,
        width,
    };
    let params = |width: u32, rows: u32| {
        KernelParams::plane_grid(&light, 1.0, &grid(width), 0..rows).unwrap()
    };
    dispatch(device, queue, &group, &params(4, 4)).unwrap();
    let e = dispatch(device, queue, &group, &params(17, 1))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`out_normal` binding holds 256 bytes; 17 receivers need 272"),
        "{e}"
    );
    // A directional light on a point-light pipeline.
    let sun = Setup::new(sphere, Light::Directional(DVec3::Z)).unwrap();
    let directional = KernelParams::plane_grid(&sun, 1.0, &grid(4), 0..4).unwrap();
    assert!(dispatch(device, queue, &group, &directional).is_err());
    device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
}

/// Buffers and bind groups alive on the device (wgpu's `counters` feature).
fn live(device: &wgpu::Device) -> (isize, isize) {
    let hal = device.get_internal_counters().hal;
    (hal.buffers.read(), hal.bind_groups.read())
}

/// What recording one frame creates on the device: the counters after the
/// frame's commands are finished (before the submit, which may free what
/// earlier frames used) less those before.
fn created_by(device: &wgpu::Device, frame: impl FnOnce()) -> (isize, isize) {
    let before = live(device);
    frame();
    let after = live(device);
    (after.0 - before.0, after.1 - before.1)
}

/// 100 frames with a moving light, each dispatched into the caller's
/// compute pass beside the caller's own dispatch, create no buffer and no
/// bind group beyond what the queue's parameter write itself stages, the
/// same as a hand-written dispatch of the same pipeline with a bind group
/// made once; `Kernel::record`, which makes its own per call, is seen
/// creating them, so the count can fail.
#[test]
fn a_hundred_frames_in_the_callers_pass_create_nothing() {
    let Some(gpu) = common::gpu("a_hundred_frames_in_the_callers_pass_create_nothing") else {
        return;
    };
    let (device, queue) = (&gpu.context.device, &gpu.context.queue);
    let variant = Variant::new(ReceiverKind::PlaneGrid, &[Output::Irradiance]).unwrap();
    let kernel = Kernel::new(device, &variant).unwrap();
    let width = 64u32;
    let floor = PlaneGrid {
        corner: WorldPoint(DVec3::new(-4.0, -4.0, 0.0)),
        step_u: DVec3::X * 8.0 / width as f64,
        step_v: DVec3::Y * 8.0 / width as f64,
        width,
    };
    let sphere = Sphere::new(DVec3::new(0.0, 0.0, 1.0), 1.0).unwrap();
    let params_at = |frame: u32| {
        let angle = frame as f64 * 0.05;
        let light = DVec3::new(2.5 * angle.cos(), 2.5 * angle.sin(), 3.0);
        let setup = Setup::new(sphere, Light::Point(light)).unwrap();
        KernelParams::plane_grid(&setup, 10.0, &floor, 0..width).unwrap()
    };
    let cells = width * width;
    let irradiance = gpu::output_buffer(device, &variant, Output::Irradiance, cells);
    let bindings = KernelBindings::default()
        .with_output(Output::Irradiance, irradiance.as_entire_buffer_binding());
    // The caller's own work in the same pass: a copy of the kernel's
    // pipeline on a buffer of its own.
    let own = gpu::output_buffer(device, &variant, Output::Irradiance, cells);
    let own_group = kernel
        .bind(
            device,
            &KernelBindings::default()
                .with_output(Output::Irradiance, own.as_entire_buffer_binding()),
        )
        .unwrap();
    let group = kernel.bind(device, &bindings).unwrap();
    let wait = || device.poll(wgpu::PollType::wait_indefinitely()).unwrap();

    let mut first_frame = Vec::new();
    let mut created = Vec::new();
    for frame in 0..100 {
        let params = params_at(frame);
        let mut encoder = device.create_command_encoder(&Default::default());
        created.push(created_by(device, || {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            own_group.dispatch(queue, &mut pass, &params_at(0)).unwrap();
            group.dispatch(queue, &mut pass, &params).unwrap();
        }));
        queue.submit([encoder.finish()]);
        wait();
        if frame == 0 {
            first_frame = read(device, queue, &irradiance);
        }
    }
    let last_frame = read(device, queue, &irradiance);

    // The same frame written by hand: one uniform and one bind group made
    // once, parameters written through the queue.
    let params_size = kernel.bindings()[0].size;
    let uniform = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("test hand-written uniform"),
        size: params_size,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let hand_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("test hand-written"),
        layout: kernel.layout(),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: uniform.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: kernel.binding(Output::Irradiance).unwrap(),
                resource: own.as_entire_binding(),
            },
        ],
    });
    let params = params_at(99);
    let mut encoder = device.create_command_encoder(&Default::default());
    let by_hand = created_by(device, || {
        params.write_to(queue, &uniform, Precision::F32);
        let mut pass = encoder.begin_compute_pass(&Default::default());
        let (x, y) = gpu::grid_workgroups(&params).unwrap();
        pass.set_pipeline(kernel.pipeline());
        pass.set_bind_group(0, &hand_group, &[]);
        pass.dispatch_workgroups(x, y, 1);
    });
    queue.submit([encoder.finish()]);
    wait();
    // What `record` creates per call: its uniform and its bind group.
    let mut encoder = device.create_command_encoder(&Default::default());
    let by_record = created_by(device, || {
        kernel
            .record(device, &mut encoder, &params, &bindings)
            .unwrap();
    });
    queue.submit([encoder.finish()]);
    wait();
    let record_frame = read(device, queue, &irradiance);

    eprintln!(
        "created (buffers, bind groups): a frame {:?}, by hand {by_hand:?}, record {by_record:?}",
        created[1]
    );
    assert!(
        by_record.0 >= 1 && by_record.1 == 1,
        "record creates its uniform and bind group: {by_record:?}"
    );
    // Two dispatches per frame here, each with its parameter write.
    let staged = (2 * by_hand.0, 0);
    assert_eq!(by_hand.1, 0, "the hand-written frame creates no bind group");
    for (frame, c) in created.iter().enumerate().skip(1) {
        assert_eq!(*c, staged, "frame {frame} created (buffers, bind groups)");
    }
    // The light moved, and the last frame read the last parameters.
    assert_ne!(first_frame, last_frame);
    assert_eq!(last_frame, record_frame);
}
