//! `dfc run FILE --world NAME [--scenario S] [--duration T] [--seed N] [--out PATH]
//! [--realtime] [--live [ADDR]] [--live-rate X] [--watch]`.
//!
//! Compiles the architecture, opens the world, checks the binding, and steps the
//! plan in lock-step (default) or paced on the wall clock (`--realtime`). Runs longer
//! than a second show one line of progress on stderr (rewritten in place on a
//! terminal, at most four updates a second; one line every five seconds otherwise),
//! and every run ends with a summary. SIGINT (Ctrl-C) or SIGTERM stops the run
//! between two steps; the trace is finished (summary and footer written) as after
//! any other stop, and the exit status is 128 + the signal (130, 143). A second
//! signal while finishing exits at once (status 1). Exit codes: 0 finished, 1 the
//! run stopped with an error (non-finite value, stale sensor, world failure), 2
//! usage, I/O or compile error, 130/143 interrupted.
//!
//! `--live` serves the run to Foxglove, `--watch` follows edits of the
//! architecture's files, `--live-rate` paces the run (see `dfc::live`).

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use dfc::live::{EVENT_SOURCE, LiveOptions, Session};
use dfc::plan::Plan;
use dfc::plan::PlanError;
use dfc::runtime::Simulation;
use dfc::runtime::bind::{BindError, Binding, bind};
use dfc::runtime::driver::{
    Observer, Replacement, RunError, RunSummary, run_lockstep, run_realtime,
};
use dfc::trace::{Compression, Encoding, Options, RunRecorder, TraceError};
use dfc::world::registry;
use dfc::world::{World, WorldError};

/// Arguments of `dfc run`.
#[derive(Debug, Clone, clap::Args)]
#[command(group(clap::ArgGroup::new("live_or_watch").args(["live", "watch"]).multiple(true)))]
pub(crate) struct RunArgs {
    /// Architecture file (TOML).
    pub(crate) file: PathBuf,
    /// World to run against (`null`: the architecture's own sensors, constant or
    /// scripted by --scenario).
    #[arg(long, value_name = "NAME")]
    pub(crate) world: String,
    /// World-specific scenario: a shipped name or a path to a scenario file (for
    /// `null`: a TOML file of scripted sensor values).
    #[arg(long, value_name = "S")]
    pub(crate) scenario: Option<String>,
    /// A world file of your own instead of the shipped one (named scenarios are
    /// looked for beside it first: `my/plane.toml` → `my/plane/NAME.toml`).
    #[arg(long, value_name = "PATH")]
    pub(crate) world_file: Option<PathBuf>,
    /// Simulated duration, s [default: the scenario's own length, else 10].
    #[arg(long, value_name = "T")]
    pub(crate) duration: Option<f64>,
    /// Noise seed (runtime and world) [default: 0].
    #[arg(long, value_name = "N")]
    pub(crate) seed: Option<u64>,
    /// Write the run to this MCAP trace (Foxglove opens it as it is).
    #[arg(long, value_name = "PATH")]
    pub(crate) out: Option<PathBuf>,
    /// Record only channels matching these globs (`*`, `?`; repeat or comma-separate).
    #[arg(long, value_name = "GLOB")]
    pub(crate) record: Vec<String>,
    /// Trace message encoding: `binary` (alias `protobuf`: compact, f32 values,
    /// schema in the file; the cheap one to record), or `json` (f64 values, text);
    /// Foxglove and the official MCAP readers decode both.
    #[arg(long, value_name = "E", value_enum, default_value_t = EncodingArg::Binary)]
    pub(crate) encoding: EncodingArg,
    /// Chunk compression (default: none for the compact encoding, whose noisy
    /// samples hardly shrink; zstd for JSON).
    #[arg(long, value_name = "C", value_enum)]
    pub(crate) compression: Option<CompressionArg>,
    /// Record every k-th step.
    #[arg(long, value_name = "K", default_value_t = 1)]
    pub(crate) every: u32,
    /// Also draw the trace (default layout) to this PNG or SVG; needs --out.
    #[arg(long, value_name = "PATH", requires = "out")]
    pub(crate) plot: Option<PathBuf>,
    /// Pace steps on the wall clock at the plan's dt and count missed deadlines.
    #[arg(long)]
    pub(crate) realtime: bool,
    /// Serve the run live over the Foxglove WebSocket protocol on HOST:PORT,
    /// `:PORT` (on 127.0.0.1; `:0` picks a free port) or PORT [default:
    /// 127.0.0.1:8765] (parameters settable from Foxglove's Parameters panel).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "127.0.0.1:8765", value_parser = live_addr)]
    pub(crate) live: Option<String>,
    /// Pace a live or watched run at X simulated seconds per wall-clock second
    /// (without --realtime's deadline accounting) [default with --watch: 1].
    #[arg(
        long,
        value_name = "X",
        requires = "live_or_watch",
        conflicts_with = "realtime"
    )]
    pub(crate) live_rate: Option<f64>,
    /// Let browser pages from this origin connect to --live besides Foxglove's
    /// own (e.g. http://localhost:3000; repeatable).
    #[arg(long, value_name = "ORIGIN")]
    pub(crate) live_origin: Vec<String>,
    /// Serve --live without the right to set parameters.
    #[arg(long)]
    pub(crate) live_read_only: bool,
    /// Watch the architecture and its modules; on save, continue on the new plan
    /// with the state of every unchanged element carried over.
    #[arg(long)]
    pub(crate) watch: bool,
    /// Drive the plane world's racket through a robot arm (`--world plane --robot
    /// cora --can sim`), or choose the robot and bus of `--world cora`.
    #[command(flatten)]
    pub(crate) robot: dfc::robot::world::RobotArgs,
}

