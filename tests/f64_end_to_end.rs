//! The f64 end-to-end GPU kernel ([`Precision::F64`]): f64 receivers in
//! (points, and plane grids generated in f64), the light prepared in f64,
//! f64 outputs, against the CPU f64 twin with its optics, on random scenes
//! and at Earth scale, where an f32 receiver is off by decimetres.

mod common;

use alhazen::Precision;
use alhazen::grid::{Band, Grid};
use alhazen::solve::{BandLight, BandResults, BandSolver, CpuBands, GpuBands, Wanted};
use alhazen::{ErrorCategory, Light, Output, ReceiverKind, Setup, Solver, Sphere, Status, Variant};
use common::{Rng, gpu};
use glam::DVec3;

const ALL: Wanted = Wanted {
    normal: true,
    point: true,
    path_length: true,
    incidence: true,
    irradiance: true,
};

/// Largest normal angle, and relative differences of the world outputs,
/// over receivers lit in both; and the number of status mismatches.
fn compare(gpu: &BandResults, cpu: &BandResults) -> (f64, f64, usize, usize) {
    let (mut angle, mut rel, mut mismatches, mut lit) = (0.0f64, 0.0f64, 0, 0);
    let r = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-300);
    for i in 0..cpu.status.len() {
        if gpu.status[i] != cpu.status[i] {
            mismatches += 1;
            continue;
        }
        if cpu.status[i] != Status::Lit {
            assert!(gpu.normal[i].is_nan() && gpu.irradiance[i] == 0.0);
            continue;
        }
        lit += 1;
        angle = angle.max(angle_between(gpu.normal[i], cpu.normal[i]));
        let dp = (gpu.point[i] - cpu.point[i]).length() / cpu.point[i].length().max(1.0);
        rel = rel
            .max(dp)
            .max(r(gpu.path_length[i], cpu.path_length[i]))
            .max((gpu.cos_incidence[i] - cpu.cos_incidence[i]).abs())
            .max(r(gpu.irradiance[i], cpu.irradiance[i]));
        assert!(
            (gpu.normal[i].length() - 1.0).abs() <= 4.0 * f64::EPSILON,
            "|N| − 1 = {:e}",
            gpu.normal[i].length() - 1.0
        );
    }
    (angle, rel, mismatches, lit)
}

/// The angle between two vectors, accurate for small angles (glam's
/// `angle_between` takes an arccosine, which bottoms out at 2e-8).
fn angle_between(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b))
}

#[test]
fn f64_variants_are_checked_before_compiling() {
    let env = Variant::new(ReceiverKind::EnvGrid, &[Output::Normal])
        .unwrap()
        .with_precision(Precision::F64);
    assert!(env.check().is_ok());
    let fixed = Variant::new(ReceiverKind::Points, &[Output::Normal])
        .unwrap()
        .with_solver(Solver::FixedNewton(2))
        .with_precision(Precision::F64);
    assert!(fixed.check().is_err());
    let points = Variant::new(ReceiverKind::Points, &[Output::Normal])
        .unwrap()
        .with_precision(Precision::F64);
    assert!(points.check().is_ok());
    assert_eq!(points.stride(Output::Normal), 32);
    assert_eq!(points.stride(Output::Mask), 4);
    assert_eq!(points.receiver_stride(), 32);
}

#[test]
fn gpu_f64_end_to_end_agrees_with_the_cpu_twin_on_random_scenes() {
    let Some(mut gpu) = gpu("gpu_f64_end_to_end_agrees_with_the_cpu_twin_on_random_scenes") else {
        return;
    };
    if !gpu.context.has_f64() {
        panic!("lavapipe has SHADER_F64; this adapter does not");
    }
    let mut rng = Rng(64);
    let (mut worst_angle, mut worst_rel, mut lit_total) = (0.0f64, 0.0f64, 0);
    for k in 0..12 {
        let sphere = Sphere::new(rng.in_cube(1e3), rng.log_range(1e-2, 1e4)).unwrap();
        let light = if k % 3 == 0 {
            Light::Directional(rng.direction())
        } else {
            Light::Point(sphere.to_world(rng.direction() * rng.log_range(1.01, 1e6)))
        };
        let setup = Setup::new(sphere, light).unwrap();
        let band_light = BandLight {
            light: setup.local_light().unwrap(),
            sphere,
            intensity: 2.0,
        };
        let local: Vec<DVec3> = (0..2000)
            .map(|_| rng.direction() * rng.log_range(1.0 + 1e-6, 1e5))
            .collect();
        let band = Band::points(local, 0);
        let mut bands = GpuBands::new(&mut gpu, Solver::Robust).with_precision(Precision::F64);
        let g = bands.solve_band(&band, &band_light, ALL).unwrap();
        let c = CpuBands::default()
            .solve_band(&band, &band_light, ALL)
            .unwrap();
        let (angle, rel, mismatches, lit) = compare(&g, &c);
        // The same method in the same precision: statuses agree exactly here
        // (no receiver of these scenes is within rounding of a boundary).
        assert_eq!(mismatches, 0, "scene {k}");
        worst_angle = worst_angle.max(angle);
        worst_rel = worst_rel.max(rel);
        lit_total += lit;
    }
    eprintln!(
        "f64 end to end vs CPU twin: {lit_total} lit, normal angle ≤ {worst_angle:.2e} rad, \
         world outputs ≤ {worst_rel:.2e} relative"
    );
    assert!(lit_total > 5000);
    // The f64 tolerance of the stress suite's floor, and far below f32.
    assert!(worst_angle <= 1e-12, "{worst_angle:e}");
    assert!(worst_rel <= 1e-10, "{worst_rel:e}");
}

