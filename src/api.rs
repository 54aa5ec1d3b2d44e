//! The library in five calls, for programs that embed dfc (the Python package
//! `python/` is one): [`check`], [`compile`], [`run`], [`read`] / [`save`] and
//! [`campaign`], each with a typed error ([`Error`], [`RunFailed`]).
//!
//! Nothing here is a second implementation: each call strings together the
//! stages `dfc`'s subcommands use — `compile::check_file` and
//! `compile::tune::Expanded::check` (the compile of `--live`, so `set` meets
//! the file's rules), `world::registry`, `runtime::bind`,
//! `runtime::driver::run_lockstep`, the trace's channels
//! (`trace::ChannelSpec::for_plan`), reader, writer and event extraction, and
//! `campaign::run`. A run is recorded into memory ([`Recorded`], the same
//! [`Trace`] that [`read`] gives for a file) rather than to MCAP; [`save`]
//! writes one as `dfc run --out` would.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use crate::campaign::results::{End, Sequence};
use crate::campaign::sequence::{Controller, Setup, SetupError, campaign_world};
use crate::campaign::stats::{Summary, summarize};
use crate::compile::tune::{Expanded, Param};
use crate::diag::{Code, Diagnostic, Diagnostics, Severity};
use crate::plan::Plan;
use crate::runtime::Simulation;
use crate::runtime::bind::{BindError, Binding, bind};
use crate::runtime::driver::{Observer, RunError, RunSummary, run_lockstep};
use crate::trace::{
    ChannelData, ChannelSource, ChannelSpec, Encoding, Event, Metadata, Options, Recorder,
    Selector, TraceError,
};
use crate::world::registry::{self, WorldArgs};
use crate::world::{World, WorldError, WorldEvent};

pub use crate::trace::Trace;

/// Simulated seconds of a run when neither the caller nor the world's scenario
/// says (as `dfc run`).
pub const DEFAULT_DURATION: f64 = 10.0;

