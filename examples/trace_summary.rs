//! Read a trace with the library API and summarise it: what it says about its
//! run, when each node first turns on, where field peaks formed, and the
//! world's events.
//!
//! `cargo run --example trace_summary -- run.mcap`

use std::process::ExitCode;

use dfc::trace::events::{EventOptions, extract};
use dfc::trace::{Group, Trace};

fn main() -> ExitCode {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: trace_summary TRACE.mcap");
        return ExitCode::from(2);
    };
    let trace = match Trace::open(path.as_ref()) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if let Some(info) = trace.truncated() {
        println!("note: {info}");
    }
    let m = &trace.metadata;
    println!(
        "{} (sources {:016x}), world {}, scenario {}, dt = {} s, seed {:?}",
        m.architecture, m.source_hash, m.world, m.scenario, m.dt, m.seed
    );
    let (t0, t1) = trace
        .channels
        .iter()
        .flat_map(|c| c.times.first().into_iter().chain(c.times.last()))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &t| {
            (a.min(t), b.max(t))
        });
    println!(
        "{} channels from t = {t0:.3} s to {t1:.3} s",
        trace.channels.len()
    );

    let events = extract(&trace, &EventOptions::default());
    println!("\nfirst time each node turns on:");
    for ch in trace
        .channels
        .iter()
        .filter(|c| c.spec.group == Group::NODE)
    {
        let first = events
            .iter()
            .find(|e| e.source == ch.spec.name && e.name == "on");
        match first {
            Some(e) => println!("  {:<24} {:>8.3} s", ch.spec.name, e.t),
            None => println!("  {:<24}    never", ch.spec.name),
        }
    }
    println!("\nfield peaks formed:");
    for e in events.iter().filter(|e| e.name == "peak") {
        println!(
            "  {:<24} {:>8.3} s  at {:.3}",
            e.source,
            e.t,
            e.at.unwrap_or(f64::NAN)
        );
    }
    println!("\nworld events:");
    for e in &trace.events {
        println!("  {:>8.3} s  {} {}", e.t, e.name, e.detail);
    }
    ExitCode::SUCCESS
}
