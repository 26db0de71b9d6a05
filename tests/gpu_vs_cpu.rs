//! GPU kernel against the CPU f64 reference, on lavapipe (or any Vulkan adapter).

mod common;

use alhazen::eval::stress;
use alhazen::gpu::Job;
use alhazen::math::compare::{Comparison, angle_between};
use alhazen::math::reference;
use alhazen::{LocalLight, Output, ReceiverKind, Solver, Status, Variant};
use glam::{DVec3, DVec4};

use common::{Rng, gpu};

/// Bounds on the angle between each GPU solver's normal and the f64
/// reference's at the same (f32) inputs, over random scenes: (max, p99), in
/// radians, at about three times the level measured on lavapipe (max, p99 in
/// the comments), so that a tenfold regression of any solver fails. The
/// closed form's maximum is set by a few ill-conditioned receivers where
/// Ferrari's method in f32 breaks down (0.6 rad measured), so its bound is on
/// the p99 and the median instead (`MAX_CLOSED_FORM_MEDIAN`).
const BOUNDS: [(Solver, f64, f64); 6] = [
    (Solver::Robust, 1e-6, 5e-7),              // 3.0e-7, 1.9e-7
    (Solver::FixedNewton(1), 3e-2, 2e-2),      // 8.7e-3, 6.1e-3
    (Solver::FixedNewton(3), 1e-6, 5e-7),      // 2.5e-7, 1.7e-7
    (Solver::FixedNewton(6), 1e-6, 5e-7),      // 2.6e-7, 1.7e-7
    (Solver::ClosedForm, f64::INFINITY, 2e-3), // 6.0e-1, 5.1e-4
    (Solver::F64, 1.5e-7, 1e-7),               // 4.2e-8, 3.7e-8 (f32 output rounding)
];

/// The GPU against its f32 twin on the CPU (the same stages in f32; they
/// differ only by the few ulp of `inverseSqrt` and fused multiply-adds):
/// the largest angle (measured 3.2e-7, about as far as the f64 reference)
/// and the fraction of lit receivers whose normals are equal bit for bit
/// (measured 92 to 93 %, where against the f64 reference rounded to f32
/// the median angle alone is 4.8e-8).
const MAX_F32_TWIN_DISAGREEMENT: f64 = 1e-6;
const MIN_F32_TWIN_BIT_EQUAL: f64 = 0.85;

fn gpu_solve(
    gpu: &mut alhazen::GpuSolver,
    local: &[DVec3],
    light: &LocalLight,
) -> Vec<(DVec3, Status)> {
    gpu_solve_with(gpu, local, light, Solver::Robust)
}

fn gpu_solve_with(
    gpu: &mut alhazen::GpuSolver,
    local: &[DVec3],
    light: &LocalLight,
    solver: Solver,
) -> Vec<(DVec3, Status)> {
    stress::gpu_solve_with(gpu, local, light, solver).unwrap()
}

/// Median error of the closed form (measured 1.3e-6).
const MAX_CLOSED_FORM_MEDIAN: f64 = 4e-6;

/// Random receivers in a cube and their light, rounded to f32: the exact
/// inputs of both the GPU and the reference.
fn rounded_scene(rng: &mut Rng, light: DVec4, n: usize, half: f64) -> (Vec<DVec3>, LocalLight) {
    let local = (0..n)
        .map(|_| rng.in_cube(half).as_vec3().as_dvec3())
        .collect();
    (local, LocalLight(light).rounded_to_f32())
}

fn reference_pairs(local: &[DVec3], light: &LocalLight) -> Vec<(DVec3, Status)> {
    reference::reflection_points(local, light)
        .iter()
        .map(|r| (r.normal, r.status))
        .collect()
}

/// Every status mismatch must lie in the truth's boundary band (where its
/// own status changes within 64 rounding units of the inputs).
fn assert_mismatches_in_band(cmp: &Comparison, local: &[DVec3], light: &LocalLight, what: &str) {
    for m in &cmp.mismatches {
        let s = local[m.index];
        let c = stress::condition(s, light).unwrap();
        assert!(
            c.in_status_band,
            "{what}: receiver {} {s} gpu {:?} cpu {:?}, truth {:?}, outside the boundary band",
            m.index, m.status, m.reference_status, c.truth.status
        );
    }
    assert!(
        cmp.status_mismatches <= Comparison::LISTED,
        "{what}: {} mismatches",
        cmp.status_mismatches
    );
}

#[test]
fn random_scenes_agree_with_reference() {
    let Some(mut gpu) = gpu("random_scenes_agree_with_reference") else {
        return;
    };
    let mut rng = Rng(2);
    let (mut worst, mut p99) = (0.0f64, 0.0f64);
    for scene in 0..20 {
        let l = rng.direction() * rng.range(1.5, 20.0);
        let (local, light) = rounded_scene(&mut rng, l.extend(1.0), 5000, 10.0);
        let cmp = Comparison::new(
            &gpu_solve(&mut gpu, &local, &light),
            &reference_pairs(&local, &light),
        );
        assert_mismatches_in_band(&cmp, &local, &light, &format!("scene {scene}"));
        let (_, max, p) = BOUNDS[0];
        assert!(
            cmp.error.max <= max && cmp.error.p99 <= p,
            "scene {scene} (light {l}): {:?} at receiver {:?}",
            cmp.error,
            cmp.worst.first().map(|w| local[w.index])
        );
        worst = worst.max(cmp.error.max);
        p99 = p99.max(cmp.error.p99);
    }
    eprintln!("GPU robust vs CPU f64 over random scenes: max {worst:e}, worst p99 {p99:e} rad");
}

