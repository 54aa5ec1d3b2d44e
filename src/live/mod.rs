//! Live runs: watch a run in Foxglove while it runs, tune its parameters there,
//! and edit the architecture under it (`dfc run … --live [ADDR] --watch`).
//!
//! ```text
//!            ┌───────── worker thread (reload) ─────────┐
//! viewer ──▶ │ set ─┐                                    │
//! files  ──▶ │ poll ┴▶ check + lower + bind + build ──▶ candidate ─┐
//!            └───────────────────────────────────────────┘          │
//! simulation thread:  step ─▶ publish (server) ─▶ … ─▶ replace ◀────┘ (between steps)
//! ```
//!
//! Data flows one way. The simulation thread only publishes (the SDK queues
//! per client and drops the oldest message when a client falls behind) and,
//! between two steps, takes a finished candidate — a new simulation whose state
//! it carries over ([`Simulation::carry_over`]) — without ever waiting: the
//! worker does the reading, checking, lowering and building. A set from the
//! viewer and a saved edit take the same path, so a value set from the viewer is
//! checked by the rules a value in the file meets, with the same diagnostics
//! (`compile::tune`).
//!
//! Every swap is an event (`source` = `live`): `parameter-set` with the old and
//! new value, `architecture-swapped` with the new sources' hash; `dfc run --out`
//! records them on the trace's `events` channel, so `dfc events` lists them and
//! `dfc diff` reports where two runs' architectures changed.
//!
//! Why the official `foxglove` crate: it is the protocol's reference
//! implementation (subprotocol negotiation, advertisements, subscriptions,
//! parameters, per-client queues), maintained with the viewer; only its
//! `websocket` feature is enabled.

mod gate;
mod reload;
mod server;

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, TryRecvError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::plan::Plan;
use crate::runtime::Simulation;
use crate::runtime::driver::Replacement;
use crate::world::{World, WorldEvent};

pub use server::MIN_INTERVAL;

/// The `source` of the events a live run adds to the trace.
pub const EVENT_SOURCE: &str = crate::trace::LIVE_SOURCE;

/// What `dfc run` asked for.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LiveOptions {
    /// Serve on this `HOST:PORT` (`None`: no server).
    pub addr: Option<String>,
    /// Pace the run at this many simulated seconds per wall-clock second.
    pub rate: Option<f64>,
    /// Watch the architecture's files and swap plans on a good edit.
    pub watch: bool,
    /// The run's noise seed (new simulations are built with it).
    pub seed: u64,
    /// Who may connect and what they may do.
    pub access: Access,
}

/// Access to a live run's server (docs/live.md, "Access").
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Access {
    /// Browser origins allowed besides Foxglove's own (`--live-origin`).
    pub origins: Vec<String>,
    /// Refuse every parameter set (`--live-read-only`).
    pub read_only: bool,
}

/// An event of the live run, for the trace.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveEvent {
    /// Time of the state the new plan continues from, s.
    pub t: f64,
    /// `parameter-set` or `architecture-swapped`.
    pub name: String,
    /// What changed.
    pub detail: String,
}

/// A swap the run takes: the replacement for the driver, the new plan (for the
/// trace recorder to follow) and its events.
#[derive(Debug)]
pub struct Swap {
    /// The simulation (state carried over) and binding to continue with.
    pub replacement: Replacement,
    /// The plan it runs.
    pub plan: Plan,
    /// What happened, for the trace.
    pub events: Vec<LiveEvent>,
}

/// Paces a run at `rate` simulated seconds per wall-clock second.
struct Pace {
    rate: f64,
    start: Option<(Instant, f64)>,
}

impl Pace {
    fn wait(&mut self, t: f64) {
        let (start, t0) = *self.start.get_or_insert_with(|| (Instant::now(), t));
        let due = start + Duration::from_secs_f64(((t - t0) / self.rate).max(0.0));
        let now = Instant::now();
        if due > now {
            std::thread::sleep(due - now);
        }
    }
}

/// A live run: the server (with `--live`), the worker (parameters and
/// `--watch`), the pace (`--live-rate`).
pub struct Session {
    server: Option<server::Server>,
    candidates: Option<Receiver<reload::Candidate>>,
    applied: Option<Sender<reload::Applied>>,
    commands: Option<Sender<reload::Command>>,
    worker: Option<std::thread::JoinHandle<()>>,
    pace: Option<Pace>,
    /// Publish the next step whatever the rate (the first after a swap).
    force: bool,
    /// The world's ground-truth names (channels `world.NAME`).
    truth: Vec<&'static str>,
    /// Tells the worker the run is over.
    stop: Arc<AtomicBool>,
}

