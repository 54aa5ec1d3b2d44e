//! `dfc campaign ARCH --world plane --inclination DEG --sequences N --seed S
//! [--jobs J] [--shard K/M] [--out results.jsonl] [--resume] [--max-seconds T]
//! [--figures DIR] [--scripted] [--replay I --trace PATH]` and
//! `dfc campaign merge FILE... [--out PATH] [--figures DIR]`.
//!
//! The multiple-trials scenario of thesis sec. 4.3.1 (see `dfc::campaign` and
//! docs/campaign.md). Results go to a JSON-lines file as each sequence finishes;
//! the summary (Table 4.1's columns, with 95 % intervals) goes to stdout and, as
//! the file's last line, to the file. A progress bar with an ETA is drawn on a
//! terminal; nothing is drawn when stderr is not one. Ctrl-C (or SIGTERM, as a
//! batch scheduler sends) stops after the running sequences are abandoned and
//! leaves a file that `--resume` continues; a second Ctrl-C exits at once.
//!
//! Exit codes: 0 done (failed sequences are recorded and warned about), 1 `merge`
//! of an incomplete set without `--partial`, 2 usage, I/O, compile or
//! corrupt-file error, 130 interrupted.

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use dfc::campaign::results::{End, Header, MAX_SEQUENCES, ResultsFile, Sequence, Shard, Writer};
use dfc::campaign::sequence::{Controller, Setup, campaign_world};
use dfc::campaign::stats::{Summary, summarize};
use dfc::campaign::{figures, header, merge};
use dfc::trace::{Options, RunRecorder};
use dfc::world::plane::PlaneWorld;

/// The most worker threads `--jobs` may ask for.
const MAX_JOBS: usize = 1024;

/// Arguments of `dfc campaign`.
#[derive(Debug, Clone, clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub(crate) struct CampaignArgs {
    /// `merge`, or nothing to run a campaign.
    #[command(subcommand)]
    pub(crate) command: Option<CampaignCommand>,
    /// The campaign to run.
    #[command(flatten)]
    pub(crate) run: RunCampaignArgs,
}

/// Subcommands of `dfc campaign`.
#[derive(Debug, Clone, clap::Subcommand)]
pub(crate) enum CampaignCommand {
    /// Merge results files of one campaign (its shards) and print the summary the
    /// unsplit run prints.
    Merge(MergeArgs),
}

/// Arguments of `dfc campaign merge`.
#[derive(Debug, Clone, clap::Args)]
pub(crate) struct MergeArgs {
    /// Results files (JSON lines) of one campaign.
    #[arg(required = true)]
    pub(crate) files: Vec<PathBuf>,
    /// Write the merged results (sequences in index order, then the summary).
    #[arg(long, value_name = "PATH")]
    pub(crate) out: Option<PathBuf>,
    /// Draw the histograms (Figs. 4.18, 4.31, 4.32) into this directory.
    #[arg(long, value_name = "DIR")]
    pub(crate) figures: Option<PathBuf>,
    /// Summarize even when sequences of the campaign are in none of the files
    /// (without it, an incomplete set is an error, exit 1, and nothing is written).
    #[arg(long)]
    pub(crate) partial: bool,
}