/// Why a call failed before anything ran.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The architecture does not check: every diagnostic, rendered as `dfc
    /// check` prints them.
    #[error("{}", .0.render().trim_end())]
    Check(Diagnostics),
    /// An argument that cannot be used (a duration that is not positive, a
    /// campaign on another world than the plane).
    #[error("{0}")]
    Invalid(String),
    /// The world could not be opened (an unknown world or scenario, a bad world
    /// file).
    #[error(transparent)]
    World(#[from] WorldError),
    /// The architecture's ports do not fit the world's.
    #[error(transparent)]
    Bind(#[from] BindError),
    /// A trace could not be read or written.
    #[error(transparent)]
    Trace(#[from] TraceError),
}

/// A run that stopped before its end, with what it recorded until then.
#[derive(Debug, thiserror::Error)]
#[error("{error}")]
pub struct RunFailed {
    /// Why it stopped.
    pub error: RunError,
    /// The steps taken until then, recorded.
    pub recorded: Box<Recorded>,
}

impl RunFailed {
    /// The step the run stopped in (the first is 0).
    pub fn step(&self) -> u64 {
        self.recorded.summary.steps
    }
}

/// One diagnostic, flattened for a caller that has no use for spans: where its
/// primary label points, as `dfc check --format json` writes it.
#[derive(Debug, Clone, PartialEq)]
pub struct Diag {
    /// `error` or `warning`.
    pub severity: &'static str,
    /// The stable code, `dfc::unknown-element`.
    pub code: &'static str,
    /// What is wrong.
    pub message: String,
    /// The file of the primary label (absent for problems with no place, such as
    /// an unreadable file).
    pub file: Option<String>,
    /// 1-based line of the primary label.
    pub line: Option<usize>,
    /// 1-based column of the primary label.
    pub column: Option<usize>,
    /// The primary label's own words.
    pub label: Option<String>,
    /// How to fix it.
    pub hint: Option<String>,
    /// Other places that matter, each `(file, line, column, message)`.
    pub related: Vec<(String, usize, usize, String)>,
}

/// The diagnostics of `d`, flattened, in source order.
pub fn diags(d: &Diagnostics) -> Vec<Diag> {
    let at = |l: &crate::diag::Label| {
        let (line, column) = d.sources.line_col(l.file, l.span.start);
        (d.sources.path(l.file).to_owned(), line, column)
    };
    d.items
        .iter()
        .map(|x: &Diagnostic| {
            let primary = x.primary.as_ref().map(at);
            Diag {
                severity: match x.severity {
                    Severity::Error => "error",
                    Severity::Warning => "warning",
                },
                code: x.code.as_str(),
                message: x.message.clone(),
                file: primary.as_ref().map(|p| p.0.clone()),
                line: primary.as_ref().map(|p| p.1),
                column: primary.as_ref().map(|p| p.2),
                label: x.primary.as_ref().map(|l| l.message.clone()),
                hint: x.hint.clone(),
                related: x
                    .related
                    .iter()
                    .map(|l| {
                        let (f, line, col) = at(l);
                        (f, line, col, l.message.clone())
                    })
                    .collect(),
            }
        })
        .collect()
}

/// `dfc check FILE [--world NAME]`: every diagnostic of an architecture file (or
/// a robot description file), errors and warnings, in source order. An empty
/// list: clean. Errs only when `world` names no known world.
pub fn check(path: &Path, world: Option<&str>) -> Result<Vec<Diag>, Error> {
    if crate::robot::description::is_robot_file(path) {
        return Ok(diags(&crate::robot::description::check_file(path).1));
    }
    let ports = match world {
        None | Some("null") => None,
        Some(w) => Some(crate::world::ports_of(w)?),
    };
    let ports = ports.as_ref().map(|p| crate::compile::WorldPorts {
        name: &p.name,
        sensors: &p.sensors,
        motors: &p.motors,
        arrays: &p.arrays,
    });
    Ok(diags(&crate::compile::check_file(path, ports).1))
}

/// A compiled architecture: the plan, its tunable parameters (the names
/// Foxglove's Parameters panel shows in `dfc run --live`) and its warnings.
#[derive(Debug)]
pub struct Compiled {
    /// The plan.
    pub plan: Plan,
    /// Every tunable parameter with the value the plan was compiled with.
    pub params: Vec<Param>,
    /// The warnings (a plan with errors is never made).
    pub warnings: Vec<Diag>,
}

/// Compile `path` with the tunable parameters of `set` in place of the file's
/// values, each checked by the rules a value in the file meets. A name in `set`
/// that is no tunable parameter is an error with a suggestion.
pub fn compile(path: &Path, set: &BTreeMap<String, f64>) -> Result<Compiled, Error> {
    let expanded = Expanded::from_file(path).map_err(Error::Check)?;
    let (tuned, mut d) = expanded.check(None, set);
    let Some(tuned) = tuned else {
        return Err(Error::Check(d));
    };
    if !tuned.unknown.is_empty() {
        for u in &tuned.unknown {
            let guess = crate::diag::did_you_mean(u, tuned.params.iter().map(|p| p.name.as_str()));
            let hint = match guess {
                Some(g) => format!("did you mean `{g}`? (Plan.params lists every name)"),
                None => "the names are those of `dfc run --live` (node.NAME.h, coupling.A->B.weight, …; Plan.params lists them)".to_owned(),
            };
            d.items.push(
                Diagnostic::error(
                    Code::UnknownElement,
                    format!("`{u}` is not a tunable parameter of {}", path.display()),
                )
                .hint(hint),
            );
        }
        return Err(Error::Check(d));
    }
    Ok(Compiled {
        plan: tuned.compiled.plan,
        params: tuned.params,
        warnings: diags(&d),
    })
}

/// How to run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOptions {
    /// The world's scenario: a shipped name or a path.
    pub scenario: Option<String>,
    /// A world file of the caller's own instead of the shipped one.
    pub world_file: Option<PathBuf>,
    /// Noise seed (runtime and world).
    pub seed: u64,
    /// Simulated seconds (default: the scenario's own length, else
    /// [`DEFAULT_DURATION`]).
    pub duration: Option<f64>,
    /// Record only the channels matching these globs; `None` records every
    /// channel, an empty list none.
    pub record: Option<Vec<String>>,
    /// Record every k-th step (1: every step).
    pub every: u32,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            scenario: None,
            world_file: None,
            seed: 0,
            duration: None,
            record: None,
            every: 1,
        }
    }
}

