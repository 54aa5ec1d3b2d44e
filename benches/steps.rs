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
use dfc::runtime::bind::Binding;
use dfc::runtime::bind::bind;
use dfc::runtime::driver::{NoObserver, Observer, run_lockstep};
use dfc::runtime::{Isa, Simulation};
use dfc::trace::{Encoding, Options, RunRecorder};
use dfc::world::{World, registry};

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
    list.extend(common::multi_axis());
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
    let rows = [
        ("catching/world", None),
        ("catching/world+trace (compact)", Some(Encoding::Binary)),
        ("catching/world+trace (json)", Some(Encoding::Json)),
    ];
    let mut unrecorded = None;
    for (id, encoding) in rows {
        if filter.as_ref().is_some_and(|f| !id.contains(f.as_str())) {
            continue;
        }
        let (cpu, wall) = catching_world(encoding);
        let ratio = match (encoding, unrecorded) {
            (None, _) => {
                unrecorded = Some(wall);
                String::new()
            }
            (Some(_), Some(u)) => format!("  {:.2} of the unrecorded wall rate", wall / u),
            (Some(_), None) => String::new(),
        };
        println!(
            "{id:<34} {:>8} {cpu:>14.0} {wall:>14.0}{ratio}",
            format!("{:?}", Isa::detect())
        );
    }
}

/// The catching architecture against the catching world, through the lock-step
/// driver (sense, step, act, advance), restarting the episode when it ends;
/// with `record`, every episode is recorded to a trace of every element, as
/// `dfc run --out` does (the file created and finished inside the timing). The
/// cpu column is the run's thread only: the trace's writer thread works beside
/// it, which is what the wall column shows.
fn catching_world(record: Option<Encoding>) -> (f64, f64) {
    let plan = common::catching();
    let path = std::env::temp_dir().join(format!("dfc-bench-{}.mcap", std::process::id()));
    let mut runs = Vec::new();
    for _ in 0..3 {
        let (mut steps, mut cpu, mut wall) = (0u64, 0.0, 0.0);
        while wall < 0.5 {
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
            // Freeing the last episode's file is the file system's work, not
            // recording's (`File::create` would truncate it inside the timing).
            let _ = std::fs::remove_file(&path);
            let c0 = cpu_ns();
            let t0 = Instant::now();
            let n = match record {
                None => episode(&mut sim, w.as_mut(), &b, &mut NoObserver),
                Some(encoding) => {
                    let options = Options {
                        encoding,
                        ..Options::default()
                    };
                    let mut rec = RunRecorder::create(&path, &plan, w.as_ref(), "", 1, options)
                        .expect("trace");
                    let n = episode(&mut sim, w.as_mut(), &b, &mut rec);
                    rec.finish().expect("trace finished");
                    n
                }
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
    let _ = std::fs::remove_file(&path);
    // The median by wall when recording: the writer thread's work shows there.
    if record.is_some() {
        runs.sort_by(|a, b| a.1.total_cmp(&b.1));
    } else {
        runs.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    runs[1]
}

/// Steps of one episode (200 s of catching): a run as `dfc run` makes one, so a
/// recorded episode's file creation and summary weigh as they do there.
const EPISODE: u64 = 10_000;

fn episode(sim: &mut Simulation, w: &mut dyn World, b: &Binding, obs: &mut dyn Observer) -> u64 {
    match run_lockstep(sim, w, b, EPISODE, obs) {
        Ok(s) => s.steps,
        Err(f) => f.summary.steps,
    }
}
