//! Scripted hitting on the inclined plane, no neural dynamics: the racket goes to the
//! predicted hitting point, hits with the stroke rule (4.20–4.24) and returns to the
//! base line. One line per hit, then `hits: N`.
//!
//! `cargo run --release --example scripted_hits -- --inclination 5 --seed 1`

use std::io::Write;
use std::process::ExitCode;

use clap::Parser;
use dfc::thesis::scripted_hitter as scripted;
use dfc::world::plane::{PlaneConfig, PlaneWorld};

#[derive(Parser)]
struct Args {
    /// Plane inclination, degrees (overrides the world file).
    #[arg(long)]
    inclination: Option<f64>,
    /// Seed of the launch and the camera noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Scenario name (worlds/plane/NAME.toml) or path.
    #[arg(long)]
    scenario: Option<String>,
    /// Longest simulated time, s.
    #[arg(long, default_value_t = 120.0)]
    seconds: f64,
    /// Physics sub-step rate, Hz (overrides the world file).
    #[arg(long)]
    rate_hz: Option<f64>,
    /// Plan step, s.
    #[arg(long, default_value_t = 0.02)]
    dt: f64,
}

fn main() -> ExitCode {
    let args = Args::parse();
    let run = || -> Result<usize, String> {
        let mut cfg =
            PlaneConfig::load(None, args.scenario.as_deref()).map_err(|e| e.to_string())?;
        if let Some(a) = args.inclination {
            cfg.plane.inclination_deg = a;
        }
        if let Some(r) = args.rate_hz {
            cfg.physics.rate_hz = r;
        }
        cfg.launch.relaunch = false;
        let mut world = PlaneWorld::new(cfg, args.seed).map_err(|e| e.to_string())?;
        let play =
            scripted::play(&mut world, args.dt, args.seconds, true).map_err(|e| e.to_string())?;
        let mut n = 0;
        let mut out = std::io::stdout().lock();
        for e in &play.events {
            // A closed stdout (`| head`) ends the listing, not the program.
            let written = match e.name() {
                "hit" => {
                    n += 1;
                    writeln!(out, "hit {n:3} t={:7.3} s {}", e.t, e.detail())
                }
                "launched" | "lost" => {
                    writeln!(out, "{:>7} t={:7.3} s {}", e.name(), e.t, e.detail())
                }
                _ => Ok(()),
            };
            if written.is_err() {
                break;
            }
        }
        Ok(play.hits().count())
    };
    match run() {
        Ok(n) => {
            let _ = writeln!(std::io::stdout(), "hits: {n}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
