//! Runtime benchmarks (criterion): the workloads of `shared/reference/benchmarks.md`
//! (see `common/mod.rs`). Every workload is a `Plan` stepped by the same
//! `Simulation::step` users get; throughput is per step ("elem/s" = steps/s).

mod common;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use dfc::Plan;
use dfc::runtime::Simulation;

fn run(c: &mut Criterion, id: &str, plan: &Plan) {
    let (group, name) = id.split_once('/').unwrap_or((id, ""));
    let mut g = c.benchmark_group(group);
    g.throughput(Throughput::Elements(1));
    let mut sim = Simulation::new(plan, 1).expect("plan");
    for _ in 0..200 {
        sim.step().expect("step");
    }
    g.bench_function(BenchmarkId::from_parameter(name), |b| {
        b.iter(|| sim.step().expect("step"))
    });
    g.finish();
}

fn all(c: &mut Criterion) {
    for (id, plan) in common::workloads().iter().chain(&common::single_fields()) {
        run(c, id, plan);
    }
}

criterion_group! {
    name = benches;
    // No plots: criterion's plotting backend needs system fonts this machine lacks.
    config = Criterion::default().without_plots();
    targets = all
}
criterion_main!(benches);
