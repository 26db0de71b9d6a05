//! GNSS reflectometry at Earth scale: the specular point of a GPS satellite's
//! signal on a spherical Earth and its delay (the reflected path minus the
//! direct one), from the f32 GPU kernel, the f64 end-to-end GPU kernel and
//! the CPU backend, each against the double-double ground truth
//! (`alhazen::math::truth`), in metres.
//!
//! Run: `cargo run --release --example gnss_r`. It exits non-zero if the
//! f64 GPU or the CPU result is more than 1 mm from the truth.

use alhazen::GpuSolver;
use alhazen::Precision;
use alhazen::gpu::pack_receivers;
use alhazen::gpu::{Job, OutputData};
use alhazen::math::optics::optics;
use alhazen::{
    KernelParams, Light, LightKind, Output, ReceiverKind, Setup, Sphere, Variant, WorldPoint,
    math::reference, math::truth,
};
use glam::DVec3;

/// Mean Earth radius, metres.
const EARTH_RADIUS: f64 = 6.371e6;
/// A GPS satellite's distance from the Earth's centre, metres.
const GPS_ORBIT: f64 = 2.66e7;

/// One backend's answer for one receiver, in world metres.
struct Answer {
    point: DVec3,
    path: f64,
}

fn run_gpu(
    gpu: &mut GpuSolver,
    precision: Precision,
    setup: &Setup,
    s: WorldPoint,
) -> anyhow::Result<Answer> {
    let local = [setup.sphere.local(s)];
    let packed = pack_receivers(&local, precision);
    let variant = Variant::new(ReceiverKind::Points, &[Output::Point, Output::PathLength])?
        .with_light(LightKind::of(&setup.local_light()?))
        .with_precision(precision);
    let job = Job::points(KernelParams::points(setup, 1.0, 0)?, &packed);
    let (data, _): (OutputData, _) = gpu.run_collect(&variant, &job)?;
    Ok(match precision {
        Precision::F32 => Answer {
            point: glam::Vec3::from_slice(&data.point[0][..3]).as_dvec3(),
            path: data.path_length[0] as f64,
        },
        Precision::F64 => Answer {
            point: DVec3::from_slice(&data.wide.point[0][..3]),
            path: data.wide.path_length[0],
        },
    })
}

fn main() -> anyhow::Result<()> {
    let earth = Sphere::new(DVec3::ZERO, EARTH_RADIUS)?;
    // The satellite 40° from the receivers' zenith.
    let elevation_angle = 40f64.to_radians();
    let sat = DVec3::new(elevation_angle.sin(), 0.0, elevation_angle.cos()) * GPS_ORBIT;
    let setup = Setup::new(earth, Light::Point(sat))?;
    let light = setup.local_light()?;
    let mut gpu = GpuSolver::open()?;
    let has_f64 = gpu.context.has_f64();
    println!(
        "GNSS-R on a spherical Earth (R = {EARTH_RADIUS:e} m), satellite at {GPS_ORBIT:e} m, 40° from zenith"
    );
    println!("GPU: {}", gpu.context.describe());
    println!();
    println!(
        "{:<12} {:<22} {:>16} {:>16} {:>16}",
        "receiver", "backend", "delay (m)", "delay − truth", "|P − P_truth|"
    );
    let mut worst_precise = 0.0f64;
    for height in [10.0, 3.0e3, 5.0e5] {
        // The receiver above a point at 37° N of the satellite's azimuth plane.
        let up = DVec3::new(0.1, 0.6, 0.8).normalize();
        let s = WorldPoint(up * (EARTH_RADIUS + height));
        let direct = (sat - s.0).length();
        let local = earth.local(s).get();
        let t = truth::solve(local, &light)?;
        let truth_point = earth.to_world(t.normal);
        let truth_delay = (sat - truth_point).length() + (truth_point - s.0).length() - direct;
        let cpu = {
            let r = reference::reflection_point(local, &light);
            let o = optics(local, &light, &r, &earth, 1.0);
            Answer {
                point: o.point,
                path: o.path_length,
            }
        };
        let mut rows = vec![(
            "gpu f32",
            Some(run_gpu(&mut gpu, Precision::F32, &setup, s)?),
        )];
        rows.push((
            "gpu f64 end to end",
            if has_f64 {
                Some(run_gpu(&mut gpu, Precision::F64, &setup, s)?)
            } else {
                None
            },
        ));
        rows.push(("cpu f64 (twin)", Some(cpu)));
        let label = format!("{height:e} m");
        println!(
            "{label:<12} {:<22} {:>16.6} {:>16} {:>16}",
            "truth (double-double)", truth_delay, "–", "–"
        );
        for (name, answer) in rows {
            let Some(a) = answer else {
                println!("{label:<12} {name:<22} {:>16}", "(no SHADER_F64)");
                continue;
            };
            let delay = a.path - direct;
            let (d_delay, d_point) = (delay - truth_delay, (a.point - truth_point).length());
            if name != "gpu f32" {
                worst_precise = worst_precise.max(d_delay.abs()).max(d_point);
            }
            println!("{label:<12} {name:<22} {delay:>16.6} {d_delay:>16.3e} {d_point:>16.3e}");
        }
    }
    if worst_precise.is_nan() || worst_precise > 1e-3 {
        anyhow::bail!("an f64 result is {worst_precise:e} m from the truth");
    }
    Ok(())
}