/// The band on the f64 end-to-end kernel, and the CPU twin at the same
/// f64 receivers (`positions`, the band's [`Band::positions_f64`]).
fn f64_gpu_and_cpu(
    gpu: &mut alhazen::GpuSolver,
    band: &Band,
    positions: Vec<DVec3>,
    light: &BandLight,
) -> (BandResults, BandResults) {
    let mut bands = GpuBands::new(gpu, Solver::Robust).with_precision(Precision::F64);
    let g = bands.solve_band(band, light, ALL).unwrap();
    let c = CpuBands::default()
        .solve_band(&Band::points(positions, 0), light, ALL)
        .unwrap();
    (g, c)
}

/// A satellite over the Earth-sized sphere, as a band light.
fn satellite(earth: Sphere) -> BandLight {
    let setup = Setup::new(earth, Light::Point(DVec3::new(1.2e7, 3.0e6, 2.3e7))).unwrap();
    BandLight {
        light: setup.local_light().unwrap(),
        sphere: earth,
        intensity: 1.0,
    }
}

#[test]
fn gpu_f64_environment_grid_is_generated_in_f64() {
    let Some(mut gpu) = gpu("gpu_f64_environment_grid_is_generated_in_f64") else {
        return;
    };
    // A sky map 20 km around a point 10 m above an Earth-sized sphere.
    let earth = Sphere::new(DVec3::ZERO, 6.371e6).unwrap();
    let centre = DVec3::new(0.0, 0.0, 6.371e6 + 10.0);
    let grid = Grid::environment(centre, 2.0e4, DVec3::Z, DVec3::X, [48, 24], &earth);
    let band_light = satellite(earth);
    let band = grid.band(0..24);
    let positions = band.positions_f64();
    for (i, row, col) in [(0, 0, 0), (48 * 23 + 47, 23, 47), (48 * 9 + 30, 9, 30)] {
        let exact = grid.world_position(col, row);
        let got = earth.to_world(positions[i]);
        assert!((got - exact).length() < 1e-6, "{got:?} vs {exact:?}");
    }
    let (g, c) = f64_gpu_and_cpu(&mut gpu, &band, positions, &band_light);
    let (angle, rel, mismatches, lit) = compare(&g, &c);
    eprintln!("earth sky map: {lit} lit, angle {angle:.2e}, rel {rel:.2e}");
    assert_eq!(mismatches, 0);
    assert!(
        lit > 100 && angle <= 1e-12 && rel <= 1e-10,
        "{lit} {angle:e} {rel:e}"
    );
}

