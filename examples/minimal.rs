//! The kernel in an engine, in 20 lines: your device, your buffers, your encoder.
use alhazen::gpu::{download, kernel, kernel::KernelBindings};
use alhazen::{
    GpuContext, Kernel, KernelParams, Light, Output, ReceiverKind, Setup, Sphere, Variant,
};
use glam::DVec3;

fn main() -> anyhow::Result<()> {
    let gpu = GpuContext::new()?; // or the device your engine already has
    let setup = Setup::new(Sphere::UNIT, Light::Point(DVec3::new(0.0, 0.0, 3.0)))?;
    let kernel = Kernel::new(
        &gpu.device,
        &Variant::new(ReceiverKind::Points, &[Output::Normal])?,
    )?;
    let receivers = kernel::pack_receivers(&[DVec3::new(2.0, 0.0, 2.0)]);
    let input = kernel::receivers_buffer(&gpu.device, &receivers);
    let normals = kernel::output_buffer(&gpu.device, Output::Normal, 1);
    let bindings = KernelBindings::points(&input)
        .with_output(Output::Normal, normals.as_entire_buffer_binding());
    let params = KernelParams::points(&setup.local_light()?, &setup.sphere, 1.0, 1);
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    kernel.record(&gpu.device, &mut encoder, &params, &bindings)?;
    gpu.queue.submit([encoder.finish()]); // your submit: the kernel never submits
    let n: Vec<[f32; 4]> = bytemuck::pod_collect_to_vec(&download(&gpu, &normals)?);
    println!("reflection point normal N = {:?}", &n[0][..3]);
    Ok(())
}
