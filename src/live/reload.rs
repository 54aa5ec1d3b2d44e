//! The worker thread of a live run: it holds the expanded architecture and the
//! values set from the viewer, re-checks and re-lowers on every set and (with
//! `--watch`) on every saved edit of the architecture or its modules, builds the
//! new simulation and its binding, and hands them to the simulation's thread —
//! which takes them between two steps, carries its state over and acknowledges.
//! Everything slow (reading files, checking, lowering, building) happens here,
//! so the run never waits for it; one candidate is in flight at a time.
//!
//! Files are polled (every [`POLL`]); a change is acted on once the texts are
//! the same on two polls in a row, so a save caught half-written is not
//! reported as an error. An edit that does not check is printed once (and shown
//! in the viewer's problems list); the run goes on with the plan it has. It is
//! tried again quietly every second, since what it lacks may be a file the
//! running plan does not read (a module about to be created).
//!
//! Overrides and edits: a value set from the viewer stays in force across edits
//! of the file until the file's own value of that parameter changes — then the
//! file wins (said on stderr).

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, SyncSender};
use std::time::Duration;

use foxglove::websocket::{Parameter, SetParametersResponder, Status};

use super::server::{Board, parameter};
use crate::compile::Diagnostics;
use crate::compile::tune::{Expanded, Param, Tuned};
use crate::plan::{Plan, PortDecl};
use crate::runtime::Simulation;
use crate::runtime::bind::{Binding, bind_ports};

/// How often the architecture's files are read to look for edits.
pub(crate) const POLL: Duration = Duration::from_millis(100);

/// Polls between two quiet retries of an edit that did not check (1 s).
const RETRY_EVERY: u32 = 10;

/// Status id of the problems an edit that does not check leaves in the viewer.
const WATCH_STATUS: &str = "dfc-watch";

/// A request from the viewer, through the server's parameter handler.
pub(crate) enum Command {
    /// Set these values (`refused`: parameters whose value is not a number).
    Set {
        values: Vec<(String, f64)>,
        refused: Vec<String>,
        responder: SetParametersResponder,
    },
    /// Refuse a set of these parameters, saying `why` (the viewer's values are
    /// put back).
    Refuse {
        why: String,
        names: Vec<String>,
        responder: SetParametersResponder,
    },
}

/// Why a new plan was made.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Cause {
    /// Values set from the viewer: `(name, old, new)`.
    Set(Vec<(String, f64, f64)>),
    /// The files changed: the new sources' hash and the files that changed.
    Edit { hash: u64, changed: Vec<String> },
}

/// A new simulation for the simulation's thread to take.
pub(crate) struct Candidate {
    pub(crate) sim: Simulation,
    pub(crate) binding: Binding,
    pub(crate) plan: Plan,
    pub(crate) cause: Cause,
}

/// What the simulation's thread did with a candidate.
pub(crate) struct Applied {
    /// Time of the state the new plan continues from, s.
    pub(crate) t: f64,
    pub(crate) carried: crate::runtime::Carried,
}

/// What the worker needs to know of the run.
pub(crate) struct Config {
    pub(crate) path: PathBuf,
    /// The running plan's step, s (a plan of another `dt` is refused: the world
    /// and the step count go on at this one).
    pub(crate) dt: f64,
    pub(crate) seed: u64,
    pub(crate) world: String,
    pub(crate) sensors: Vec<PortDecl>,
    pub(crate) motors: Vec<PortDecl>,
    pub(crate) arrays: Vec<crate::plan::ArrayPortDecl>,
    pub(crate) watch: bool,
    pub(crate) server: Option<Arc<foxglove::WebSocketServerHandle>>,
    pub(crate) board: Board,
}

/// The ends of the channels the worker talks through.
pub(crate) struct Ends {
    pub(crate) commands: Receiver<Command>,
    pub(crate) to_sim: SyncSender<Candidate>,
    pub(crate) from_sim: Receiver<Applied>,
    /// Set when the run is over (the server's handler still holds a sender of
    /// commands, so their channel alone does not say it).
    pub(crate) stop: Arc<AtomicBool>,
}

/// The errors of `d`, one line each (code, message, hint): what the viewer shows.
pub(crate) fn short(d: &Diagnostics) -> String {
    d.items
        .iter()
        .filter(|x| x.is_error())
        .map(|x| match &x.hint {
            Some(h) => format!("{}: {} ({h})", x.code.as_str(), x.message),
            None => format!("{}: {}", x.code.as_str(), x.message),
        })
        .collect::<Vec<_>>()
        .join("\n")
}