#[test]
fn gpu_f64_plane_grid_is_generated_in_f64() {
    let Some(mut gpu) = gpu("gpu_f64_plane_grid_is_generated_in_f64") else {
        return;
    };
    // A grid 10 m above an Earth-sized sphere, 1 m cells: f32 cannot place
    // these receivers to better than decimetres; f64 does.
    let earth = Sphere::new(DVec3::ZERO, 6.371e6).unwrap();
    let corner = DVec3::new(-32.0, -16.0, 6.371e6 + 10.0);
    let grid = Grid::plane(corner, DVec3::X * 64.0, DVec3::Y * 32.0, [64, 32], &earth);
    let band_light = satellite(earth);
    let band = grid.band(0..32);
    let f64_positions = band.positions_f64();
    let world = |i: usize| earth.to_world(f64_positions[i]);
    // The f64 positions are the grid's own, to well under a micrometre.
    for (i, row, col) in [(0, 0, 0), (64 * 31 + 63, 31, 63), (64 * 7 + 5, 7, 5)] {
        let exact = grid.world_position(col, row);
        assert!(
            (world(i) - exact).length() < 1e-6,
            "{:?} vs {exact:?}",
            world(i)
        );
    }
    let (g, c) = f64_gpu_and_cpu(&mut gpu, &band, f64_positions, &band_light);
    let (angle, rel, mismatches, lit) = compare(&g, &c);
    assert_eq!((mismatches, lit), (0, 64 * 32));
    // In metres: the specular point to a micrometre, the path to 1e-6 m.
    let worst_point = (0..lit)
        .map(|i| (g.point[i] - c.point[i]).length())
        .fold(0.0, f64::max);
    let worst_path = (0..lit)
        .map(|i| (g.path_length[i] - c.path_length[i]).abs())
        .fold(0.0, f64::max);
    eprintln!(
        "earth grid: angle {angle:.2e}, rel {rel:.2e}, point {worst_point:.2e} m, path {worst_path:.2e} m"
    );
    assert!(
        worst_point < 1e-6 && worst_path < 1e-6,
        "{worst_point:e} m, {worst_path:e} m"
    );
}

#[test]
fn without_shader_f64_gpu_is_an_error_and_auto_falls_back() {
    use alhazen::GpuSolver;
    use alhazen::solve::gpu_for_precision;
    use alhazen::{Backend, GpuContext, Kernel};
    if std::env::var(common::SKIP_ENV).is_ok_and(|v| v == "1") {
        eprintln!("SKIPPED: {}=1", common::SKIP_ENV);
        return;
    }
    // The same adapter, opened without SHADER_F64.
    let open = || {
        GpuSolver::new(
            GpuContext::with_features(wgpu::Backends::VULKAN, wgpu::Features::TIMESTAMP_QUERY)
                .unwrap(),
        )
    };
    let gpu = open();
    assert!(!gpu.context.has_f64());
    let f64_points = Variant::new(ReceiverKind::Points, &[Output::Normal])
        .unwrap()
        .with_precision(Precision::F64);
    let e = Kernel::new(&gpu.context.device, &f64_points).unwrap_err();
    assert_eq!(e.category(), ErrorCategory::NoGpu, "{e}");
    // --backend gpu: a clear error, a missing GPU (the CLI's exit code 3).
    let e = gpu_for_precision(Some(gpu), Backend::Gpu, Precision::F64).unwrap_err();
    assert_eq!(e.category(), ErrorCategory::NoGpu);
    assert!(e.to_string().contains("SHADER_F64"), "{e}");
    // --backend auto: no GPU, and a warning that says why.
    let (gpu, warning) = gpu_for_precision(Some(open()), Backend::Auto, Precision::F64).unwrap();
    assert!(gpu.is_none());
    assert!(warning.is_some_and(|w| w.to_string().contains("SHADER_F64")));
    // f32 is unaffected.
    let (gpu, warning) = gpu_for_precision(Some(open()), Backend::Gpu, Precision::F32).unwrap();
    assert!(gpu.is_some() && warning.is_none());
}

/// `CpuBands::at(Precision::F64)` solves a grid band at its f64 positions,
/// as the f64 kernel does; `CpuBands::default()` (f32) at the f32 kernel's
/// rounded ones, which on an Earth-sized sphere are metres away.
#[test]
fn the_cpu_solves_f64_grids_at_their_f64_positions() {
    let earth = Sphere::new(DVec3::ZERO, 6.371e6).unwrap();
    let corner = DVec3::new(-32.0, -16.0, 6.371e6 + 10.0);
    let grid = Grid::plane(corner, DVec3::X * 64.0, DVec3::Y * 32.0, [64, 32], &earth);
    let band_light = satellite(earth);
    let band = grid.band(0..32);
    let direct = CpuBands::at(Precision::F64)
        .solve_band(&band, &band_light, ALL)
        .unwrap();
    let as_points = CpuBands::default()
        .solve_band(&Band::points(band.positions_f64(), 0), &band_light, ALL)
        .unwrap();
    assert_eq!(direct, as_points, "the f64 grid is its f64 positions");
    let at_f32 = CpuBands::default()
        .solve_band(&band, &band_light, ALL)
        .unwrap();
    let moved = (0..band.len())
        .map(|i| (direct.point[i] - at_f32.point[i]).length())
        .fold(0.0, f64::max);
    assert!(
        moved > 1e-2,
        "the f32 positions should be off by centimetres or more: {moved:e} m"
    );
}