/// Open world `name` (`null`, `catching`, `cora`, `plane`) for `plan` as `dfc run
/// --world NAME [--scenario S] [--world-file F] --seed N` does.
pub fn open_world(name: &str, plan: &Plan, opts: &RunOptions) -> Result<Box<dyn World>, Error> {
    let args = WorldArgs {
        scenario: opts.scenario.as_deref(),
        file: opts.world_file.as_deref(),
        seed: opts.seed,
    };
    Ok(registry::open(name, &args, plan)?)
}

/// What a run recorded.
#[derive(Debug, Clone)]
pub struct Recorded {
    /// The recorded channels (`f64`, as the runtime computed them), the world's
    /// events and the run's metadata.
    pub trace: Trace,
    /// Steps, simulated and wall time, events.
    pub summary: RunSummary,
}

/// The number of steps a run of `plan` against `world` takes.
pub fn steps(plan: &Plan, world: &dyn World, duration: Option<f64>) -> Result<u64, Error> {
    if let Some(d) = duration
        && !(d.is_finite() && d > 0.0)
    {
        return Err(Error::Invalid(format!(
            "duration must be a positive number of seconds, got {d}"
        )));
    }
    let d = duration
        .or_else(|| world.duration())
        .unwrap_or(DEFAULT_DURATION);
    Ok((d / plan.dt).round().max(1.0) as u64)
}

/// Run `plan` against `world` in lock-step as `dfc run` does, recording into
/// memory. `interrupted` is asked every 1024 steps; `true` stops the run (with
/// [`RunError::Interrupted`]).
pub fn run(
    plan: &Plan,
    world: &mut dyn World,
    opts: &RunOptions,
    interrupted: &dyn Fn() -> bool,
) -> Result<Result<Recorded, RunFailed>, Error> {
    if opts.every == 0 {
        return Err(Error::Invalid("every must be at least 1".into()));
    }
    let binding = bind(plan, world)?;
    let steps = steps(plan, world, opts.duration)?;
    let mut sim = Simulation::new(plan, opts.seed).map_err(|e| Error::Invalid(e.to_string()))?;
    Ok(run_bound(
        plan,
        &mut sim,
        world,
        &binding,
        steps,
        opts,
        interrupted,
    ))
}

/// [`run`] for a simulation and binding already made.
pub fn run_bound(
    plan: &Plan,
    sim: &mut Simulation,
    world: &mut dyn World,
    binding: &Binding,
    steps: u64,
    opts: &RunOptions,
    interrupted: &dyn Fn() -> bool,
) -> Result<Recorded, RunFailed> {
    let mut mem = Memory::new(plan, world, opts, interrupted);
    let r = run_lockstep(sim, world, binding, steps, &mut mem);
    match r {
        Ok(summary) => Ok(Recorded {
            trace: mem.finish(),
            summary,
        }),
        Err(f) => Err(RunFailed {
            error: f.error,
            recorded: Box::new(Recorded {
                trace: mem.finish(),
                summary: f.summary,
            }),
        }),
    }
}

/// Records a run into memory: the channels of [`ChannelSpec::for_plan`] and the
/// world's ground truth (`world.NAME`), as [`crate::trace::RunRecorder`] writes
/// them to a file.
pub struct Memory<'a> {
    channels: Vec<ChannelData>,
    sources: Vec<ChannelSource>,
    truth: Vec<f64>,
    events: Vec<Event>,
    meta: Metadata,
    every: u64,
    calls: u64,
    interrupted: &'a dyn Fn() -> bool,
    asked: std::cell::Cell<u64>,
}

impl std::fmt::Debug for Memory<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Memory")
            .field("channels", &self.channels.len())
            .finish_non_exhaustive()
    }
}

