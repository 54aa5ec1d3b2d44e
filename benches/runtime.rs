//! Runtime benchmarks (criterion): the workloads of `shared/reference/benchmarks.md`
//! (see `common/mod.rs`). Every workload is a `Plan` stepped by the same
//! `Simulation::step` users get; throughput is per step ("elem/s" = steps/s).

mod common;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use dfc::Plan;
use dfc::runtime::Simulation;
use dfc::runtime::bind::bind;
use dfc::runtime::driver::{NoObserver, run_lockstep};
use dfc::world::registry;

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
    // The catching architecture, sensors at their initial values.
    run(c, "catching/sim", &common::catching());
    // The same against the catching world: sense, step, act, advance.
    let plan = common::catching();
    let mut g = c.benchmark_group("catching");
    g.throughput(Throughput::Elements(1));
    g.bench_function("world", |b| {
        b.iter_custom(|iters| {
            let mut w = registry::open(
                "catching",
                &registry::WorldArgs {
                    seed: 1,
                    ..Default::default()
                },
                &plan,
            )
            .expect("world");
            let bd = bind(&plan, w.as_ref()).expect("binding");
            let mut sim = Simulation::new(&plan, 1).expect("plan");
            let t = std::time::Instant::now();
            // Episodes are short; restart the world when it ends.
            let mut left = iters;
            while left > 0 {
                let k = left.min(1000);
                if run_lockstep(&mut sim, w.as_mut(), &bd, k, &mut NoObserver).is_err() {
                    w = registry::open(
                        "catching",
                        &registry::WorldArgs {
                            seed: 1,
                            ..Default::default()
                        },
                        &plan,
                    )
                    .expect("world");
                    sim = Simulation::new(&plan, 1).expect("plan");
                }
                left -= k;
            }
            t.elapsed()
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    // No plots: criterion's plotting backend needs system fonts this machine lacks.
    config = Criterion::default().without_plots();
    targets = all
}
criterion_main!(benches);