#[test]
fn gpu_agrees_with_its_f32_twin() {
    let Some(mut gpu) = gpu("gpu_agrees_with_its_f32_twin") else {
        return;
    };
    let mut rng = Rng(6);
    let mut worst = 0.0f64;
    for k in 0..8 {
        let l = if k % 2 == 0 {
            (rng.direction() * rng.range(1.05, 30.0)).extend(1.0)
        } else {
            DVec4::from((rng.direction(), 0.0))
        };
        let (local, light) = rounded_scene(&mut rng, l, 4000, 10.0);
        let twin: Vec<(DVec3, Status)> = local
            .iter()
            .map(|s| {
                let (n, status) = reference::reflection_point_f32(s.as_vec3(), &light);
                (n.as_dvec3(), status)
            })
            .collect();
        let gpu_result = gpu_solve(&mut gpu, &local, &light);
        let cmp = Comparison::new(&gpu_result, &twin);
        let vs_f64 = Comparison::new(&gpu_result, &reference_pairs(&local, &light));
        let exact = gpu_result
            .iter()
            .zip(&twin)
            .filter(|(a, b)| a.1 == Status::Lit && a.0 == b.0)
            .count();
        let fraction = exact as f64 / cmp.error.count as f64;
        eprintln!(
            "twin {k}: {:?}, {:.1} % bit-equal; against f64: {:?}",
            cmp.error,
            100.0 * fraction,
            vs_f64.error
        );
        assert_mismatches_in_band(&cmp, &local, &light, &format!("twin scene {k}"));
        assert!(fraction >= MIN_F32_TWIN_BIT_EQUAL, "scene {k}: {fraction}");
        assert_eq!(cmp.error.median, 0.0, "scene {k}");
        assert!(
            cmp.error.max <= MAX_F32_TWIN_DISAGREEMENT,
            "scene {k}: {:?}",
            cmp.error
        );
        worst = worst.max(cmp.error.max);
    }
    eprintln!("GPU vs its f32 twin: max {worst:e} rad");
}

#[test]
fn directional_light_agrees_with_reference() {
    let Some(mut gpu) = gpu("directional_light_agrees_with_reference") else {
        return;
    };
    let mut rng = Rng(3);
    for k in 0..5 {
        let direction = DVec4::from((rng.direction(), 0.0));
        let (local, light) = rounded_scene(&mut rng, direction, 4000, 10.0);
        let cmp = Comparison::new(
            &gpu_solve(&mut gpu, &local, &light),
            &reference_pairs(&local, &light),
        );
        eprintln!("directional {k}: {:?}", cmp.error);
        assert!(cmp.error.max <= BOUNDS[0].1, "{:?}", cmp.error);
        assert_mismatches_in_band(&cmp, &local, &light, &format!("directional light {k}"));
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
fn each_solver_variant_meets_its_own_bound() {
    let Some(mut gpu) = gpu("each_solver_variant_meets_its_own_bound") else {
        return;
    };
    let mut rng = Rng(5);
    let (local, light) = rounded_scene(&mut rng, DVec4::new(2.0, -3.0, 1.5, 1.0), 4000, 10.0);
    let reference = reference_pairs(&local, &light);
    let has_f64 = gpu.context.has_f64();
    for (solver, max, p99) in BOUNDS {
        if solver == Solver::F64 && !has_f64 {
            eprintln!("adapter has no SHADER_F64: f64 kernel not tested");
            continue;
        }
        let cmp = Comparison::new(
            &gpu_solve_with(&mut gpu, &local, &light, solver),
            &reference,
        );
        eprintln!(
            "{}: {:?}, {} mismatches",
            solver.name(),
            cmp.error,
            cmp.status_mismatches
        );
        // Every solver classifies with the same stages as the default.
        assert_eq!(cmp.status_mismatches, 0, "{}", solver.name());
        assert!(cmp.error.count > 3000, "{}: {:?}", solver.name(), cmp.error);
        assert!(
            cmp.error.max <= max && cmp.error.p99 <= p99,
            "{}: {:?} above its bounds max {max:e}, p99 {p99:e}",
            solver.name(),
            cmp.error
        );
        if solver == Solver::ClosedForm {
            assert!(
                cmp.error.median <= MAX_CLOSED_FORM_MEDIAN,
                "{:?}",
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
    let workload = alhazen::eval::report::Workload::default_scene(192, 96).unwrap();
    let light = workload.setup.local_light().unwrap();
    let (params, table, points) = (workload.params, workload.table, workload.points);
    let variant = Variant::new(ReceiverKind::EnvGrid, &[Output::Normal, Output::Mask]).unwrap();
    let job = Job {
        params,
        total: points.len() as u64,
        receivers: None,
        wide_receivers: None,
        table: Some(&table),
        wide_table: None,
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
            assert!(angle_between(gn, *pn) < 1e-6, "receiver {i}");
        }
    }
    assert!(lit > 1000);
}