impl<'a> Memory<'a> {
    /// A recorder of `plan` run against `world` with `opts`' selection.
    pub fn new(
        plan: &Plan,
        world: &dyn World,
        opts: &RunOptions,
        interrupted: &'a dyn Fn() -> bool,
    ) -> Self {
        let mut all = ChannelSpec::for_plan(plan);
        for (j, name) in world.truth_names().iter().enumerate() {
            all.push((
                ChannelSpec::scalar(format!("world.{name}"), "", crate::trace::Group::World),
                ChannelSource::Truth(j),
            ));
        }
        let keep: Box<dyn Fn(&str) -> bool> = match &opts.record {
            None => Box::new(|_| true),
            Some(globs) if globs.is_empty() => Box::new(|_| false),
            Some(globs) => {
                let s = Selector::new(globs);
                Box::new(move |n| s.matches(n))
            }
        };
        let (channels, sources) = all
            .into_iter()
            .filter(|(s, _)| keep(&s.name))
            .map(|(s, src)| (ChannelData::new(s), src))
            .unzip();
        let mut meta = Metadata::for_plan(plan);
        meta.world = world.name().to_owned();
        meta.scenario = opts.scenario.clone().unwrap_or_default();
        meta.seed = Some(opts.seed);
        Self {
            channels,
            sources,
            truth: vec![f64::NAN; world.truth_names().len()],
            events: Vec::new(),
            meta,
            every: u64::from(opts.every.max(1)),
            calls: 0,
            interrupted,
            asked: std::cell::Cell::new(0),
        }
    }

    /// The recording, as a trace.
    pub fn finish(self) -> Trace {
        Trace::new(self.meta, self.channels, self.events)
    }
}

impl Observer for Memory<'_> {
    fn on_step(&mut self, sim: &Simulation, world: &dyn World) {
        let due = self.calls.is_multiple_of(self.every);
        self.calls += 1;
        if !due || self.channels.is_empty() {
            return;
        }
        world.truth(&mut self.truth);
        let t = sim.time();
        for (ch, src) in self.channels.iter_mut().zip(&self.sources) {
            ch.times.push(t);
            match *src {
                ChannelSource::Node(j) => ch.values.push(sim.node_activations()[j.index()]),
                ChannelSource::Field { offset, len, .. } => ch
                    .values
                    .extend_from_slice(&sim.field_activations()[offset..offset + len]),
                ChannelSource::Readout(j) => ch.values.push(sim.readouts()[j.index()]),
                ChannelSource::Timing(i, v) => ch.values.push(sim.timing_var(i, v)),
                ChannelSource::Sensor(j) => ch.values.push(sim.sensors()[j.index()]),
                ChannelSource::Motor(j) => ch.values.push(sim.motors()[j.index()]),
                ChannelSource::Truth(j) => ch.values.push(self.truth[j]),
            }
        }
    }

    fn on_events(&mut self, events: &[WorldEvent]) {
        self.events.extend(events.iter().map(|e| Event {
            t: e.t,
            source: "world".into(),
            name: e.name().to_owned(),
            at: None,
            detail: e.detail(),
            world: Some(e.kind.clone()),
        }));
    }

    fn should_stop(&self) -> bool {
        let n = self.asked.get();
        self.asked.set(n + 1);
        n % 1024 == 1023 && (self.interrupted)()
    }
}

/// Read a trace `dfc run` wrote (also one cut short; see [`Trace::open`]).
pub fn read(path: &Path) -> Result<Trace, Error> {
    Ok(Trace::open(path)?)
}

/// The events `dfc events` lists for `trace`: nodes on and off, field peaks
/// formed, moved and lost, the world's events, in time order.
pub fn events(trace: &Trace) -> Vec<Event> {
    crate::trace::events::extract(trace, &Default::default())
}

/// Write `trace` as an MCAP file at `path` (`json`: JSON messages with `f64`
/// values; otherwise the compact encoding `dfc run` writes). Every channel must
/// have the same sample times (a run's channels do).
pub fn save(trace: &Trace, path: &Path, json: bool) -> Result<(), Error> {
    let times = trace.channels.first().map(|c| c.times.as_slice());
    for c in &trace.channels {
        if Some(c.times.as_slice()) != times {
            return Err(Error::Invalid(format!(
                "channel {} has other sample times than {}: only channels recorded together can be saved as one trace",
                c.spec.name, trace.channels[0].spec.name
            )));
        }
        if c.values.len() != c.times.len() * c.spec.kind.len() {
            return Err(Error::Invalid(format!(
                "channel {}: {} values for {} samples of {}",
                c.spec.name,
                c.values.len(),
                c.times.len(),
                c.spec.kind.len()
            )));
        }
    }
    let options = Options {
        encoding: if json {
            Encoding::Json
        } else {
            Encoding::Binary
        },
        ..Options::default()
    };
    let specs = trace.channels.iter().map(|c| c.spec.clone()).collect();
    let mut rec = Recorder::create(path, &trace.metadata, specs, options)?;
    let mut events = trace.events.iter().peekable();
    for (i, &t) in times.unwrap_or(&[]).iter().enumerate() {
        while let Some(e) = events.next_if(|e| e.t <= t) {
            rec.event(e.t, &e.source, &e.name, &e.detail)?;
        }
        rec.record(t, |k| trace.channels[k].sample(i))?;
    }
    for e in events {
        rec.event(e.t, &e.source, &e.name, &e.detail)?;
    }
    rec.finish()?;
    Ok(())
}

