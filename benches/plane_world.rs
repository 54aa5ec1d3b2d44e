//! World steps per second of the inclined plane (physics + camera + Kalman filters +
//! prediction), one plan step `advance(0.02)` per iteration, at several physics rates.
//!
//! `cargo bench --bench plane_world`

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use dfc::thesis::scripted_hitter::ScriptedHitter;
use dfc::world::World;
use dfc::world::plane::{PlaneConfig, PlaneWorld};

fn plan_steps(c: &mut Criterion) {
    let mut group = c.benchmark_group("plane_world/plan_step_0.02s");
    group.throughput(Throughput::Elements(1));
    for rate in [150.0, 300.0, 600.0, 1200.0] {
        let mut cfg = PlaneConfig::load(None, None).expect("world file");
        cfg.physics.rate_hz = rate;
        let base = -cfg.plane.base_line;
        let phi = cfg.stroke.phi_init_deg.to_radians();
        let mut world = PlaneWorld::new(cfg, 1).expect("world");
        let mut hitter = ScriptedHitter::new(0.0, base, phi);
        let mut s = vec![0.0; world.sensors().len()];
        let mut ev = Vec::new();
        group.bench_with_input(
            BenchmarkId::from_parameter(format!("{rate}Hz")),
            &rate,
            |b, _| {
                b.iter(|| {
                    world.sense(&mut s);
                    let m = hitter.step(&s, 0.02);
                    world.act(&m);
                    world.advance(black_box(0.02)).expect("advance");
                    world.drain_events(&mut ev);
                    ev.clear();
                });
            },
        );
    }
    group.finish();
}

// Criterion's plots need a system font this crate does not assume: numbers only.
criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = plan_steps
}
criterion_main!(benches);
