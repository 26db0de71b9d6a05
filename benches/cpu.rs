//! CPU paths: the fast CPU backend (the kernel's f64 twin, in lanes) on one
//! thread and on all cores, Eberly's quartic and the `roots` baseline, on
//! the report scene's environment grid.

use alhazen::eval::report::Workload;
use alhazen::math::baseline::roots_baseline;
use alhazen::math::eberly;
use alhazen::math::reference;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::DVec3;

fn cpu(c: &mut Criterion) {
    let workload = Workload::default_scene(128, 64).expect("default scene");
    let light = workload.setup.local_light().expect("light");
    let points = workload.points;
    let local: Vec<DVec3> = points.iter().map(|p| p.as_dvec3()).collect();
    let mut group = c.benchmark_group("cpu 128x64 environment grid");
    group.throughput(Throughput::Elements(local.len() as u64));
    group.bench_function("f64 fast, 1 thread", |b| {
        b.iter(|| reference::reflection_points_serial(&local, &light))
    });
    group.bench_function("f64 fast, rayon", |b| {
        b.iter(|| reference::reflection_points(&local, &light))
    });
    group.bench_function("eberly quartic, rayon", |b| {
        b.iter(|| eberly::reflection_points(&local, &light))
    });
    group.bench_function("roots baseline, rayon", |b| {
        b.iter(|| roots_baseline(&local, &light))
    });
    group.finish();
}

criterion_group!(benches, cpu);
criterion_main!(benches);