struct Worker {
    cfg: Config,
    ends: Ends,
    ex: Expanded,
    overrides: BTreeMap<String, f64>,
    params: Vec<Param>,
    /// Texts of the last poll that differed from the running sources.
    seen: Option<Vec<Option<String>>>,
    /// Texts of the last edit that did not check and its diagnostics (reported
    /// once).
    bad: Option<(Vec<Option<String>>, String)>,
    /// Polls since `bad` was reported.
    retries: u32,
}

/// Start the worker on the architecture at `cfg.path`; it ends when the run
/// sets `ends.stop` or drops its ends of the channels.
pub(crate) fn spawn(cfg: Config, ends: Ends) -> Result<std::thread::JoinHandle<()>, String> {
    // The expansion is made on the worker's own thread, beside the files it
    // watches; the first result comes back to say whether the worker could start.
    let (ok_tx, ok_rx) = std::sync::mpsc::channel::<Result<(), String>>();
    let handle = std::thread::Builder::new()
        .name("dfc-live".into())
        .spawn(move || {
            let ex = match Expanded::from_file(&cfg.path) {
                Ok(ex) => ex,
                Err(d) => {
                    let _ = ok_tx.send(Err(d.render()));
                    return;
                }
            };
            let (tuned, d) = ex.check(None, &BTreeMap::new());
            let Some(tuned) = tuned else {
                let _ = ok_tx.send(Err(d.render()));
                return;
            };
            let mut w = Worker {
                cfg,
                ends,
                ex,
                overrides: BTreeMap::new(),
                params: tuned.params,
                seen: None,
                bad: None,
                retries: 0,
            };
            w.post_board();
            let _ = ok_tx.send(Ok(()));
            w.run();
        })
        .map_err(|e| format!("live: cannot start the worker thread: {e}"))?;
    match ok_rx.recv() {
        Ok(Ok(())) => Ok(handle),
        Ok(Err(e)) => Err(e),
        Err(_) => Err("live: the worker thread stopped at start".into()),
    }
}

impl Worker {
    fn run(&mut self) {
        while !self.ends.stop.load(Ordering::Relaxed) {
            match self.ends.commands.recv_timeout(POLL) {
                Ok(Command::Set {
                    values,
                    refused,
                    responder,
                }) => {
                    if !self.set(values, refused, responder) {
                        return;
                    }
                }
                Ok(Command::Refuse {
                    why,
                    names,
                    responder,
                }) => {
                    self.refuse(&why);
                    let now: Vec<Parameter> = names
                        .iter()
                        .filter_map(|n| self.value(n).map(|v| parameter(n, v)))
                        .collect();
                    if let Some(h) = &self.cfg.server {
                        h.publish_parameter_values(now.clone());
                    }
                    responder.respond(now);
                }
                Err(RecvTimeoutError::Timeout) => {
                    if self.cfg.watch && !self.poll() {
                        return;
                    }
                }
                Err(RecvTimeoutError::Disconnected) => return,
            }
        }
    }

    /// The board the viewer reads, from `params`.
    fn post_board(&self) {
        if let Ok(mut b) = self.cfg.board.lock() {
            *b = self
                .params
                .iter()
                .map(|p| parameter(&p.name, p.value))
                .collect();
        }
    }

    fn value(&self, name: &str) -> Option<f64> {
        self.params.iter().find(|p| p.name == name).map(|p| p.value)
    }

    fn status(&self, s: Status) {
        if let Some(h) = &self.cfg.server {
            h.publish_status(s);
        }
    }

    /// Build the candidate's simulation and binding; the error says why not.
    fn build(&self, tuned: &Tuned) -> Result<(Simulation, Binding), String> {
        let plan = &tuned.compiled.plan;
        if plan.dt != self.cfg.dt {
            return Err(format!(
                "dt changed from {} s to {} s: a running simulation keeps its step; restart the run for another dt",
                self.cfg.dt, plan.dt
            ));
        }
        let binding = bind_ports(
            plan,
            &self.cfg.world,
            &self.cfg.sensors,
            &self.cfg.motors,
            &self.cfg.arrays,
        )
        .map_err(|e| e.to_string())?;
        let sim = Simulation::new(plan, self.cfg.seed).map_err(|e| e.to_string())?;
        Ok((sim, binding))
    }

