//! The GPU runner and the chunk solves into the caller's slices: tiles in
//! flight give the bits of one tile, buffers are kept from run to run, a
//! failed tile leaves the solver usable, and chunks of any size give the
//! bits of one solve, on both backends and in both precisions. The CPU
//! halves need no GPU.

mod common;

use alhazen::gpu::{Job, pack_receivers};
use alhazen::grid::Grid;
use alhazen::math::reference::reflection_point;
use alhazen::solve::{NormalsMut, PointSolve, Receivers};
use alhazen::{
    Backend, GpuSolver, KernelParams, Light, LightKind, Normals, Output, Precision, ReceiverKind,
    Setup, Solver, Sphere, Variant,
};
use glam::DVec3;

use common::{Rng, gpu};

fn setup() -> Setup {
    Setup::new(
        Sphere::new(DVec3::new(1.0, -2.0, 0.5), 1.5).unwrap(),
        Light::Point(DVec3::new(4.0, 3.0, 2.0)),
    )
    .unwrap()
}

/// World receivers around the sphere of [`setup`]: lit, shadowed and inside.
fn world_points(n: usize, seed: u64) -> Vec<DVec3> {
    let mut rng = Rng(seed);
    let c = setup().sphere.centre;
    (0..n).map(|_| c + rng.in_cube(6.0)).collect()
}

/// Every output's bytes, NaN payloads included.
fn bytes_of(data: &alhazen::gpu::OutputData) -> Vec<Vec<u8>> {
    let w = &data.wide;
    vec![
        bytemuck::cast_slice(&data.normal).to_vec(),
        bytemuck::cast_slice(&data.mask).to_vec(),
        bytemuck::cast_slice(&data.point).to_vec(),
        bytemuck::cast_slice(&data.path_length).to_vec(),
        bytemuck::cast_slice(&data.incidence).to_vec(),
        bytemuck::cast_slice(&data.irradiance).to_vec(),
        bytemuck::cast_slice(&w.normal).to_vec(),
        bytemuck::cast_slice(&w.point).to_vec(),
        bytemuck::cast_slice(&w.path_length).to_vec(),
        bytemuck::cast_slice(&w.incidence).to_vec(),
        bytemuck::cast_slice(&w.irradiance).to_vec(),
    ]
}

/// `job` of `variant` in one tile and in tiles of `small` receivers, two
/// of them in flight: the same bytes of every output.
fn assert_tiles_change_no_bit(gpu: &mut GpuSolver, variant: &Variant, job: &Job<'_>, small: u32) {
    let saved = gpu.tile_receivers;
    let (one, stats) = gpu.run_collect(variant, job).unwrap();
    assert_eq!(stats.tiles, 1, "{}", variant.name());
    gpu.tile_receivers = small;
    let tiled = gpu.run_collect(variant, job);
    gpu.tile_receivers = saved;
    let (tiled, stats) = tiled.unwrap();
    assert!(
        stats.tiles > alhazen::gpu::TILES_IN_FLIGHT,
        "{}",
        variant.name()
    );
    assert_eq!(one.mask.len(), job.total as usize);
    assert_eq!(bytes_of(&one), bytes_of(&tiled), "{}", variant.name());
}

#[test]
fn tiles_in_flight_give_the_bits_of_one_tile() {
    let Some(mut gpu) = gpu("tiles_in_flight_give_the_bits_of_one_tile") else {
        return;
    };
    let setup = setup();
    let light = setup.local_light().unwrap();
    let local: Vec<_> = world_points(20_000, 1)
        .into_iter()
        .map(|p| setup.sphere.local(alhazen::WorldPoint(p)))
        .collect();
    let precisions: &[Precision] = if gpu.context.has_f64() {
        &[Precision::F32, Precision::F64]
    } else {
        &[Precision::F32]
    };
    // A grid of 203 columns: tiles of whole rows, the last one short.
    let grid = Grid::environment(
        setup.sphere.centre,
        4.0,
        DVec3::Z,
        DVec3::X,
        [203, 97],
        &setup.sphere,
    );
    let band = grid.band(0..97);
    for &precision in precisions {
        let f64 = precision == Precision::F64;
        for outputs in [&[Output::Normal, Output::Mask][..], &Output::ALL[..]] {
            let points = Variant::new(ReceiverKind::Points, outputs)
                .unwrap()
                .with_light(LightKind::of(&light))
                .with_precision(precision);
            let packed = pack_receivers(&local, precision);
            let job = Job::points(KernelParams::points(&setup, 1.0, 0).unwrap(), &packed);
            assert_tiles_change_no_bit(&mut gpu, &points, &job, 999);
            let env = Variant::new(ReceiverKind::EnvGrid, outputs)
                .unwrap()
                .with_light(LightKind::of(&light))
                .with_precision(precision);
            let job = Job {
                params: band.params(&light, &setup.sphere, 1.0),
                total: band.len() as u64,
                receivers: None,
                wide_receivers: None,
                table: (!f64).then_some(&band.table[..]),
                wide_table: f64.then_some(&band.table_f64[..]),
            };
            assert_tiles_change_no_bit(&mut gpu, &env, &job, 203 * 4 + 17);
        }
    }
}

