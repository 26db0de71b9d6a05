//! The kernel in an engine, in 20 lines: your device, your buffers, your
//! encoder. The sphere is not the unit sphere at the origin, so the world
//! receiver must be made sphere-local ([`Sphere::local`]) before it is packed;
//! the example checks its answer against `alhazen::solve()` and exits
//! non-zero when they disagree. It needs only the lean library
//! (`default-features = false`).
use alhazen::glam::{DVec3, Vec3};
use alhazen::gpu::{download_pod, output_buffer, pack_receivers, receivers_buffer};
use alhazen::{
    Backend, GpuContext, Kernel, KernelBindings, KernelParams, Light, Normals, Output, Precision,
    ReceiverKind, Setup, Sphere, Variant, WorldPoint,
};

fn main() -> anyhow::Result<()> {
    let gpu = GpuContext::new()?; // or the device your engine already has
    let sphere = Sphere::new(DVec3::new(10.0, 0.0, 0.0), 2.0)?;
    let setup = Setup::new(sphere, Light::Point(DVec3::new(10.0, 0.0, 6.0)))?;
    let receiver = WorldPoint(DVec3::new(14.0, 0.0, 4.0));
    let variant = Variant::new(ReceiverKind::Points, &[Output::Normal])?;
    let kernel = Kernel::new(&gpu.device, &variant)?;
    let receivers = pack_receivers(&[sphere.local(receiver)], Precision::F32);
    let input = receivers_buffer(&gpu.device, &receivers);
    let normals = output_buffer(&gpu.device, &variant, Output::Normal, 1);
    let bindings = KernelBindings::points(&input)
        .with_output(Output::Normal, normals.as_entire_buffer_binding());
    let params = KernelParams::points(&setup, 1.0, 1)?;
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    kernel.record(&gpu.device, &mut encoder, &params, &bindings)?;
    gpu.queue.submit([encoder.finish()]); // your submit: the kernel never submits
    let n: Vec<[f32; 4]> = download_pod(&gpu.device, &gpu.queue, &normals)?;
    let n = Vec3::from_slice(&n[0][..3]).as_dvec3();
    println!("reflection point normal N = {n:?}");

    // The check: the same receiver through the library's own solve (CPU f64).
    let solved = alhazen::solve(&setup, &[receiver.0], Backend::Cpu, None)?;
    let reference = match &solved.normals {
        Normals::F64(n) => DVec3::from_array(n[0]),
        Normals::F32(n) => Vec3::from_array(n[0]).as_dvec3(),
    };
    let angle = n.angle_between(reference);
    println!("solve() gives N = {reference:?}; angle between them {angle:.2e} rad");
    if angle.is_nan() || angle >= 1e-6 {
        anyhow::bail!("the kernel and solve() disagree by {angle:e} rad");
    }
    Ok(())
}