    /// Hand `c` over and wait until the run has taken it (`None`: the run is
    /// over).
    fn submit(&self, c: Candidate) -> Option<Applied> {
        self.ends.to_sim.send(c).ok()?;
        self.ends.from_sim.recv().ok()
    }

    /// Apply a set from the viewer; `false` when the run is over.
    fn set(
        &mut self,
        values: Vec<(String, f64)>,
        refused: Vec<String>,
        responder: SetParametersResponder,
    ) -> bool {
        let mut problems: Vec<String> = refused
            .iter()
            .map(|n| format!("{n}: only numbers can be set"))
            .collect();
        let mut valid = Vec::new();
        for (name, v) in values {
            match self.value(&name) {
                Some(old) => valid.push((name, old, v)),
                None => problems.push(format!("{name}: no such parameter")),
            }
        }
        let current = |w: &Worker, names: &mut dyn Iterator<Item = &String>| -> Vec<Parameter> {
            names
                .filter_map(|n| w.value(n).map(|v| parameter(n, v)))
                .collect()
        };
        if valid.is_empty() {
            self.refuse(&problems.join("\n"));
            responder.respond(Vec::new());
            return true;
        }
        // Values the plan already has change nothing: no swap, no event.
        if valid.iter().all(|(_, old, new)| old == new) {
            if !problems.is_empty() {
                self.refuse(&problems.join("\n"));
            }
            responder.respond(current(self, &mut valid.iter().map(|v| &v.0)));
            return true;
        }
        let mut next = self.overrides.clone();
        for (name, _, v) in &valid {
            next.insert(name.clone(), *v);
        }
        let (tuned, diags) = self.ex.check(None, &next);
        let built = match tuned {
            None => Err(short(&diags)),
            Some(t) => self.build(&t).map(|b| (t, b)),
        };
        let (tuned, (sim, binding)) = match built {
            Ok(x) => x,
            Err(e) => {
                problems.push(e);
                self.refuse(&problems.join("\n"));
                // The viewer may already show the refused value: put it back.
                let now = current(self, &mut valid.iter().map(|v| &v.0));
                if let Some(h) = &self.cfg.server {
                    h.publish_parameter_values(now.clone());
                }
                responder.respond(now);
                return true;
            }
        };
        let cand = Candidate {
            sim,
            binding,
            plan: tuned.compiled.plan,
            cause: Cause::Set(valid.clone()),
        };
        let Some(applied) = self.submit(cand) else {
            responder.respond(Vec::new());
            return false;
        };
        // Values equal to the file's are no longer overrides.
        next.retain(|name, v| {
            tuned
                .params
                .iter()
                .find(|p| &p.name == name)
                .is_some_and(|p| p.file_value != *v)
        });
        self.overrides = next;
        self.params = tuned.params;
        self.post_board();
        for (name, old, new) in &valid {
            eprintln!("live: t = {:.3} s: {name} = {new} (was {old})", applied.t);
        }
        let now = current(self, &mut valid.iter().map(|v| &v.0));
        if let Some(h) = &self.cfg.server {
            h.publish_parameter_values(now.clone());
        }
        if !problems.is_empty() {
            self.refuse(&problems.join("\n"));
        }
        responder.respond(now);
        true
    }

    /// Say on stderr and in the viewer that a set was refused.
    fn refuse(&self, why: &str) {
        eprintln!("live: refused: {}", why.replace('\n', "\n  "));
        self.status(Status::error(format!("dfc refused the value: {why}")));
    }

    /// The current texts of the running plan's files (`None`: unreadable).
    fn disk(&self) -> Vec<Option<String>> {
        self.ex
            .sources()
            .iter()
            .map(|s| {
                crate::files::read_text(
                    std::path::Path::new(&s.path),
                    crate::files::MAX_TEXT_BYTES,
                    "watched files",
                )
                .ok()
            })
            .collect()
    }