impl Session {
    /// Start serving and watching `plan`, compiled from `path`, run against
    /// `world`.
    pub fn start(
        path: &Path,
        plan: &Plan,
        world: &dyn World,
        options: &LiveOptions,
    ) -> Result<Session, String> {
        if let Some(r) = options.rate
            && !(r.is_finite() && r > 0.0)
        {
            return Err(format!(
                "--live-rate must be a positive number (simulated seconds per second), got {r}"
            ));
        }
        let (cmd_tx, cand_rx, ack_tx, ends) = reload::channels();
        let stop = Arc::clone(&ends.stop);
        let board = Arc::new(Mutex::new(Vec::new()));
        let server = match &options.addr {
            Some(a) => Some(server::Server::start(
                a,
                &options.access,
                plan,
                world,
                Arc::clone(&board),
                cmd_tx.clone(),
            )?),
            None => None,
        };
        let worker = if server.is_some() || options.watch {
            let cfg = reload::Config {
                path: path.to_path_buf(),
                dt: plan.dt,
                seed: options.seed,
                world: world.name().to_string(),
                sensors: world.sensors().to_vec(),
                motors: world.motors().to_vec(),
                arrays: world.arrays().to_vec(),
                watch: options.watch,
                server: server.as_ref().and_then(|s| s.handle()),
                board,
            };
            Some(reload::spawn(cfg, ends)?)
        } else {
            None
        };
        Ok(Session {
            server,
            candidates: Some(cand_rx),
            applied: Some(ack_tx),
            commands: Some(cmd_tx),
            worker,
            pace: options.rate.map(|rate| Pace { rate, start: None }),
            force: true,
            truth: world.truth_names(),
            stop,
        })
    }

    /// `ws://HOST:PORT` of the server, when there is one.
    pub fn url(&self) -> Option<&str> {
        self.server.as_ref().map(|s| s.url())
    }

    /// After every step: publish, then wait for the pace.
    pub fn on_step(&mut self, sim: &Simulation, world: &dyn World) {
        if let Some(s) = &mut self.server {
            s.publish(sim, world, self.force);
            self.force = false;
        }
        if let Some(p) = &mut self.pace {
            p.wait(sim.time());
        }
    }

    /// The world's events, to the viewer.
    pub fn on_events(&mut self, events: &[WorldEvent]) {
        if let Some(s) = &mut self.server {
            for e in events {
                let data = serde_json::to_string(&e.kind).unwrap_or_default();
                s.event(e.t, "world", e.name(), &e.detail(), &data);
            }
        }
    }

    /// Between two steps: the new simulation, when the worker has one ready.
    pub fn replace(&mut self, sim: &Simulation) -> Option<Swap> {
        let rx = self.candidates.as_ref()?;
        let cand = match rx.try_recv() {
            Ok(c) => c,
            Err(TryRecvError::Empty) => return None,
            Err(TryRecvError::Disconnected) => {
                self.candidates = None;
                return None;
            }
        };
        let reload::Candidate {
            sim: mut next,
            binding,
            plan,
            cause,
        } = cand;
        let carried = next.carry_over(sim);
        let t = sim.time();
        if let Some(tx) = &self.applied {
            let _ = tx.send(reload::Applied { t, carried });
        }
        let events: Vec<LiveEvent> = match cause {
            reload::Cause::Set(changes) => changes
                .into_iter()
                .map(|(name, old, new)| LiveEvent {
                    t,
                    name: "parameter-set".into(),
                    detail: format!("{name}: {old} -> {new}"),
                })
                .collect(),
            reload::Cause::Edit { hash, changed } => vec![LiveEvent {
                t,
                name: "architecture-swapped".into(),
                detail: format!(
                    "source hash {hash:016x} ({} changed; {} carried over, {} new, {} gone)",
                    changed.join(", "),
                    carried.carried,
                    carried.fresh,
                    carried.dropped
                ),
            }],
        };
        if let Some(s) = &mut self.server {
            if let Err(e) = s.relayout(&plan, &self.truth) {
                eprintln!("{e}");
            }
            for e in &events {
                s.event(e.t, EVENT_SOURCE, &e.name, &e.detail, "");
            }
        }
        self.force = true;
        Some(Swap {
            replacement: Replacement { sim: next, binding },
            plan,
            events,
        })
    }
}

impl Drop for Session {
    fn drop(&mut self) {
        // Closing the channels ends the worker (it may be waiting for an
        // acknowledgement or a command); then the server can stop.
        self.stop.store(true, Ordering::Relaxed);
        self.candidates = None;
        self.applied = None;
        self.commands = None;
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
        self.server = None;
    }
}