/// Arguments of a campaign run.
#[derive(Debug, Clone, clap::Args)]
pub(crate) struct RunCampaignArgs {
    /// Architecture file (TOML) that plays; omit with --scripted.
    pub(crate) file: Option<PathBuf>,
    /// World (campaigns run on `plane`).
    #[arg(long, value_name = "NAME", default_value = "plane")]
    pub(crate) world: String,
    /// A plane world file of your own instead of the shipped one.
    #[arg(long, value_name = "PATH")]
    pub(crate) world_file: Option<PathBuf>,
    /// A scenario on top of the world file (obstacles, launch ranges).
    #[arg(long, value_name = "S")]
    pub(crate) scenario: Option<String>,
    /// Plane inclination, degrees [default: the world file's, 5].
    #[arg(long, value_name = "DEG")]
    pub(crate) inclination: Option<f64>,
    /// Drive the racket through this robot in every sequence: `cora`
    /// (robots/cora.toml) or a robot file; inverse kinematics, the CAN link and the
    /// simulated modules in lock-step with the plane.
    #[arg(long, value_name = "ROBOT", conflicts_with = "scripted")]
    pub(crate) robot: Option<String>,
    /// The robot's bus; campaigns run on the simulated one.
    #[arg(long, value_name = "SPEC", default_value = "sim", requires = "robot")]
    pub(crate) can: String,
    /// Sequences in the whole campaign (all shards).
    #[arg(long, value_name = "N")]
    pub(crate) sequences: Option<u64>,
    /// Campaign seed; sequence i is seeded with SplitMix64(S, i).
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub(crate) seed: u64,
    /// Threads [default: the available cores].
    #[arg(long, value_name = "J")]
    pub(crate) jobs: Option<usize>,
    /// Run only shard K of M (the sequences with index mod M = K).
    #[arg(long, value_name = "K/M")]
    pub(crate) shard: Option<String>,
    /// Results file (JSON lines).
    #[arg(long, value_name = "PATH", default_value = "results.jsonl")]
    pub(crate) out: PathBuf,
    /// Continue an unfinished results file: run only the missing sequences.
    #[arg(long)]
    pub(crate) resume: bool,
    /// Simulated-time cap per sequence, s (a perfect player would not stop).
    #[arg(long, value_name = "T", default_value_t = 600.0)]
    pub(crate) max_seconds: f64,
    /// Draw the histograms (Figs. 4.18, 4.31, 4.32) into this directory.
    #[arg(long, value_name = "DIR")]
    pub(crate) figures: Option<PathBuf>,
    /// Play with the scripted hitter (a baseline without neural dynamics).
    #[arg(long)]
    pub(crate) scripted: bool,
    /// Run only sequence I and record it to --trace (MCAP), printing its line.
    #[arg(long, value_name = "I", requires = "trace")]
    pub(crate) replay: Option<u64>,
    /// Trace file of --replay.
    #[arg(long, value_name = "PATH", requires = "replay")]
    pub(crate) trace: Option<PathBuf>,
}

