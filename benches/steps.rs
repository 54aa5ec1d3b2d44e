//! Steps per second of CPU time (not wall time) for every workload, median of 3.
//!
//! The machines are shared; wall-clock benchmarks there measure the neighbours as
//! much as the code. This target reads the thread's on-CPU nanoseconds from
//! `/proc/thread-self/schedstat` around ~0.5 s of steps and reports
//! `steps / cpu_seconds`, for each instruction set. Run:
//! `cargo bench --bench steps [-- FILTER]`.
//!
//! `DFC_BENCH_STEPS=N` instead runs exactly 200 + N steps of each matching workload
//! once, on the widest instruction set, and prints no timing: for instruction
//! counts under `valgrind --tool=callgrind` (divide `Simulation::step`'s inclusive
//! count by its calls), which do not depend on the machine's load.

mod common;

use std::time::Instant;

use dfc::Plan;
use dfc::runtime::bind::bind;
use dfc::runtime::driver::{NoObserver, run_lockstep};
use dfc::runtime::{Isa, Simulation};
use dfc::world::registry;

fn cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

/// `(cpu steps/s, wall steps/s)` of one measurement.
fn measure(sim: &mut Simulation, target_s: f64) -> (f64, f64) {
    // Calibrate a batch that takes ~target_s.
    let mut batch = 100u64;
    loop {
        let t = Instant::now();
        for _ in 0..batch {
            sim.step().expect("step");
        }
        if t.elapsed().as_secs_f64() > target_s / 10.0 {
            break;
        }
        batch *= 4;
    }
    batch *= 10;
    let c0 = cpu_ns();
    let t0 = Instant::now();
    for _ in 0..batch {
        sim.step().expect("step");
    }
    let wall = t0.elapsed().as_secs_f64();
    let cpu = match (c0, cpu_ns()) {
        (Some(a), Some(b)) => (b - a) as f64 * 1e-9,
        _ => wall,
    };
    (batch as f64 / cpu, batch as f64 / wall)
}

fn main() {
    let filter: Option<String> = std::env::args().skip(1).find(|a| !a.starts_with('-'));
    let mut list: Vec<(String, Plan)> = common::workloads();
    list.extend(common::single_fields());
    list.push(("catching/sim".to_owned(), common::catching()));
    println!(
        "{:<34} {:>8} {:>14} {:>14}",
        "workload", "isa", "steps/s (cpu)", "steps/s (wall)"
    );
    let fixed: Option<u64> = std::env::var("DFC_BENCH_STEPS")
        .ok()
        .and_then(|s| s.parse().ok());
    for (id, plan) in &list {
        if filter.as_ref().is_some_and(|f| !id.contains(f.as_str())) {
            continue;
        }
        if let Some(n) = fixed {
            let mut sim = Simulation::new(plan, 1).expect("plan");
            for _ in 0..200 + n {
                sim.step().expect("step");
            }
            println!("{id:<34} {:>8} {n:>14} steps", format!("{:?}", sim.isa()));
            continue;
        }
        // The baseline build is only timed with DFC_BENCH_BASELINE=1: its software
        // FMA makes the large workloads take minutes.
        let isas: &[Isa] = if std::env::var_os("DFC_BENCH_BASELINE").is_some() {
            &[Isa::Avx512, Isa::Avx2, Isa::Baseline]
        } else {
            &[Isa::Avx512, Isa::Avx2]
        };
        for &isa in isas {
            let mut sim = Simulation::new(plan, 1).expect("plan");
            sim.set_isa(isa);
            if sim.isa() != isa {
                continue;
            }
            for _ in 0..200 {
                sim.step().expect("warm-up");
            }
            let mut runs: Vec<(f64, f64)> = (0..3).map(|_| measure(&mut sim, 0.3)).collect();
            runs.sort_by(|a, b| a.0.total_cmp(&b.0));
            let (cpu, wall) = runs[1];
            println!(
                "{id:<34} {:>8} {cpu:>14.0} {wall:>14.0}",
                format!("{isa:?}")
            );
        }
    }
    if filter
        .as_ref()
        .is_none_or(|f| "catching/world".contains(f.as_str()))
    {
        let (cpu, wall) = catching_world();
        println!(
            "{:<34} {:>8} {cpu:>14.0} {wall:>14.0}",
            "catching/world",
            format!("{:?}", Isa::detect())
        );
    }
}

/// The catching architecture against the catching world, through the lock-step
/// driver (sense, step, act, advance), restarting the episode when it ends.
fn catching_world() -> (f64, f64) {
    let plan = common::catching();
    let mut runs = Vec::new();
    for _ in 0..3 {
        let (mut steps, mut cpu, mut wall) = (0u64, 0.0, 0.0);
        while wall < 0.3 {
            let mut w = registry::open(
                "catching",
                &registry::WorldArgs {
                    seed: 1,
                    ..Default::default()
                },
                &plan,
            )
            .expect("world");
            let b = bind(&plan, w.as_ref()).expect("binding");
            let mut sim = Simulation::new(&plan, 1).expect("plan");
            let c0 = cpu_ns();
            let t0 = Instant::now();
            let n = match run_lockstep(&mut sim, w.as_mut(), &b, 2000, &mut NoObserver) {
                Ok(s) => s.steps,
                Err(f) => f.summary.steps,
            };
            wall += t0.elapsed().as_secs_f64();
            cpu += match (c0, cpu_ns()) {
                (Some(a), Some(b)) => (b - a) as f64 * 1e-9,
                _ => t0.elapsed().as_secs_f64(),
            };
            steps += n.max(1);
        }
        runs.push((steps as f64 / cpu, steps as f64 / wall));
    }
    runs.sort_by(|a, b| a.0.total_cmp(&b.0));
    runs[1]
}