#[test]
fn buffers_are_kept_from_run_to_run_and_grow_only_when_needed() {
    let Some(shared) = gpu("buffers_are_kept_from_run_to_run_and_grow_only_when_needed") else {
        return;
    };
    // A solver of its own, whose buffers no other test has grown.
    let mut gpu = GpuSolver::open().unwrap();
    drop(shared);
    let setup = setup();
    let points = world_points(30_000, 2);
    let run = |gpu: &mut GpuSolver, n: usize| {
        alhazen::solve(&setup, &points[..n], Backend::Gpu, Some(gpu)).unwrap();
        (gpu.resident_bytes(), gpu.buffers_created())
    };
    let first = run(&mut gpu, 30_000);
    assert!(first.0 > 0 && first.1 > 0);
    // The same size, and smaller ones, reuse what is there.
    assert_eq!(run(&mut gpu, 30_000), first);
    assert_eq!(run(&mut gpu, 100), first);
    assert_eq!(run(&mut gpu, 29_999), first);
    // A tile's receivers, normals and statuses, up and down, in each of
    // the tiles in flight, at most twice over (upload and storage,
    // storage and readback) with alignment.
    let per_receiver = 2 * (16 + 16 + 4);
    let slots = alhazen::gpu::TILES_IN_FLIGHT as u64;
    assert!(
        first.0 <= slots * (30_000 * per_receiver + 4096),
        "{first:?}"
    );
    if gpu.context.has_f64() {
        // The f64 kernel's tiles need twice the bytes: the buffers grow.
        let variant = Variant::new(ReceiverKind::Points, &[Output::Normal, Output::Mask])
            .unwrap()
            .with_precision(Precision::F64);
        let limits = gpu.context.device.limits();
        let binding = limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size);
        assert!(gpu.tile_len(&variant, 0, u64::MAX) * 32 <= binding);
        let mut solve = PointSolve::new_in(
            &setup,
            Backend::Gpu,
            Some(&mut gpu),
            Solver::default(),
            Precision::F64,
        )
        .unwrap();
        solve.solve_chunk(&points).unwrap();
        assert!(gpu.resident_bytes() > first.0 && gpu.buffers_created() > first.1);
    }
}

/// `points` solved by one `solve_into`, and by chunks of `chunk` rows into
/// the same slices: the same bits.
fn assert_chunks_change_no_bit(
    setup: &Setup,
    backend: Backend,
    mut gpu: Option<&mut GpuSolver>,
    precision: Precision,
    points: &[DVec3],
    chunk: usize,
) {
    let rows: Vec<[f64; 3]> = points.iter().map(|p| p.to_array()).collect();
    let n = rows.len();
    let solve_all = |chunk: usize, gpu: Option<&mut GpuSolver>| {
        let mut solve =
            PointSolve::new_in(setup, backend, gpu, Solver::default(), precision).unwrap();
        let mut normals = Normals::empty(solve.normal_precision());
        normals.resize(n);
        let mut status = vec![7u8; n];
        for start in (0..n).step_by(chunk) {
            let end = (start + chunk).min(n);
            let out = match &mut normals {
                Normals::F32(v) => NormalsMut::F32(&mut v[start..end]),
                Normals::F64(v) => NormalsMut::F64(&mut v[start..end]),
            };
            solve
                .solve_into(
                    Receivers::F64(&rows[start..end]),
                    out,
                    &mut status[start..end],
                )
                .unwrap();
        }
        assert_eq!(solve.rows(), n);
        (normals, status)
    };
    let whole = solve_all(n, gpu.as_deref_mut());
    let chunked = solve_all(chunk, gpu);
    assert!(whole.1.iter().all(|&s| s <= 2));
    assert_eq!(whole.1, chunked.1, "{backend:?} {precision:?} {chunk}");
    let bits = |n: &Normals| -> Vec<u64> {
        match n {
            Normals::F32(v) => v.iter().flatten().map(|x| x.to_bits() as u64).collect(),
            Normals::F64(v) => v.iter().flatten().map(|x| x.to_bits()).collect(),
        }
    };
    assert_eq!(
        bits(&whole.0),
        bits(&chunked.0),
        "{backend:?} {precision:?} {chunk}"
    );
}

