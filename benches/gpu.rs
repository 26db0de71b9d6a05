//! The GPU kernel through the convenience layer (wall time of a run:
//! dispatch, readback), for the default solver and the store-only floor.
//! `alhazen report` gives the timestamp-query kernel times.

use alhazen::GpuSolver;
use alhazen::eval::report::Workload;
use alhazen::gpu::Job;
use alhazen::{Output, ReceiverKind, Solver, Variant};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};

fn gpu(c: &mut Criterion) {
    let mut gpu = match GpuSolver::open() {
        Ok(gpu) => gpu,
        Err(e) => {
            eprintln!("skipping GPU benchmarks: {e}");
            return;
        }
    };
    let Workload { params, table, .. } = Workload::default_scene(512, 256).expect("default scene");
    let job = Job {
        params,
        total: (512 * 256) as u64,
        receivers: None,
        wide_receivers: None,
        table: Some(&table),
        wide_table: None,
    };
    let mut group = c.benchmark_group(format!(
        "gpu 512x256 environment grid, {}",
        gpu.context.describe()
    ));
    group.throughput(Throughput::Elements(job.total));
    for solver in [Solver::Robust, Solver::StoreOnly, Solver::FixedNewton(3)] {
        let variant = Variant::new(ReceiverKind::EnvGrid, &[Output::Normal, Output::Mask])
            .expect("variant")
            .with_solver(solver);
        group.bench_function(solver.name(), |b| {
            b.iter(|| gpu.run(&variant, &job, |_| Ok(())).expect("run"))
        });
    }
    group.finish();
}

criterion_group!(benches, gpu);
criterion_main!(benches);