/// `--encoding`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum EncodingArg {
    /// Compact: f32 values in protobuf messages, the schema in the file.
    #[value(alias = "protobuf")]
    Binary,
    /// f64 values as JSON text.
    Json,
}

/// `--compression`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum CompressionArg {
    /// Chunks as they are.
    None,
    /// LZ4 frames: cheap.
    Lz4,
    /// zstd: smaller, dearer.
    Zstd,
}

impl From<EncodingArg> for Encoding {
    fn from(e: EncodingArg) -> Self {
        match e {
            EncodingArg::Binary => Encoding::Binary,
            EncodingArg::Json => Encoding::Json,
        }
    }
}

impl From<CompressionArg> for Compression {
    fn from(c: CompressionArg) -> Self {
        match c {
            CompressionArg::None => Compression::Uncompressed,
            CompressionArg::Lz4 => Compression::Lz4,
            CompressionArg::Zstd => Compression::Zstd,
        }
    }
}

impl RunArgs {
    /// The noise seed (0 unless given).
    pub(crate) fn seed(&self) -> u64 {
        self.seed.unwrap_or(0)
    }
}

/// `--live`'s value: `HOST:PORT`, `:PORT` or `PORT`, as `HOST:PORT`. Anything
/// else is refused, so that `--live arch.toml` cannot take the architecture file
/// for an address.
fn live_addr(s: &str) -> Result<String, String> {
    let (host, port) = match s.rsplit_once(':') {
        Some((h, p)) => (h.trim_matches(['[', ']']), p),
        None => ("", s),
    };
    let host = if host.is_empty() { "127.0.0.1" } else { host };
    match port.parse::<u16>() {
        Ok(port) if !host.contains(char::is_whitespace) => Ok(format!("{host}:{port}")),
        _ if s.ends_with(".toml") || Path::new(s).is_file() => Err(format!(
            "'{s}' is a file, not an address: --live takes an optional HOST:PORT, so write the architecture file before --live, or --live=ADDR"
        )),
        _ => Err(format!(
            "--live wants HOST:PORT, :PORT or PORT (e.g. 127.0.0.1:8765, :0 for a free port), not '{s}'"
        )),
    }
}

/// How `dfc run` failed.
#[derive(Debug)]
enum Fail {
    /// The run could not start (exit 2).
    Setup(SetupError),
    /// The run stopped (exit 1), after doing `summary`.
    Run(RunError, RunSummary),
    /// A signal stopped the run (exit 128 + signal), after doing `summary`.
    Interrupted(i32, RunSummary),
}