#[test]
fn cpu_chunks_that_do_not_divide_the_points_give_the_bits_of_one_solve() {
    let setup = setup();
    let points = world_points(10_007, 3);
    for chunk in [1, 7, 1000, 4097] {
        assert_chunks_change_no_bit(
            &setup,
            Backend::Cpu,
            None,
            Precision::F64,
            &points[..2_000.max(chunk)],
            chunk,
        );
    }
    // And the CPU's bits are the reference's at the sphere-local points.
    let mut solve = PointSolve::new(&setup, Backend::Cpu, None, Solver::default()).unwrap();
    let solved = solve.solve_chunk(&points).unwrap();
    let Normals::F64(normals) = solved.normals else {
        panic!("the CPU writes f64 normals")
    };
    let light = setup.local_light().unwrap();
    for (i, p) in points.iter().enumerate() {
        let r = reflection_point(setup.sphere.to_local(*p), &light);
        assert_eq!(solved.status[i], r.status.code());
        assert_eq!(
            normals[i].map(f64::to_bits),
            r.normal.to_array().map(f64::to_bits)
        );
    }
}

#[test]
fn gpu_chunks_that_do_not_divide_the_points_give_the_bits_of_one_solve() {
    let Some(mut gpu) = gpu("gpu_chunks_that_do_not_divide_the_points_give_the_bits_of_one_solve")
    else {
        return;
    };
    let setup = setup();
    let points = world_points(10_007, 4);
    let saved = gpu.tile_receivers;
    // Small tiles, so that a chunk is several tiles and tiles straddle chunks' ends.
    gpu.tile_receivers = 1_501;
    let precisions = if gpu.context.has_f64() { 2 } else { 1 };
    for precision in [Precision::F32, Precision::F64]
        .into_iter()
        .take(precisions)
    {
        for chunk in [7, 1000, 4097] {
            assert_chunks_change_no_bit(
                &setup,
                Backend::Gpu,
                Some(&mut gpu),
                precision,
                &points,
                chunk,
            );
        }
    }
    gpu.tile_receivers = saved;
}

#[test]
fn a_bad_row_in_a_late_tile_names_its_row_and_leaves_the_solver_usable() {
    let Some(mut gpu) = gpu("a_bad_row_in_a_late_tile_names_its_row_and_leaves_the_solver_usable")
    else {
        return;
    };
    let setup = setup();
    let mut points = world_points(5_000, 5);
    let good = alhazen::solve(&setup, &points, Backend::Gpu, Some(&mut gpu)).unwrap();
    let saved = gpu.tile_receivers;
    gpu.tile_receivers = 700;
    points[4_321].y = f64::NAN;
    for backend in [Backend::Gpu, Backend::Cpu] {
        let g = (backend == Backend::Gpu).then_some(&mut *gpu);
        let mut solve = PointSolve::new(&setup, backend, g, Solver::default()).unwrap();
        solve.solve_chunk(&points[..1000]).unwrap();
        let e = solve.solve_chunk(&points[1000..]).unwrap_err();
        assert!(
            matches!(e, alhazen::Error::NonFiniteReceiver { row: 4_321, .. }),
            "{backend:?}: {e}"
        );
    }
    points[4_321] = world_points(5_000, 5)[4_321];
    let again = alhazen::solve(&setup, &points, Backend::Gpu, Some(&mut gpu));
    gpu.tile_receivers = saved;
    let bits = |n: &Normals| match n {
        Normals::F32(v) => v.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>(),
        Normals::F64(_) => panic!("the f32 kernel writes f32 normals"),
    };
    assert_eq!(bits(&again.unwrap().normals), bits(&good.normals));
}

/// Receivers at 1e35 radii, beyond the f32 kernel's range.
fn far_receivers(setup: &Setup) -> Vec<DVec3> {
    let r = setup.sphere.radius;
    let mut rng = Rng(6);
    (0..64)
        .map(|_| setup.sphere.centre + rng.direction() * r * rng.log_range(1e34, 1e36))
        .collect()
}

#[test]
fn the_f64_cpu_backend_takes_receivers_at_1e35_radii() {
    let setup = setup();
    let far = far_receivers(&setup);
    let solved = alhazen::solve(&setup, &far, Backend::Cpu, None).unwrap();
    let Normals::F64(normals) = &solved.normals else {
        panic!("the CPU writes f64 normals")
    };
    let light = setup.local_light().unwrap();
    let mut lit = 0;
    for (i, p) in far.iter().enumerate() {
        let local = setup.sphere.to_local(*p);
        let r = reflection_point(local, &light);
        assert_eq!(solved.status[i], r.status.code());
        assert_eq!(
            normals[i].map(f64::to_bits),
            r.normal.to_array().map(f64::to_bits)
        );
        if solved.status[i] == 0 {
            lit += 1;
            let n = DVec3::from_array(normals[i]);
            assert!((n.length() - 1.0).abs() < 1e-15, "{n}");
            // So far out, N bisects the directions to the light and to S.
            let to_light = (light.0.truncate() - n).normalize();
            let bisector = (to_light + local.normalize()).normalize();
            assert!(
                (n - bisector).length() < 1e-12,
                "{i}: {n} against {bisector}"
            );
        }
    }
    assert!(lit > 10, "{lit}");
}

