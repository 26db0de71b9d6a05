//! No allocation per chunk: once warm, a chunk solved into the caller's
//! slices allocates nothing of the chunk's size on either backend, and a
//! streamed points file allocates the same whatever its number of chunks.
//! Counted by a global allocator; one test, so that no other test's
//! allocations are counted with it.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

use alhazen::batch::{FileOptions, solve_file};
use alhazen::solve::{NormalsMut, PointSolve, Receivers};
use alhazen::{Backend, GpuSolver, Light, Precision, Setup, Solver, Sphere};
use glam::DVec3;

use common::{Rng, gpu, temp_dir};

/// Counts the bytes allocated (and grown by reallocation), on every thread.
struct Counting;

static ALLOCATED: AtomicU64 = AtomicU64::new(0);

// SAFETY: every call is passed on to the system allocator unchanged.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATED.fetch_add(layout.size() as u64, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        ALLOCATED.fetch_add(layout.size() as u64, Ordering::Relaxed);
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let grown = new_size.saturating_sub(layout.size()) as u64;
        ALLOCATED.fetch_add(grown, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static COUNTING: Counting = Counting;

/// Bytes allocated while `f` runs.
fn allocated_by(f: impl FnOnce()) -> u64 {
    let before = ALLOCATED.load(Ordering::Relaxed);
    f();
    ALLOCATED.load(Ordering::Relaxed) - before
}

fn setup() -> Setup {
    Setup::new(
        Sphere::new(DVec3::new(0.5, 0.0, -1.0), 2.0).unwrap(),
        Light::Point(DVec3::new(3.0, 4.0, 5.0)),
    )
    .unwrap()
}

/// Bytes of a chunk's f32 rows, f32 normals and statuses: what one copy
/// per chunk would allocate.
fn chunk_bytes(n: usize) -> u64 {
    (n * (12 + 12 + 1)) as u64
}

/// Bytes allocated by each of 4 warm chunks of `n` rows of `solve_into`.
fn per_chunk(n: usize, backend: Backend, gpu: Option<&mut GpuSolver>, precision: Precision) -> u64 {
    let mut rng = Rng(9);
    let rows: Vec<[f32; 3]> = (0..n)
        .map(|_| rng.in_cube(8.0).as_vec3().to_array())
        .collect();
    let mut solve =
        PointSolve::new_in(&setup(), backend, gpu, Solver::default(), precision).unwrap();
    let mut n32 = vec![[0f32; 3]; n];
    let mut n64 = vec![[0f64; 3]; n];
    let mut status = vec![0u8; n];
    let wide = solve.normal_precision() == Precision::F64;
    let mut chunk = |solve: &mut PointSolve<'_>| {
        let normals = if wide {
            NormalsMut::F64(&mut n64)
        } else {
            NormalsMut::F32(&mut n32)
        };
        solve
            .solve_into(Receivers::F32(&rows), normals, &mut status)
            .unwrap();
    };
    // Warm: pipelines, buffers, rayon's threads.
    chunk(&mut solve);
    chunk(&mut solve);
    allocated_by(|| {
        for _ in 0..4 {
            chunk(&mut solve);
        }
    }) / 4
}

/// Bytes allocated by a streamed solve of `n` points in chunks of `chunk`.
fn streamed(n: usize, chunk: usize, backend: Backend, gpu: Option<&mut GpuSolver>) -> u64 {
    let dir = temp_dir("allocations");
    let input = dir.path().join("p.npy");
    let mut rng = Rng(10);
    let points: Vec<DVec3> = (0..n).map(|_| rng.in_cube(8.0)).collect();
    alhazen::io::write_points_npy(&input, &Default::default(), &points).unwrap();
    let out = dir.path().join("r.npz");
    let options = FileOptions {
        chunk_rows: chunk,
        ..Default::default()
    };
    allocated_by(|| {
        solve_file(
            &input,
            &out,
            &setup(),
            backend,
            gpu,
            Solver::default(),
            &options,
        )
        .unwrap();
    })
}

#[test]
fn warm_chunks_allocate_nothing_of_their_size() {
    let n = 40_000;
    let cpu = per_chunk(n, Backend::Cpu, None, Precision::F64);
    eprintln!("cpu: {cpu} bytes per chunk of {}", chunk_bytes(n));
    assert!(cpu < chunk_bytes(n) / 20, "cpu: {cpu} bytes per chunk");
    // A file of 40 chunks allocates about what one of 10 does: its
    // buffers go round (f64 rows, f64 normals: 49 bytes a row).
    let chunk = 5_000;
    let (ten, forty) = (
        streamed(10 * chunk, chunk, Backend::Cpu, None),
        streamed(40 * chunk, chunk, Backend::Cpu, None),
    );
    eprintln!("cpu file: {ten} bytes for 10 chunks, {forty} for 40");
    assert!(forty < ten + (chunk as u64 * 49) / 2, "{ten} then {forty}");
    let Some(mut gpu) = gpu("warm_chunks_allocate_nothing_of_their_size") else {
        return;
    };
    let saved = gpu.tile_receivers;
    let mut precisions = vec![Precision::F32];
    if gpu.context.has_f64() {
        precisions.push(Precision::F64);
    }
    // Four tiles per chunk, two in flight, for chunks of n and 4n rows:
    // the device's own bookkeeping per submission, the same at both sizes.
    for precision in precisions {
        gpu.tile_receivers = (n / 4) as u32;
        let small = per_chunk(n, Backend::Gpu, Some(&mut gpu), precision);
        gpu.tile_receivers = n as u32;
        let large = per_chunk(4 * n, Backend::Gpu, Some(&mut gpu), precision);
        eprintln!(
            "gpu {precision:?}: {small} bytes per chunk of {n}, {large} of {}",
            4 * n
        );
        // At most 64 KiB for each of the 4 submissions.
        assert!(small < 4 * 64 * 1024, "gpu {precision:?}: {small}");
        assert!(
            large < small + chunk_bytes(n) / 10,
            "gpu {precision:?}: {small} then {large}"
        );
    }
    gpu.tile_receivers = saved;
    let (ten, forty) = (
        streamed(10 * chunk, chunk, Backend::Gpu, Some(&mut gpu)),
        streamed(40 * chunk, chunk, Backend::Gpu, Some(&mut gpu)),
    );
    eprintln!("gpu file: {ten} bytes for 10 chunks, {forty} for 40");
    // The GPU's bookkeeping per submission, for 30 more chunks.
    assert!(forty < ten + 30 * 64 * 1024, "{ten} then {forty}");
}
