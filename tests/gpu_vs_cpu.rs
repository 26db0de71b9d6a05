//! GPU kernel against the CPU f64 reference, on lavapipe (or any Vulkan adapter).

mod common;

use alhazen::compare::Comparison;
use alhazen::gpu::Job;
use alhazen::kernel::{Output, ReceiverKind, Solver, Variant};
use alhazen::reference;
use alhazen::scene::{LocalLight, Status};
use glam::{DVec3, DVec4};

use common::{Rng, gpu};

/// The GPU result must agree with the f64 reference to this angle on random scenes.
const MAX_ANGULAR_ERROR_RANDOM: f64 = 1e-5;

/// Receivers closer than this (in radians of σ − α_l − α_s) to the shadow
/// boundary may legitimately get either status from f32 inputs.
const SHADOW_BOUNDARY_BAND: f64 = 1e-4;

fn shadow_margin(s: DVec3, l: DVec3) -> f64 {
    let sigma = alhazen::compare::angle_between(s, l);
    sigma - (1.0 / l.length()).acos() - (1.0 / s.length()).acos()
}

fn gpu_solve(
    gpu: &mut alhazen::gpu::GpuSolver,
    local: &[DVec3],
    light: &LocalLight,
) -> Vec<(DVec3, Status)> {
    gpu_solve_with(gpu, local, light, Solver::Robust)
}

fn gpu_solve_with(
    gpu: &mut alhazen::gpu::GpuSolver,
    local: &[DVec3],
    light: &LocalLight,
    solver: Solver,
) -> Vec<(DVec3, Status)> {
    alhazen::stress::gpu_solve_with(gpu, local, light, solver).unwrap()
}

#[test]
fn random_scenes_agree_with_reference() {
    let Some(mut gpu) = gpu("random_scenes_agree_with_reference") else {
        return;
    };
    let mut rng = Rng(2);
    let mut worst: f64 = 0.0;
    for scene in 0..20 {
        let l = rng.direction() * rng.range(1.5, 20.0);
        let light = LocalLight(l.extend(1.0));
        let local: Vec<DVec3> = (0..5000).map(|_| rng.in_cube(10.0)).collect();
        let cpu: Vec<_> = reference::reflection_points(&local, &light)
            .iter()
            .map(|r| (r.normal, r.status))
            .collect();
        let gpu_result = gpu_solve(&mut gpu, &local, &light);
        let cmp = Comparison::new(&gpu_result, &cpu);
        for m in &cmp.mismatches {
            let margin = shadow_margin(local[m.index], l);
            assert!(
                margin.abs() < SHADOW_BOUNDARY_BAND || local[m.index].length() - 1.0 < 1e-6,
                "scene {scene}: receiver {} {:?} gpu {:?} cpu {:?}, {margin:e} rad from the shadow boundary",
                m.index,
                local[m.index],
                m.status,
                m.reference_status
            );
        }
        assert!(
            cmp.error.max <= MAX_ANGULAR_ERROR_RANDOM,
            "scene {scene} (light {l}): max error {:e} rad at receiver {:?}",
            cmp.error.max,
            cmp.worst.first().map(|w| local[w.index])
        );
        worst = worst.max(cmp.error.max);
    }
    eprintln!("max GPU-vs-CPU angular error over random scenes: {worst:e} rad");
}

#[test]
fn directional_light_agrees_with_reference() {
    let Some(mut gpu) = gpu("directional_light_agrees_with_reference") else {
        return;
    };
    let mut rng = Rng(3);
    for _ in 0..5 {
        let light = LocalLight(DVec4::from((rng.direction(), 0.0)));
        let local: Vec<DVec3> = (0..4000).map(|_| rng.in_cube(10.0)).collect();
        let cpu: Vec<_> = reference::reflection_points(&local, &light)
            .iter()
            .map(|r| (r.normal, r.status))
            .collect();
        let cmp = Comparison::new(&gpu_solve(&mut gpu, &local, &light), &cpu);
        assert!(cmp.error.max <= MAX_ANGULAR_ERROR_RANDOM, "{:?}", cmp.error);
        assert!(cmp.status_mismatches <= 2, "{:?}", cmp.mismatches);
    }
}