    /// Look for an edit and act on it; `false` when the run is over.
    fn poll(&mut self) -> bool {
        let disk = self.disk();
        let running = self.ex.sources();
        let changed: Vec<String> = running
            .iter()
            .zip(&disk)
            .filter(|(s, d)| d.as_deref() != Some(s.text.as_str()))
            .map(|(s, _)| s.path.clone())
            .collect();
        if changed.is_empty() {
            self.seen = None;
            return true;
        }
        // Act once the texts have held still for a poll.
        if self.seen.as_ref() != Some(&disk) {
            self.seen = Some(disk);
            return true;
        }
        // The same bad texts: tried again now and then, quietly, since what
        // they lack may be a file the running plan does not read (a module
        // about to be created).
        if let Some((texts, _)) = &self.bad
            && texts == &disk
        {
            self.retries += 1;
            if !self.retries.is_multiple_of(RETRY_EVERY) {
                return true;
            }
        }
        match self.reload(&changed) {
            Ok(true) => {
                self.bad = None;
                true
            }
            Ok(false) => false,
            Err(e)
                if self
                    .bad
                    .as_ref()
                    .is_some_and(|(t, old)| t == &disk && old == &e) =>
            {
                true
            }
            Err(e) => {
                eprintln!(
                    "watch: {} does not check; the run goes on with the previous plan:\n{e}",
                    changed.join(", ")
                );
                self.status(
                    Status::error(format!(
                        "{} does not check; the run goes on with the previous plan: {}",
                        changed.join(", "),
                        e.lines().next().unwrap_or("")
                    ))
                    .with_id(WATCH_STATUS),
                );
                self.bad = Some((disk, e));
                self.retries = 0;
                true
            }
        }
    }

    /// Compile the files anew and hand the plan over: `Ok(false)` when the run is
    /// over, `Err` with the rendered diagnostics when the edit does not check.
    fn reload(&mut self, changed: &[String]) -> Result<bool, String> {
        let ex = Expanded::from_file(&self.cfg.path).map_err(|d| d.render())?;
        let (mut tuned, mut diags) = ex.check(None, &self.overrides);
        // An override gives way where the file's own value changed.
        let mut overrides = self.overrides.clone();
        if let Some(t) = &tuned {
            let before: BTreeMap<&str, f64> = self
                .params
                .iter()
                .map(|p| (p.name.as_str(), p.file_value))
                .collect();
            let mut dropped = Vec::new();
            for p in &t.params {
                if overrides.contains_key(&p.name)
                    && before.get(p.name.as_str()) != Some(&p.file_value)
                {
                    overrides.remove(&p.name);
                    dropped.push(p.name.clone());
                }
            }
            for u in &t.unknown {
                overrides.remove(u);
                dropped.push(u.clone());
            }
            if !dropped.is_empty() {
                eprintln!(
                    "watch: the file now decides {} (the viewer's value is dropped)",
                    dropped.join(", ")
                );
                (tuned, diags) = ex.check(None, &overrides);
            }
        }
        let Some(tuned) = tuned else {
            return Err(diags.render());
        };
        let (sim, binding) = self.build(&tuned)?;
        let plan = tuned.compiled.plan;
        let hash = plan.source_hash();
        let cand = Candidate {
            sim,
            binding,
            plan,
            cause: Cause::Edit {
                hash,
                changed: changed.to_vec(),
            },
        };
        let Some(applied) = self.submit(cand) else {
            return Ok(false);
        };
        let c = applied.carried;
        eprintln!(
            "watch: t = {:.3} s: {} changed; running the new plan (source hash {hash:016x}; {} element{} carried over, {} new, {} gone)",
            applied.t,
            changed.join(", "),
            c.carried,
            if c.carried == 1 { "" } else { "s" },
            c.fresh,
            c.dropped
        );
        if let Some(h) = &self.cfg.server {
            h.remove_status(vec![WATCH_STATUS.to_string()]);
        }
        self.ex = ex;
        self.overrides = overrides;
        self.params = tuned.params;
        self.post_board();
        if let Some(h) = &self.cfg.server {
            h.publish_parameter_values(
                self.params
                    .iter()
                    .map(|p| parameter(&p.name, p.value))
                    .collect(),
            );
        }
        Ok(true)
    }
}

/// The channels between the run and its worker: the run's ends and the worker's.
pub(crate) fn channels() -> (Sender<Command>, Receiver<Candidate>, Sender<Applied>, Ends) {
    let (cmd_tx, cmd_rx) = std::sync::mpsc::channel();
    let (cand_tx, cand_rx) = std::sync::mpsc::sync_channel(1);
    let (ack_tx, ack_rx) = std::sync::mpsc::channel();
    (
        cmd_tx,
        cand_rx,
        ack_tx,
        Ends {
            commands: cmd_rx,
            to_sim: cand_tx,
            from_sim: ack_rx,
            stop: Arc::new(AtomicBool::new(false)),
        },
    )
}