/// How to run a campaign (`dfc campaign`'s options).
#[derive(Debug, Clone, PartialEq)]
pub struct CampaignOptions {
    /// Sequences.
    pub sequences: u64,
    /// Campaign seed.
    pub seed: u64,
    /// Plane inclination, degrees (default: the world file's).
    pub inclination: Option<f64>,
    /// Simulated-time cap per sequence, s.
    pub max_seconds: f64,
    /// Worker threads.
    pub jobs: usize,
    /// A world file of the caller's own.
    pub world_file: Option<PathBuf>,
    /// A scenario on top of the world file.
    pub scenario: Option<String>,
}

/// What a campaign gave: every sequence in index order and Table 4.1's summary.
#[derive(Debug, Clone)]
pub struct CampaignResult {
    /// The sequences, in index order.
    pub sequences: Vec<Sequence>,
    /// Their statistics.
    pub summary: Summary,
}

/// `dfc campaign` with `plan` as the controller (`None`: the scripted hitter),
/// sequences on `opts.jobs` threads; `stop` raised abandons the unfinished
/// sequences (the finished ones are returned).
pub fn campaign(
    plan: Option<&Plan>,
    opts: &CampaignOptions,
    stop: &AtomicBool,
) -> Result<CampaignResult, Error> {
    if opts.sequences == 0 {
        return Err(Error::Invalid("sequences must be at least 1".into()));
    }
    if opts.jobs == 0 {
        return Err(Error::Invalid("jobs must be at least 1".into()));
    }
    if !(opts.max_seconds.is_finite() && opts.max_seconds > 0.0) {
        return Err(Error::Invalid(format!(
            "max_seconds must be a positive number of seconds, got {}",
            opts.max_seconds
        )));
    }
    let world = campaign_world(
        opts.world_file.as_deref(),
        opts.scenario.as_deref(),
        opts.inclination,
    )?;
    let controller = match plan {
        Some(p) => Controller::Plan(p),
        None => Controller::Scripted,
    };
    let setup =
        Setup::new(world, controller, opts.max_seconds, opts.seed).map_err(|e| match e {
            SetupError::World(w) => Error::World(w),
            SetupError::Bind(b) => Error::Bind(b),
            other => Error::Invalid(other.to_string()),
        })?;
    let indices: Vec<u64> = (0..opts.sequences).collect();
    let mut done: BTreeMap<u64, Sequence> = BTreeMap::new();
    crate::campaign::run::run(&setup, &indices, opts.jobs, stop, |s| {
        done.insert(s.index, s);
        Ok::<(), std::convert::Infallible>(())
    })
    .unwrap_or_else(|never| match never {});
    let summary = summarize(done.values(), opts.sequences);
    Ok(CampaignResult {
        sequences: done.into_values().collect(),
        summary,
    })
}

/// Whether a campaign's sequence ended with the ball gone.
pub fn is_miss(s: &Sequence) -> bool {
    s.end.is_miss()
}