/// Why a run could not start: each kind keeps the error underneath as its source.
#[derive(Debug, thiserror::Error)]
enum SetupError {
    /// The command line asks for something the run cannot do.
    #[error("{0}")]
    Usage(String),
    /// The world (or robot) did not open.
    #[error("{0}")]
    World(#[from] WorldError),
    /// The architecture's ports do not fit the world's.
    #[error("{0}")]
    Bind(#[from] BindError),
    /// The plan cannot be simulated.
    #[error("{0}")]
    Plan(#[from] PlanError),
    /// The trace file could not be created.
    #[error("{0}")]
    Trace(#[from] TraceError),
    /// The live session did not start.
    #[error("{0}")]
    Live(String),
}

impl From<SetupError> for Fail {
    fn from(e: SetupError) -> Self {
        Fail::Setup(e)
    }
}

/// A run whose world, binding, simulation and observers are open, ready to drive.
struct OpenRun {
    world: Box<dyn World>,
    binding: Binding,
    sim: Simulation,
    steps: u64,
    progress: Progress,
    recorder: Option<RunRecorder>,
    live: Option<Session>,
}

/// The signal that asked the run to stop (0: none yet), set by the handlers
/// [`catch_signals`] installs.
#[derive(Debug, Clone, Default)]
pub(crate) struct Interrupt(Arc<AtomicUsize>);

impl Interrupt {
    fn signal(&self) -> i32 {
        self.0.load(Ordering::Relaxed) as i32
    }
}

/// Make SIGINT and SIGTERM set `Interrupt` (checked between steps) instead of
/// killing the process; a second one while the first is handled exits at once.
fn catch_signals() -> std::io::Result<Interrupt> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let got = Interrupt::default();
    let armed = Arc::new(AtomicBool::new(false));
    for sig in [SIGINT, SIGTERM] {
        // Registered first, so it runs before `armed` is set by this signal.
        signal_hook::flag::register_conditional_shutdown(sig, 1, Arc::clone(&armed))?;
        signal_hook::flag::register(sig, Arc::clone(&armed))?;
        signal_hook::flag::register_usize(sig, Arc::clone(&got.0), sig as usize)?;
    }
    Ok(got)
}

/// Compile the architecture; the error is the rendered diagnostics.
fn compile_file(path: &Path) -> Result<Plan, String> {
    dfc::compile(path).map_err(|d| d.render())
}

/// Run `dfc run` and report on stderr.
pub(crate) fn run(args: &RunArgs) -> ExitCode {
    let plan = match compile_file(&args.file) {
        Ok(p) => p,
        Err(e) => {
            eprint!("{e}");
            return ExitCode::from(2);
        }
    };
    let interrupt = match catch_signals() {
        Ok(i) => i,
        Err(e) => {
            eprintln!("error: cannot install the signal handlers: {e}");
            return ExitCode::from(2);
        }
    };
    match run_plan(&plan, args, &interrupt) {
        Ok(s) => {
            eprintln!("{}", summary_line(&s, args.realtime));
            ExitCode::SUCCESS
        }
        Err(Fail::Setup(e)) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
        Err(Fail::Run(e, s)) => {
            eprintln!("error: {e}");
            eprintln!("{}", summary_line(&s, args.realtime));
            ExitCode::from(1)
        }
        Err(Fail::Interrupted(sig, s)) => {
            let name = if sig == signal_hook::consts::SIGTERM {
                "SIGTERM"
            } else {
                "SIGINT"
            };
            eprintln!("interrupted by {name} at t = {:.3} s", s.sim_time);
            eprintln!("{}", summary_line(&s, args.realtime));
            ExitCode::from((128 + sig).clamp(129, 255) as u8)
        }
    }
}

fn summary_line(s: &RunSummary, realtime: bool) -> String {
    let mut line = format!(
        "{} steps, {:.3} s simulated in {:.3} s wall ({:.1}× real time)",
        s.steps,
        s.sim_time,
        s.wall_time,
        s.real_time_factor()
    );
    if realtime {
        line += &format!(
            ", {} missed deadline{}",
            s.missed_deadlines,
            plural(s.missed_deadlines)
        );
    }
    if s.events > 0 {
        line += &format!(", {} world event{}", s.events, plural(s.events));
    }
    line
}

fn plural(n: u64) -> &'static str {
    if n == 1 { "" } else { "s" }
}

/// Simulated seconds when neither `--duration` nor the world's scenario says.
use dfc::api::DEFAULT_DURATION;

fn run_plan(plan: &Plan, args: &RunArgs, interrupt: &Interrupt) -> Result<RunSummary, Fail> {
    let run = open_run(plan, args)?;
    drive(run, args, interrupt)
}

/// Open the world, bind it, build the simulation, the trace recorder and the live
/// session: everything that can fail before the first step.
fn open_run(plan: &Plan, args: &RunArgs) -> Result<OpenRun, SetupError> {
    if let Some(d) = args.duration
        && !(d.is_finite() && d > 0.0)
    {
        return Err(SetupError::Usage(format!(
            "--duration must be a positive number of seconds, got {d}"
        )));
    }
    // --plot needs --out, --live-rate needs --live or --watch and excludes
    // --realtime: clap refuses those combinations before we get here.
    let encoding = Encoding::from(args.encoding);
    let compression = args.compression.map(Compression::from);
    let scenario = scenario_path(args)?;
    let world_args = registry::WorldArgs {
        scenario: scenario.as_deref(),
        file: args.world_file.as_deref(),
        seed: args.seed(),
    };
    let world = match args
        .robot
        .open(&args.world, &world_args, plan, args.realtime)
    {
        None => registry::open(&args.world, &world_args, plan),
        Some(w) => w,
    }?;
    let binding = bind(plan, world.as_ref())?;
    let sim = Simulation::new(plan, args.seed())?;
    let duration = args
        .duration
        .or_else(|| world.duration())
        .unwrap_or(DEFAULT_DURATION);
    for note in noise_notes(plan, args, duration) {
        eprintln!("{note}");
    }
    let steps = (duration / plan.dt).round().max(1.0) as u64;
    let progress = Progress::new(steps, plan.dt);
    let recorder = match &args.out {
        Some(out) => {
            let options = Options {
                select: args.record.clone(),
                encoding,
                compression,
                every: args.every.max(1),
                ..Options::default()
            };
            let scenario = args.scenario.clone().unwrap_or_default();
            Some(RunRecorder::create(
                out,
                plan,
                world.as_ref(),
                &scenario,
                args.seed(),
                options,
            )?)
        }
        None => None,
    };
    let live = if args.live.is_some() || args.watch {
        // A watched run that went as fast as it can would be over before the
        // first edit: it goes at real time unless told otherwise.
        let paced = args.watch && args.live_rate.is_none() && !args.realtime;
        let options = LiveOptions {
            addr: args.live.clone(),
            rate: args.live_rate.or(paced.then_some(1.0)),
            watch: args.watch,
            seed: args.seed(),
            access: dfc::live::Access {
                origins: args.live_origin.clone(),
                read_only: args.live_read_only,
            },
        };
        let s =
            Session::start(&args.file, plan, world.as_ref(), &options).map_err(SetupError::Live)?;
        if let Some(url) = s.url() {
            eprintln!("live: serving on {url} (Foxglove: Open connection → Foxglove WebSocket)");
        }
        if args.watch {
            eprintln!("watch: following {} and its modules", args.file.display());
        }
        if paced {
            eprintln!(
                "watch: paced at real time (1 simulated second per second; --live-rate X to change, --realtime for deadlines)"
            );
        }
        Some(s)
    } else {
        None
    };
    Ok(OpenRun {
        world,
        binding,
        sim,
        steps,
        progress,
        recorder,
        live,
    })
}

/// Drive an open run to its end (or its stop), then finish the trace and say what
/// happened.
fn drive(run: OpenRun, args: &RunArgs, interrupt: &Interrupt) -> Result<RunSummary, Fail> {
    let OpenRun {
        mut world,
        binding,
        mut sim,
        steps,
        mut progress,
        mut recorder,
        mut live,
    } = run;
    let r = {
        let mut obs = Tee {
            progress: &mut progress,
            recorder: recorder.as_mut(),
            live: live.as_mut(),
            interrupt,
        };
        if args.realtime {
            run_realtime(&mut sim, world.as_mut(), &binding, steps, &mut obs)
        } else {
            run_lockstep(&mut sim, world.as_mut(), &binding, steps, &mut obs)
        }
    };
    progress.finish();
    drop(live);
    progress.print_events();
    // The trace is finished whether the run completed or stopped with an error.
    if let (Some(rec), Some(out)) = (recorder, &args.out) {
        match rec.finish() {
            Ok(n) => eprintln!("trace: {} ({n} steps recorded)", out.display()),
            Err(e) => eprintln!("error: trace {}: {e}", out.display()),
        }
        if let Some(plot) = &args.plot {
            draw(out, plot);
        }
    }
    if let Err(f) = &r
        && let Some(note) = &f.stopped
    {
        eprintln!("world: {note}");
    }
    r.map_err(|f| match f.error {
        RunError::Interrupted { .. } => Fail::Interrupted(interrupt.signal(), f.summary),
        // A world that watches the signal itself (a robot) may notice it first.
        _ if interrupt.signal() != 0 => Fail::Interrupted(interrupt.signal(), f.summary),
        e => Fail::Run(e, f.summary),
    })
}

/// The scenario to open: a name is also looked for beside the architecture file
/// (`dir/arch/NAME.toml`, then `dir/NAME.toml`) before the world's own; a name
/// found nowhere gets "did you mean".
fn scenario_path(args: &RunArgs) -> Result<Option<String>, SetupError> {
    let Some(s) = args.scenario.as_deref() else {
        return Ok(None);
    };
    if s.ends_with(".toml") || s.contains('/') || s.contains('\\') {
        return Ok(Some(s.to_owned()));
    }
    let dir = args.file.parent().unwrap_or(Path::new(""));
    let beside = [args.file.with_extension(""), dir.to_path_buf()];
    if let Some(p) = beside
        .iter()
        .map(|d| d.join(format!("{s}.toml")))
        .find(|p| p.is_file())
    {
        return Ok(Some(p.display().to_string()));
    }
    // A user's world file has scenarios of its own beside it: the world looks.
    if args.world_file.is_some() {
        return Ok(Some(s.to_owned()));
    }
    let shipped = [dfc::world::files::CATCHING, dfc::world::files::PLANE]
        .into_iter()
        .find(|w| w.world == args.world);
    let mut known: Vec<String> = shipped
        .map(|w| w.scenario_names().iter().map(|n| n.to_string()).collect())
        .unwrap_or_default();
    if known.iter().any(|n| n == s) {
        return Ok(Some(s.to_owned()));
    }
    for d in &beside {
        let Ok(entries) = std::fs::read_dir(d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.extension().is_some_and(|x| x == "toml") && p != args.file {
                known.extend(p.file_stem().map(|n| n.to_string_lossy().into_owned()));
            }
        }
    }
    known.sort();
    known.dedup();
    let looked = beside
        .iter()
        .map(|d| d.join(format!("{s}.toml")).display().to_string())
        .collect::<Vec<_>>()
        .join(", ");
    let guess = dfc::diag::did_you_mean(s, known.iter().map(String::as_str))
        .map(|g| format!("; did you mean '{g}'?"))
        .unwrap_or_default();
    let listed = if known.is_empty() {
        String::new()
    } else {
        format!("; known scenarios: {}", known.join(", "))
    };
    Err(SetupError::Usage(format!(
        "unknown {} scenario '{s}' (none of that name beside the architecture either: {looked}){guess}{listed} (or give the path of a scenario file)",
        args.world
    )))
}

/// What `dfc run` says about noise before it starts: elements noise may switch
/// on from rest within the run (an estimate, `dfc::plan::noise`), and a seed
/// that changes nothing.
fn noise_notes(plan: &Plan, args: &RunArgs, duration: f64) -> Vec<String> {
    let mut notes: Vec<String> = dfc::plan::noise::ignitions(plan, duration)
        .iter()
        .map(|ig| format!("warning: {}", ig.describe(duration)))
        .collect();
    let noisy = plan.nodes.iter().any(|n| n.dyn_.noise != 0.0)
        || plan.fields.iter().any(|f| f.dyn_.noise != 0.0)
        || plan.timings.iter().any(|t| t.params.noise != 0.0);
    if let (Some(seed), false) = (args.seed, noisy) {
        notes.push(if args.world == "null" {
            format!(
                "note: no element of {} has noise and the null world draws nothing: --seed {seed} changes nothing",
                plan.name
            )
        } else {
            format!(
                "note: no element of {} has noise: --seed {seed} changes only what the {} world draws",
                plan.name, args.world
            )
        });
    }
    notes
}

/// Draw the trace at `out` with the default layout into `plot`.
fn draw(out: &Path, plot: &Path) {
    let drawn = dfc::trace::Trace::open(out)
        .map_err(|e| e.to_string())
        .and_then(|t| {
            let panels =
                dfc::trace::layout::figure(&t, &dfc::trace::layout::LayoutOptions::default());
            dfc::plot::save_figure(plot, &panels, 1100, 220).map_err(|e| e.to_string())
        });
    match drawn {
        Ok(()) => eprintln!("plot: {}", plot.display()),
        Err(e) => eprintln!("error: plot {}: {e}", plot.display()),
    }
}

/// The run's observers as one, stopping when a signal came; a live session's
/// swaps go to the driver, and to the recorder so that the trace follows them.
struct Tee<'a> {
    progress: &'a mut Progress,
    recorder: Option<&'a mut RunRecorder>,
    live: Option<&'a mut Session>,
    interrupt: &'a Interrupt,
}

impl Observer for Tee<'_> {
    fn on_step(&mut self, sim: &Simulation, world: &dyn World) {
        self.progress.on_step(sim, world);
        if let Some(r) = self.recorder.as_mut() {
            r.on_step(sim, world);
        }
        if let Some(l) = self.live.as_mut() {
            l.on_step(sim, world);
        }
    }
    fn on_events(&mut self, events: &[dfc::world::WorldEvent]) {
        self.progress.on_events(events);
        if let Some(r) = self.recorder.as_mut() {
            r.on_events(events);
        }
        if let Some(l) = self.live.as_mut() {
            l.on_events(events);
        }
    }
    fn should_stop(&self) -> bool {
        self.interrupt.signal() != 0
    }
    fn replace(&mut self, sim: &Simulation) -> Option<Replacement> {
        let swap = self.live.as_mut()?.replace(sim)?;
        if let Some(r) = self.recorder.as_mut() {
            r.swap(&swap.plan);
            for e in &swap.events {
                r.event(e.t, EVENT_SOURCE, &e.name, &e.detail);
            }
        }
        Some(swap.replacement)
    }
}