/// Run `dfc campaign`.
pub(crate) fn run(args: &CampaignArgs) -> ExitCode {
    let r = match &args.command {
        Some(CampaignCommand::Merge(m)) => run_merge(m),
        None => run_campaign(&args.run),
    };
    match r {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

fn run_campaign(a: &RunCampaignArgs) -> Result<ExitCode, String> {
    if a.world != "plane" {
        return Err(format!(
            "campaigns run on the plane world (thesis sec. 4.3.1), not `{}`",
            a.world
        ));
    }
    let plan = match (&a.file, a.scripted) {
        (Some(_), true) => return Err("give an architecture file or --scripted, not both".into()),
        (None, false) => {
            return Err("give an architecture file (or --scripted for the scripted hitter)".into());
        }
        (Some(f), false) => Some(dfc::compile(f).map_err(|d| d.render())?),
        (None, true) => None,
    };
    let controller = match &plan {
        Some(p) => Controller::Plan(p),
        None => Controller::Scripted,
    };
    let name = match &a.file {
        Some(f) => f.file_name().map_or_else(
            || f.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        ),
        None => "scripted".to_owned(),
    };
    let world = campaign_world(
        a.world_file.as_deref(),
        a.scenario.as_deref(),
        a.inclination,
    )
    .map_err(|e| e.to_string())?;
    let mut setup =
        Setup::new(world, controller, a.max_seconds, a.seed).map_err(|e| e.to_string())?;
    if let Some(r) = &a.robot {
        if a.can != "sim" {
            return Err(format!(
                "--can {}: campaigns drive the simulated modules in lock-step (--can sim); a real arm runs with `dfc run --realtime`",
                a.can
            ));
        }
        let mut robot =
            dfc::robot::description::Robot::open(r).map_err(|d| format!("robot file:\n{d}"))?;
        // --inclination tilts the plane for the robot too (its file's tilt is the
        // default the world file's agrees with).
        if let Some(deg) = a.inclination {
            robot = robot.with_inclination(deg.to_radians());
        }
        setup = setup.with_robot(robot).map_err(|e| e.to_string())?;
    }
    let stop = Arc::new(AtomicBool::new(false));
    if let (Some(i), Some(trace)) = (a.replay, &a.trace) {
        return replay(&setup, i, trace, &stop);
    }
    let n = a
        .sequences
        .ok_or("--sequences N: how many sequences the campaign has")?;
    if n == 0 {
        return Err("--sequences must be at least 1".into());
    }
    if n > MAX_SEQUENCES {
        return Err(format!(
            "--sequences {n}: a campaign has at most {MAX_SEQUENCES} sequences (split a larger study into campaigns of their own seeds)"
        ));
    }
    let shard = a.shard.as_deref().map(Shard::parse).transpose()?;
    let jobs = a.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
    });
    if jobs == 0 {
        return Err("--jobs must be at least 1".into());
    }
    if jobs > MAX_JOBS {
        return Err(format!("--jobs {jobs}: at most {MAX_JOBS} threads"));
    }
    let head = header(&setup, &name, n, shard);
    let (mut writer, mut done) = open_results(&a.out, &head, a.resume)?;
    let todo: Vec<u64> = head
        .indices()
        .into_iter()
        .filter(|i| !done.contains_key(i))
        .collect();
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // The second signal exits at once; the first asks the workers to stop.
        let _ = signal_hook::flag::register_conditional_shutdown(sig, 130, Arc::clone(&stop));
        let _ = signal_hook::flag::register(sig, Arc::clone(&stop));
    }
    let bar = progress_bar(todo.len() as u64, done.len() as u64);
    let mut hits = done.values().map(|s| s.hits).sum::<u64>();
    let mut failed = done.values().filter(|s| s.end == End::Failed).count();
    let out = a.out.display().to_string();
    let stats = dfc::campaign::run::run(&setup, &todo, jobs, &stop, |s| {
        writer
            .sequence(&s)
            .map_err(|e| format!("cannot write {out}: {e}"))?;
        hits += s.hits;
        if s.end == End::Failed {
            failed += 1;
        }
        bar.inc(1);
        bar.set_message(format!("{hits} hits, {failed} failed"));
        done.insert(s.index, s);
        Ok::<(), String>(())
    })?;
    bar.finish_and_clear();
    eprintln!(
        "{} sequences in {:.1} s wall on {} thread{} ({:.2} sequences/s, {:.0} plan steps/s of world + controller, {:.0}× real time)",
        stats.done,
        stats.wall_s,
        jobs,
        if jobs == 1 { "" } else { "s" },
        stats.done as f64 / stats.wall_s.max(1e-9),
        stats.steps_per_s(),
        stats.simulated_s / stats.wall_s.max(1e-9),
    );
    if stats.interrupted {
        eprintln!(
            "interrupted: {} of {} sequences are in {out}; the same command with --resume runs the rest",
            done.len(),
            head.indices().len()
        );
        return Ok(ExitCode::from(130));
    }
    let summary = summarize(done.values(), head.indices().len() as u64);
    if a.resume {
        // An interrupted run hands over what finished past a gap, so the lines of
        // a resumed file need not be in index order: the finished file is
        // rewritten whole, in order, as an uninterrupted run writes it.
        drop(writer);
        Writer::write_all(&a.out, &head, &done, &summary).map_err(|e| e.to_string())?;
    } else {
        writer
            .summary(&summary)
            .map_err(|e| format!("cannot write {out}: {e}"))?;
    }
    report(&head, &summary, &done);
    eprintln!("results: {out}");
    if let Some(dir) = &a.figures {
        draw(dir, &head, &done)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// Open the results file: a new one, or (with `resume`) the existing one, whose
/// finished sequences are returned.
fn open_results(
    path: &Path,
    head: &Header,
    resume: bool,
) -> Result<(Writer, BTreeMap<u64, Sequence>), String> {
    if resume && path.exists() {
        let f = ResultsFile::read(path, true).map_err(|e| e.to_string())?;
        if f.header.shard != head.shard {
            return Err(format!(
                "{} holds shard {}, not {}",
                path.display(),
                f.header.shard.map_or("all".to_owned(), |s| s.to_string()),
                head.shard.map_or("all".to_owned(), |s| s.to_string())
            ));
        }
        if let Some(why) = head.mismatch(&f.header) {
            return Err(format!(
                "{} was written by another campaign (this run vs the file: {why}); remove it or give another --out",
                path.display()
            ));
        }
        if f.torn_tail {
            eprintln!(
                "warning: {}: dropping an unfinished last line",
                path.display()
            );
        }
        let w = Writer::resume(&f).map_err(|e| e.to_string())?;
        eprintln!(
            "resuming {}: {} of {} sequences done",
            path.display(),
            f.sequences.len(),
            head.indices().len()
        );
        Ok((w, f.sequences))
    } else {
        let w = Writer::create(path, head).map_err(|e| e.to_string())?;
        Ok((w, BTreeMap::new()))
    }
}

fn progress_bar(todo: u64, done: u64) -> indicatif::ProgressBar {
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(todo);
    let style = indicatif::ProgressStyle::with_template(
        "{elapsed_precise} [{wide_bar}] {pos}/{len} sequences · {msg} · ETA {eta}",
    )
    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    bar.set_style(style.progress_chars("=> "));
    if done > 0 {
        bar.set_message(format!("{done} done before"));
    }
    bar
}

/// What the summary's numbers are, in one line under them (src/campaign/stats.rs
/// has the details).
const LEGEND: &str = "[lo, hi]: 95 % confidence interval over sequences; success = hits / (hits + balls lost), a sequence that ends with its ball lost counting one loss and one still in play at the time cap none";

fn report(head: &Header, summary: &Summary, seqs: &BTreeMap<u64, Sequence>) {
    println!("{}", summary.line(head.inclination_deg));
    println!("{}", summary.counts());
    println!("{LEGEND}");
    let failed: Vec<&Sequence> = seqs.values().filter(|s| s.end == End::Failed).collect();
    for s in failed.iter().take(10) {
        eprintln!(
            "warning: sequence {} (seed {}) failed: {}",
            s.index,
            s.seed,
            s.error.as_deref().unwrap_or("?")
        );
    }
    if failed.len() > 10 {
        eprintln!(
            "warning: ... {} more failed sequences in the results",
            failed.len() - 10
        );
    }
}

fn draw(dir: &Path, head: &Header, seqs: &BTreeMap<u64, Sequence>) -> Result<(), String> {
    let all: Vec<&Sequence> = seqs.values().collect();
    let (half, region) = (head.line_half_width_m, head.region_half_width_m);
    let title = format!("{}°, {}", head.inclination_deg, head.controller);
    let paths = figures::write(dir, "", &title, &all, half, region).map_err(|e| e.to_string())?;
    for p in paths {
        eprintln!("figure: {}", p.display());
    }
    Ok(())
}

fn replay(
    setup: &Setup<'_>,
    index: u64,
    trace: &Path,
    stop: &AtomicBool,
) -> Result<ExitCode, String> {
    let Controller::Plan(plan) = setup.controller else {
        return Err("--replay records the architecture's trace: not with --scripted".into());
    };
    let seed = dfc::campaign::seed::sequence_seed(setup.seed, index);
    let w = PlaneWorld::new(setup.world.clone(), seed).map_err(|e| e.to_string())?;
    let mut rec = RunRecorder::create(
        trace,
        plan,
        &w,
        &format!("campaign sequence {index}"),
        seed,
        Options::default(),
    )
    .map_err(|e| e.to_string())?;
    let s = setup
        .run_observed(index, stop, &mut rec)
        .ok_or("interrupted")?;
    let n = rec.finish().map_err(|e| e.to_string())?;
    println!("{}", serde_json::to_string(&s).map_err(|e| e.to_string())?);
    eprintln!("trace: {} ({n} steps recorded)", trace.display());
    Ok(ExitCode::SUCCESS)
}

fn run_merge(m: &MergeArgs) -> Result<ExitCode, String> {
    let files = m
        .files
        .iter()
        .map(|p| ResultsFile::read(p, false).map_err(|e| e.to_string()))
        .collect::<Result<Vec<_>, _>>()?;
    let (head, seqs) = merge(&files)?;
    let summary = summarize(seqs.values(), head.sequences);
    if summary.missing > 0 {
        let first: Vec<String> = (0..head.sequences)
            .filter(|i| !seqs.contains_key(i))
            .take(5)
            .map(|i| i.to_string())
            .collect();
        let what = format!(
            "{} of the campaign's {} sequences are in none of the files (the first: {})",
            summary.missing,
            head.sequences,
            first.join(", ")
        );
        if !m.partial {
            eprintln!(
                "error: {what}; give every shard's file, or --partial to summarize those there are"
            );
            return Ok(ExitCode::from(1));
        }
        eprintln!("warning: {what}");
    }
    report(&head, &summary, &seqs);
    if let Some(out) = &m.out {
        Writer::write_all(out, &head, &seqs, &summary).map_err(|e| e.to_string())?;
        eprintln!("results: {}", out.display());
    }
    if let Some(dir) = &m.figures {
        draw(dir, &head, &seqs)?;
    }
    Ok(ExitCode::SUCCESS)
}