#[test]
fn the_gpu_refuses_1e35_radii_in_f32_and_takes_them_in_f64() {
    let Some(mut gpu) = gpu("the_gpu_refuses_1e35_radii_in_f32_and_takes_them_in_f64") else {
        return;
    };
    let setup = setup();
    let far = far_receivers(&setup);
    let e = alhazen::solve(&setup, &far, Backend::Gpu, Some(&mut gpu)).unwrap_err();
    assert!(e.to_string().contains("beyond f32 range"), "{e}");
    if !gpu.context.has_f64() {
        return;
    }
    let cpu = alhazen::solve(&setup, &far, Backend::Cpu, None).unwrap();
    let wide = alhazen::solve::solve_in(
        &setup,
        &far,
        Backend::Gpu,
        Some(&mut gpu),
        Solver::default(),
        Precision::F64,
    )
    .unwrap();
    assert_eq!(wide.status, cpu.status);
    let (Normals::F64(g), Normals::F64(c)) = (&wide.normals, &cpu.normals) else {
        panic!("f64 normals from both")
    };
    for (a, b) in g.iter().zip(c) {
        let (a, b) = (DVec3::from_array(*a), DVec3::from_array(*b));
        assert!(
            a.is_nan() == b.is_nan() && (a.is_nan() || (a - b).length() < 1e-12),
            "{a} {b}"
        );
    }
}

#[test]
fn the_f64_kernel_agrees_with_the_cpu_at_any_finite_distance() {
    let Some(mut gpu) = gpu("the_f64_kernel_agrees_with_the_cpu_at_any_finite_distance") else {
        return;
    };
    if !gpu.context.has_f64() {
        eprintln!("adapter has no SHADER_F64: f64 kernel not tested");
        return;
    }
    let setup = setup();
    let mut rng = Rng(7);
    // Beyond the f64 kernel's squares (1e154 radii) up to f64's largest.
    let far: Vec<DVec3> = (0..256)
        .map(|i| {
            let r = [1e140, 1e155, 1e200, 1e300, 1.5e308][i % 5];
            rng.direction() * r
        })
        .collect();
    let cpu = alhazen::solve(&setup, &far, Backend::Cpu, None).unwrap();
    let wide = alhazen::solve::solve_in(
        &setup,
        &far,
        Backend::Gpu,
        Some(&mut gpu),
        Solver::default(),
        Precision::F64,
    )
    .unwrap();
    assert_eq!(wide.status, cpu.status);
    assert!(cpu.status.iter().filter(|&&s| s == 0).count() > 100);
    let (Normals::F64(g), Normals::F64(c)) = (&wide.normals, &cpu.normals) else {
        panic!("f64 normals from both")
    };
    for (a, b) in g.iter().zip(c) {
        let (a, b) = (DVec3::from_array(*a), DVec3::from_array(*b));
        assert!(a.is_nan() == b.is_nan(), "{a} {b}");
        if !a.is_nan() {
            assert!(
                (a - b).length() < 1e-12 && (a.length() - 1.0).abs() < 1e-15,
                "{a} {b}"
            );
        }
    }
}

#[test]
fn auto_takes_the_cpu_over_a_software_adapter_and_gpu_takes_the_adapter() {
    let Some(gpu) = gpu("auto_takes_the_cpu_over_a_software_adapter_and_gpu_takes_the_adapter")
    else {
        return;
    };
    let software = gpu.context.info.device_type == wgpu::DeviceType::Cpu;
    drop(gpu);
    let auto = alhazen::solve::open_backend(Backend::Auto, Precision::F32).unwrap();
    assert!(auto.fallback.is_none());
    if software {
        assert_eq!(auto.backend(), Backend::Cpu);
        let note = auto.note.unwrap();
        assert!(
            note.contains("software") && note.contains("backend gpu"),
            "{note}"
        );
    } else {
        assert_eq!(auto.backend(), Backend::Gpu);
        assert!(auto.note.is_none());
    }
    let forced = alhazen::solve::open_backend(Backend::Gpu, Precision::F32).unwrap();
    assert_eq!(forced.backend(), Backend::Gpu);
    assert!(forced.note.is_none());
}