/// One line of progress on stderr for runs longer than a second.
struct Progress {
    total: u64,
    dt: f64,
    start: Instant,
    last: Option<Instant>,
    tty: bool,
    shown: bool,
    count: u64,
    /// The world's first events, printed after the run (what happened, at a glance).
    events: Vec<dfc::world::WorldEvent>,
    /// Events beyond those kept.
    more: u64,
}

/// World events `dfc run` prints; the rest are in the trace (`dfc events`).
const EVENTS_SHOWN: usize = 12;

impl Progress {
    fn new(total: u64, dt: f64) -> Self {
        Self {
            total,
            dt,
            start: Instant::now(),
            last: None,
            tty: std::io::stderr().is_terminal(),
            shown: false,
            count: 0,
            events: Vec::new(),
            more: 0,
        }
    }

    fn print_events(&self) {
        for e in &self.events {
            let detail = e.detail();
            let detail = if detail.is_empty() {
                String::new()
            } else {
                format!(" ({detail})")
            };
            eprintln!("world: {:.3} s {}{detail}", e.t, e.name());
        }
        if self.more > 0 {
            eprintln!(
                "world: ... {} more (dfc events TRACE lists them all)",
                self.more
            );
        }
    }

    fn finish(&mut self) {
        if self.shown && self.tty {
            eprintln!();
        }
    }
}