#[test]
fn tiling_gives_the_same_result_as_one_dispatch() {
    let Some(mut gpu) = gpu("tiling_gives_the_same_result_as_one_dispatch") else {
        return;
    };
    let mut rng = Rng(4);
    let light = LocalLight(DVec4::new(3.0, 1.0, 2.0, 1.0));
    let local: Vec<DVec3> = (0..10_000).map(|_| rng.in_cube(5.0)).collect();
    let whole = gpu_solve(&mut gpu, &local, &light);
    let saved = gpu.tile_receivers;
    gpu.tile_receivers = 999;
    let tiled = gpu_solve(&mut gpu, &local, &light);
    gpu.tile_receivers = saved;
    assert_eq!(whole.len(), tiled.len());
    for (i, (a, b)) in whole.iter().zip(&tiled).enumerate() {
        assert_eq!(a.1, b.1, "status of receiver {i}");
        if a.1 == Status::Lit {
            assert_eq!(a.0, b.0, "normal of receiver {i}");
        }
    }
}

#[test]
fn empty_input_gives_empty_output() {
    let Some(mut gpu) = gpu("empty_input_gives_empty_output") else {
        return;
    };
    let light = LocalLight(DVec4::new(3.0, 0.0, 0.0, 1.0));
    assert!(gpu_solve(&mut gpu, &[], &light).is_empty());
}

#[test]
fn solver_variants_run_and_converging_ones_agree_with_reference() {
    let Some(mut gpu) = gpu("solver_variants_run_and_converging_ones_agree_with_reference") else {
        return;
    };
    let mut rng = Rng(5);
    let light = LocalLight(DVec4::new(2.0, -3.0, 1.5, 1.0));
    let local: Vec<DVec3> = (0..4000).map(|_| rng.in_cube(10.0)).collect();
    let cpu: Vec<_> = reference::reflection_points(&local, &light)
        .iter()
        .map(|r| (r.normal, r.status))
        .collect();
    let has_f64 = gpu
        .context
        .device
        .features()
        .contains(wgpu::Features::SHADER_F64);
    for solver in [
        Solver::FixedNewton(1),
        Solver::FixedNewton(3),
        Solver::FixedNewton(6),
        Solver::ClosedForm,
        Solver::F64,
    ] {
        if solver == Solver::F64 && !has_f64 {
            eprintln!("adapter has no SHADER_F64: f64 kernel not tested");
            continue;
        }
        let cmp = Comparison::new(&gpu_solve_with(&mut gpu, &local, &light, solver), &cpu);
        eprintln!(
            "{}: {:?}, {} mismatches",
            solver.name(),
            cmp.error,
            cmp.status_mismatches
        );
        assert_eq!(
            cmp.status_mismatches,
            0,
            "{}: status is classified as in the default",
            solver.name()
        );
        assert!(cmp.error.max.is_finite(), "{}", solver.name());
        // Converged solvers are limited only by f32 input and output rounding.
        if matches!(solver, Solver::FixedNewton(6) | Solver::F64) {
            assert!(
                cmp.error.max <= MAX_ANGULAR_ERROR_RANDOM,
                "{}: {:?}",
                solver.name(),
                cmp.error
            );
        }
    }
}

#[test]
fn environment_grid_generated_in_the_shader_matches_its_cpu_twin() {
    let Some(mut gpu) = gpu("environment_grid_generated_in_the_shader_matches_its_cpu_twin") else {
        return;
    };
    let workload = alhazen::report::Workload::default_scene(192, 96).unwrap();
    let light = workload.setup.local_light().unwrap();
    let (params, table, points) = (workload.params, workload.table, workload.points);
    let variant = Variant::new(ReceiverKind::EnvGrid, &[Output::Normal, Output::Mask]).unwrap();
    let job = Job {
        params,
        total: points.len() as u64,
        receivers: None,
        table: Some(&table),
    };
    // Small tiles, so that rows are split over several dispatches.
    let saved = gpu.tile_receivers;
    gpu.tile_receivers = 192 * 7 + 5;
    let (grid, stats) = gpu.run_collect(&variant, &job).unwrap();
    gpu.tile_receivers = saved;
    assert!(stats.tiles > 1);
    let local: Vec<DVec3> = points.iter().map(|p| p.as_dvec3()).collect();
    let via_points = gpu_solve(&mut gpu, &local, &light);
    let mut lit = 0;
    for (i, ((n, &m), (pn, ps))) in grid
        .normal
        .iter()
        .zip(&grid.mask)
        .zip(&via_points)
        .enumerate()
    {
        assert_eq!(Status::from_code(m), Some(*ps), "receiver {i}");
        if *ps == Status::Lit {
            lit += 1;
            let gn = DVec3::new(n[0] as f64, n[1] as f64, n[2] as f64);
            // Equal up to a possibly fused multiply-add in the generator.
            assert!(
                alhazen::compare::angle_between(gn, *pn) < 1e-6,
                "receiver {i}"
            );
        }
    }
    assert!(lit > 1000);
}
