//! `dfc cora simulate|scan|status|home|halt --can …`: the CoRA lab tools.
//!
//! - `simulate --can slcan:pty [--faults F]` serves simulated PowerCube modules over
//!   SLCAN on a new pseudo-terminal (its path is printed), so any SLCAN master can
//!   talk to them; `--can slcan:/dev/ttyX` serves on a serial device instead.
//! - `scan` lists the modules that answer; `status` prints each of the robot's
//!   modules' state and position; `home` runs the whole start-up (scan, reset,
//!   home, limits) and halts; `halt` sends the broadcast halt.
//!
//! Also `--robot cora` (the default) or a robot file's path. Exit codes: 0 done, 1
//! the arm or the bus reported a fault, 2 usage or I/O error.
//!
//! With `--can sim` each of scan, status, home and halt makes simulated modules of
//! its own, fresh at power-on (not homed), that end with it: `status` after `home`
//! sees a new simulation, and says so. Modules that keep their state between
//! commands are `simulate`'s: it serves one simulation for as long as it runs, and
//! every command given its pseudo-terminal (`--can slcan:/dev/pts/N`) talks to it.

use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use dfc::robot::can::CanSpec;
use dfc::robot::can::slcan::SlcanAdapter;
use dfc::robot::clock::WallClock;
use dfc::robot::description::Robot;
use dfc::robot::link::Link;
use dfc::robot::sim::{SimModules, parse_faults, serve};
use dfc::robot::world::{Connection, connect};

/// What to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum Action {
    /// Serve simulated modules over SLCAN (a pseudo-terminal or serial device).
    Simulate,
    /// List the module addresses that answer.
    Scan,
    /// Print every robot module's state and position.
    Status,
    /// Start up the arm (scan, reset, home, limits), then halt it.
    Home,
    /// Broadcast the halt.
    Halt,
}

/// Arguments of `dfc cora`.
#[derive(Debug, Clone, clap::Args)]
pub(crate) struct CoraArgs {
    /// What to do.
    #[arg(value_enum)]
    pub(crate) action: Action,
    /// The bus: sim, socketcan:IFACE, slcan:DEVICE, or (simulate) slcan:pty.
    /// `sim` makes simulated modules for this command alone — fresh at
    /// power-on (not homed) and gone when it ends, so `status` after `home`
    /// sees new ones. For modules that keep their state, run `dfc cora simulate
    /// --can slcan:pty` and give every command the pty it prints
    /// (`--can slcan:/dev/pts/N`): the simulation lives as long as it runs.
    #[arg(long, value_name = "SPEC", default_value = "sim")]
    pub(crate) can: String,
    /// Robot file, or `cora` for the shipped robots/cora.toml.
    #[arg(long, value_name = "ROBOT", default_value = "cora")]
    pub(crate) robot: String,
    /// Faults of the simulated modules: a TOML file, or MODULE:KIND[@S|#N],…
    #[arg(long, value_name = "F")]
    pub(crate) faults: Option<String>,
    /// simulate: stop after this many seconds (default: until interrupted).
    #[arg(long, value_name = "S")]
    pub(crate) seconds: Option<f64>,
}

/// Run `dfc cora`.
pub(crate) fn run(a: &CoraArgs) -> ExitCode {
    match go(a) {
        Ok(()) => ExitCode::SUCCESS,
        Err((code, msg)) => {
            eprintln!("error: {msg}");
            ExitCode::from(code)
        }
    }
}