impl Observer for Progress {
    fn on_events(&mut self, events: &[dfc::world::WorldEvent]) {
        for e in events {
            if self.events.len() < EVENTS_SHOWN {
                self.events.push(e.clone());
            } else {
                self.more += 1;
            }
        }
    }

    fn on_step(&mut self, sim: &Simulation, _world: &dyn World) {
        self.count += 1;
        // Reading the clock every step would cost more than a small plan's step.
        if !self.count.is_multiple_of(256) {
            return;
        }
        let now = Instant::now();
        let wall = now - self.start;
        let every = if self.tty {
            Duration::from_millis(250)
        } else {
            Duration::from_secs(5)
        };
        let due = match self.last {
            None => wall >= Duration::from_secs(1),
            Some(l) => now - l >= every,
        };
        if !due {
            return;
        }
        self.last = Some(now);
        self.shown = true;
        let t = sim.time();
        let line = format!(
            "t = {:.2} / {:.2} s ({:.0}%), {:.0} steps/s, {:.1}× real time",
            t,
            self.total as f64 * self.dt,
            100.0 * sim.steps() as f64 / self.total.max(1) as f64,
            sim.steps() as f64 / wall.as_secs_f64(),
            t / wall.as_secs_f64()
        );
        let mut e = std::io::stderr().lock();
        let _ = if self.tty {
            write!(e, "\r{line}\x1b[K")
        } else {
            writeln!(e, "{line}")
        };
        let _ = e.flush();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dfc::plan::{Dynamics, InputPlan, Signal};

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

    fn args(world: &str, scenario: Option<String>) -> RunArgs {
        RunArgs {
            file: "x.toml".into(),
            world: world.into(),
            scenario,
            world_file: None,
            duration: Some(1.0),
            seed: Some(3),
            out: None,
            record: Vec::new(),
            encoding: EncodingArg::Json,
            compression: None,
            every: 1,
            plot: None,
            realtime: false,
            live: None,
            live_rate: None,
            live_origin: Vec::new(),
            live_read_only: false,
            watch: false,
            robot: Default::default(),
        }
    }

    #[test]
    fn out_writes_a_readable_trace_even_for_a_stopped_run() {
        let dir = std::env::temp_dir().join(format!("dfc-run-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("t.mcap");
        let mut a = args("null", None);
        a.out = Some(out.clone());
        let s = run_plan(&plan(), &a, &Interrupt::default()).expect("run");
        let t = dfc::trace::Trace::open(&out).expect("trace");
        assert!(t.truncated().is_none());
        let n = t
            .channels
            .iter()
            .find(|c| c.spec.name == "n")
            .expect("node channel");
        assert_eq!(n.len() as u64, s.steps);
        // A scenario whose sensor goes NaN for good stops the run; the trace stays.
        let scen = dir.join("nan.toml");
        std::fs::write(
            &scen,
            "[s]\npoints = [[0.0, 1.0], [0.5, 1.0], [0.51, nan]]\n",
        )
        .unwrap();
        let mut a = args("null", Some(scen.display().to_string()));
        a.out = Some(dir.join("stopped.mcap"));
        assert!(matches!(
            run_plan(&plan(), &a, &Interrupt::default()),
            Err(Fail::Run(..))
        ));
        let t = dfc::trace::Trace::open(&dir.join("stopped.mcap")).expect("trace of a stopped run");
        let n = t.channels.iter().find(|c| c.spec.name == "n").unwrap();
        assert!(n.len() > 40 && n.len() < 100, "{} samples", n.len());
    }

    #[test]
    fn a_signal_stops_the_run_and_the_trace_is_finished() {
        let dir = std::env::temp_dir().join(format!("dfc-run-int-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("int.mcap");
        let mut a = args("null", None);
        a.out = Some(out.clone());
        let interrupt = Interrupt::default();
        interrupt
            .0
            .store(signal_hook::consts::SIGTERM as usize, Ordering::Relaxed);
        match run_plan(&plan(), &a, &interrupt) {
            Err(Fail::Interrupted(sig, s)) => {
                assert_eq!(sig, signal_hook::consts::SIGTERM);
                assert_eq!(s.steps, 0);
            }
            other => panic!("expected an interrupted run, got {other:?}"),
        }
        let t = dfc::trace::Trace::open(&out).expect("trace");
        assert!(t.truncated().is_none(), "summary and footer written");
    }

    #[test]
    fn runs_against_the_null_world() {
        let s = run_plan(&plan(), &args("null", None), &Interrupt::default()).expect("run");
        assert_eq!(s.steps, 100);
        assert!((s.sim_time - 1.0).abs() < 1e-12);
    }

    #[test]
    fn exit_kinds() {
        assert!(
            matches!(run_plan(&plan(), &args("nowhere", None), &Interrupt::default()), Err(Fail::Setup(SetupError::World(e))) if e.to_string().contains("known worlds: null") && e.kind() == dfc::world::WorldErrorKind::Unknown)
        );
        let mut a = args("null", None);
        a.duration = Some(-1.0);
        assert!(matches!(
            run_plan(&plan(), &a, &Interrupt::default()),
            Err(Fail::Setup(SetupError::Usage(_)))
        ));
        let dir = std::env::temp_dir().join(format!("dfc-run-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("tmp");
        let sc = dir.join("stale.toml");
        std::fs::write(
            &sc,
            "[s]\npoints = [[0.0, 1.0], [0.5, 1.0], [0.5000001, nan]]\n",
        )
        .expect("write");
        match run_plan(
            &plan(),
            &args("null", Some(sc.display().to_string())),
            &Interrupt::default(),
        ) {
            Err(Fail::Run(e, s)) => {
                let m = e.to_string();
                assert!(matches!(e, RunError::Step(_)), "{e:?}");
                assert!(m.contains("sensor `s`"), "{m}");
                assert!(s.steps >= 50 && s.steps < 60, "{}", s.steps);
            }
            other => panic!("expected a run error, got {other:?}"),
        }
    }

    #[test]
    fn live_addresses_as_the_readme_writes_them() {
        assert_eq!(live_addr(":0").unwrap(), "127.0.0.1:0");
        assert_eq!(live_addr("8765").unwrap(), "127.0.0.1:8765");
        assert_eq!(live_addr("0.0.0.0:9000").unwrap(), "0.0.0.0:9000");
        assert!(live_addr("arch.toml").unwrap_err().contains("is a file"));
        assert!(live_addr("somewhere").unwrap_err().contains("HOST:PORT"));
        assert!(live_addr(":99999").is_err());
    }

    #[test]
    fn a_scenario_name_is_found_beside_the_architecture_or_gets_a_suggestion() {
        let dir = std::env::temp_dir().join(format!("dfc-run-scen-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("arch")).unwrap();
        std::fs::write(dir.join("arch/touch.toml"), "").unwrap();
        let mut a = args("null", Some("touch".into()));
        a.file = dir.join("arch.toml");
        assert_eq!(
            scenario_path(&a).unwrap().as_deref(),
            Some(dir.join("arch/touch.toml").display().to_string().as_str())
        );
        a.scenario = Some("tuoch".into());
        match scenario_path(&a) {
            Err(SetupError::Usage(m)) => assert!(m.contains("did you mean 'touch'?"), "{m}"),
            other => panic!("{other:?}"),
        }
        // A shipped name still is the world's.
        let mut a = args("catching", Some("success".into()));
        a.file = dir.join("arch.toml");
        assert_eq!(scenario_path(&a).unwrap().as_deref(), Some("success"));
    }

    #[test]
    fn a_seed_without_noise_is_said_to_change_nothing() {
        let mut a = args("null", None);
        assert_eq!(a.seed, Some(3));
        let notes = noise_notes(&plan(), &a, 1.0);
        assert!(notes[0].contains("--seed 3 changes nothing"), "{notes:?}");
        a.seed = None;
        assert!(noise_notes(&plan(), &a, 1.0).is_empty());
    }

    #[test]
    fn realtime_paces_on_the_wall_clock() {
        let mut a = args("null", None);
        a.duration = Some(0.2);
        a.realtime = true;
        let s = run_plan(&plan(), &a, &Interrupt::default()).expect("run");
        assert_eq!(s.steps, 20);
        assert!(s.wall_time >= 0.19, "wall {}", s.wall_time);
        assert!(summary_line(&s, true).contains("missed deadline"));
    }
}