/// The name `dfc campaign` writes for how a sequence ended.
pub fn end_name(end: End) -> &'static str {
    match end {
        End::Miss => "miss",
        End::Lost => "lost",
        End::Failed => "failed",
        End::TimeCap => "time_cap",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{Dynamics, InputPlan, Signal};

    fn plan() -> Plan {
        let mut b = Plan::builder("p", 0.01);
        let n = b.node("n", Dynamics::new(0.1, -1.0, 4.0, 0.0));
        let s = b.sensor("s", "m", 2.0, 3);
        b.node_input(
            n,
            InputPlan::Boost {
                signal: Signal::Sensor(s),
                weight: 1.0,
                sigmoid: None,
            },
        );
        b.motor("m", "1", Signal::NodeOutput(n));
        b.finish()
    }

    fn never() -> bool {
        false
    }

    #[test]
    fn a_run_is_recorded_into_memory_and_saved_as_a_trace() {
        let p = plan();
        let opts = RunOptions {
            duration: Some(0.5),
            ..RunOptions::default()
        };
        let mut w = open_world("null", &p, &opts).unwrap();
        let rec = run(&p, w.as_mut(), &opts, &never).unwrap().unwrap();
        assert_eq!(rec.summary.steps, 50);
        let names: Vec<&str> = rec
            .trace
            .channels
            .iter()
            .map(|c| c.spec.name.as_str())
            .collect();
        assert_eq!(names, ["n", "s", "m"]);
        let n = &rec.trace.channels[0];
        assert_eq!(n.len(), 50);
        // The node rises towards its input (h = -1, boost 2): u > -1 at the end.
        assert!(n.values[49] > n.values[0], "{:?}", &n.values[..3]);
        let dir = std::env::temp_dir().join(format!("dfc-api-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("r.mcap");
        save(&rec.trace, &path, true).unwrap();
        let back = read(&path).unwrap();
        assert_eq!(back.channels[0].values, n.values);
        assert_eq!(back.channels[0].times, n.times);
        assert_eq!(back.metadata.world, "null");
    }

    #[test]
    fn record_selects_and_every_thins() {
        let p = plan();
        let opts = RunOptions {
            duration: Some(0.5),
            record: Some(vec!["n".into()]),
            every: 5,
            ..RunOptions::default()
        };
        let mut w = open_world("null", &p, &opts).unwrap();
        let rec = run(&p, w.as_mut(), &opts, &never).unwrap().unwrap();
        assert_eq!(rec.trace.channels.len(), 1);
        assert_eq!(rec.trace.channels[0].len(), 10);
        let none = RunOptions {
            record: Some(Vec::new()),
            ..opts
        };
        let rec = run(&p, w.as_mut(), &none, &never).unwrap().unwrap();
        assert!(rec.trace.channels.is_empty());
    }

    #[test]
    fn bad_arguments_are_errors_not_panics() {
        let p = plan();
        let opts = RunOptions {
            duration: Some(-1.0),
            ..RunOptions::default()
        };
        let mut w = open_world("null", &p, &RunOptions::default()).unwrap();
        assert!(matches!(
            run(&p, w.as_mut(), &opts, &never),
            Err(Error::Invalid(m)) if m.contains("positive")
        ));
        assert!(matches!(
            open_world("nowhere", &p, &RunOptions::default()),
            Err(Error::World(_))
        ));
        assert!(matches!(
            compile(Path::new("/nonexistent.toml"), &BTreeMap::new()),
            Err(Error::Check(_))
        ));
        let two = Trace::new(
            Metadata::default(),
            vec![
                {
                    let mut c =
                        ChannelData::new(ChannelSpec::scalar("a", "1", crate::trace::Group::NODE));
                    c.push(0.0, &[1.0]);
                    c
                },
                ChannelData::new(ChannelSpec::scalar("b", "1", crate::trace::Group::NODE)),
            ],
            Vec::new(),
        );
        let path = std::env::temp_dir().join(format!("dfc-api-two-{}.mcap", std::process::id()));
        assert!(
            matches!(save(&two, &path, false), Err(Error::Invalid(m)) if m.contains("other sample times"))
        );
    }

    #[test]
    fn an_unknown_tunable_is_a_diagnostic_with_a_suggestion() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("architectures/catching.toml");
        let c = compile(&path, &BTreeMap::new()).expect("catching compiles");
        let name = c
            .params
            .iter()
            .find(|p| p.name.ends_with(".h"))
            .unwrap()
            .name
            .clone();
        let typo: BTreeMap<String, f64> = [(name.replace(".h", ".hh"), -2.0)].into();
        match compile(&path, &typo) {
            Err(Error::Check(d)) => {
                let d = diags(&d);
                assert_eq!(d.len(), 1, "{d:?}");
                assert_eq!(d[0].code, "dfc::unknown-element");
                assert!(d[0].hint.as_deref().unwrap().contains(&name), "{d:?}");
            }
            other => panic!("{other:?}"),
        }
        let set: BTreeMap<String, f64> = [(name.clone(), -2.25)].into();
        let c = compile(&path, &set).unwrap();
        assert_eq!(
            c.params.iter().find(|p| p.name == name).unwrap().value,
            -2.25
        );
    }
}