fn go(a: &CoraArgs) -> Result<(), (u8, String)> {
    let usage = |m: String| (2u8, m);
    let robot = Robot::open(&a.robot).map_err(usage)?;
    let spec = CanSpec::parse(&a.can).map_err(usage)?;
    let faults = match &a.faults {
        Some(f) => parse_faults(f).map_err(usage)?,
        None => Vec::new(),
    };
    if let Some(s) = a.seconds
        && !(s.is_finite() && s >= 0.0)
    {
        return Err(usage(format!(
            "--seconds {s}: give a finite, non-negative number of seconds (leave it out to serve until interrupted)"
        )));
    }
    if a.action == Action::Simulate {
        return simulate(&robot, &spec, &faults, a.seconds);
    }
    if a.action == Action::Halt && spec != CanSpec::Sim {
        return halt(&robot, &spec);
    }
    let conn = Connection {
        can: spec,
        faults,
        realtime: true,
    };
    let fresh = conn.can == CanSpec::Sim;
    if fresh {
        println!("{FRESH}");
    }
    let bus = connect(&robot, &conn).map_err(usage)?;
    let mut link = Link::new(bus.transport, bus.clock, robot.clone(), 0.02);
    let fault = |e: dfc::robot::link::LinkError| (1u8, e.to_string());
    match a.action {
        Action::Scan => {
            let found = link.scan().map_err(fault)?;
            for id in &found {
                let joint = robot.joints.iter().position(|j| j.module.get() == *id);
                match joint {
                    Some(i) => println!("module {id}: joint {i} ({})", robot.joints[i].name),
                    None => println!("module {id}: not in {}", robot.path),
                }
            }
            let missing: Vec<String> = robot
                .joints
                .iter()
                .filter(|j| !found.contains(&j.module.get()))
                .map(|j| j.module.to_string())
                .collect();
            if !missing.is_empty() {
                return Err((1, format!("modules not on the bus: {}", missing.join(", "))));
            }
        }
        Action::Status => {
            let mut bad = false;
            for (i, j) in robot.joints.iter().enumerate() {
                match (link.module_state(j.module), link.module_position(j.module)) {
                    (Ok(s), Ok(p)) => {
                        let homed = if s.has(dfc::robot::powercube::CubeState::HOME_OK) {
                            ""
                        } else {
                            "not homed, "
                        };
                        println!(
                            "joint {i} ({}, module {}): {p:.4} rad, {homed}CubeState {s}",
                            j.name, j.module
                        );
                        bad |= s.0 & dfc::robot::powercube::CubeState::FAULTS != 0;
                    }
                    (Err(e), _) | (_, Err(e)) => {
                        println!("joint {i} ({}, module {}): {}", j.name, j.module, e.cause);
                        bad = true;
                    }
                }
            }
            if bad {
                return Err((1, "a module is in error or does not answer".into()));
            }
        }
        Action::Home => {
            let s = link.startup().map_err(fault)?;
            println!(
                "{} modules homed and checked in {:.2} s (positions {:?} rad); halted",
                s.found.len() - s.others.len(),
                s.seconds,
                s.positions.map(|q| (q * 1e4).round() / 1e4)
            );
            link.finish();
            if fresh {
                println!(
                    "(that simulation ended with this command: `dfc cora status --can sim` starts a fresh one; `dfc cora simulate` keeps one)"
                );
            }
        }
        Action::Halt => {
            link.halt_all();
            println!("sent the broadcast halt 0x100 [02]");
        }
        Action::Simulate => {}
    }
    Ok(())
}

/// What every `--can sim` lab command says first.
const FRESH: &str = "--can sim: a fresh simulation, made for this command alone (modules at power-on, not homed; it ends with the command). For modules that keep their state between commands, run `dfc cora simulate --can slcan:pty` and give each command the pty it prints (--can slcan:/dev/pts/N).";

/// `dfc cora halt` on a real bus: the broadcast halt is the first thing written,
/// before the adapter is drained or configured, and is sent again once the
/// channel is open. Every wait on the way has a deadline.
fn halt(robot: &Robot, spec: &CanSpec) -> Result<(), (u8, String)> {
    use dfc::robot::powercube::{Broadcast, Message, encode};
    let frame = encode(&Message::Broadcast(Broadcast::HaltAll));
    let t = dfc::robot::can::open_sending_first(spec, robot.bitrate, &[frame]).map_err(|e| {
        (
            1u8,
            format!("{e}; the broadcast halt 0x100 [02] was written first, but the bus could not be opened after it: check that the arm stopped"),
        )
    })?;
    let mut link = Link::new(t, Arc::new(WallClock::new()), robot.clone(), 0.02);
    link.send_halt().map_err(|e| (1u8, e.to_string()))?;
    println!("sent the broadcast halt 0x100 [02] (first, and again with the channel open)");
    Ok(())
}

fn simulate(
    robot: &Robot,
    spec: &CanSpec,
    faults: &[dfc::robot::sim::Fault],
    seconds: Option<f64>,
) -> Result<(), (u8, String)> {
    let io = |e: dfc::robot::can::TransportError| (2u8, e.to_string());
    let mut port = match spec {
        CanSpec::SlcanPty => {
            let (a, path) = SlcanAdapter::on_new_pty().map_err(io)?;
            println!("{}", path.display());
            a
        }
        CanSpec::Slcan(dev) => SlcanAdapter::on_device(dev).map_err(io)?,
        other => {
            return Err((
                2,
                format!("simulate serves SLCAN: give --can slcan:pty or slcan:DEVICE, not {other}"),
            ));
        }
    };
    use std::io::Write as _;
    let _ = std::io::stdout().flush();
    let mut modules = SimModules::for_robot(robot)
        .with_faults(faults)
        .map_err(|m| (2, m))?;
    eprintln!(
        "serving {} simulated PowerCube modules ({}) over SLCAN; Ctrl-C ends",
        robot.joints.len(),
        robot
            .joints
            .iter()
            .map(|j| j.module.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, stop.clone()).map_err(|e| (2, e.to_string()))?;
    }
    if let Some(s) = seconds {
        let stop = stop.clone();
        std::thread::spawn(move || {
            std::thread::sleep(std::time::Duration::from_secs_f64(s.max(0.0)));
            stop.store(true, std::sync::atomic::Ordering::Relaxed);
        });
    }
    let clock = WallClock::new();
    let mut show = |e: &dfc::robot::sim::SimEvent| {
        eprintln!("sim: {:.3} s module {}: {}", e.t, e.module, e.what);
    };
    let frames = serve(&mut port, &mut modules, &clock, &stop, Some(&mut show)).map_err(io)?;
    match port.dropped_writes() {
        0 => eprintln!("served {frames} frames"),
        n => eprintln!(
            "served {frames} frames; dropped {n} writes the master did not read within 200 ms"
        ),
    }
    Ok(())
}
