//! `dfc export TRACE [--channels GLOB]`: scalar channels as CSV, one row per step.

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use dfc::trace::Selector;

/// Print a trace's scalar channels as CSV (a `t` column, then one column per
/// channel), for spreadsheets, pandas or a quick `grep`. Field channels are left
/// out: they have one value per sample of their dimension.
#[derive(Debug, Clone, clap::Args)]
pub(crate) struct ExportArgs {
    /// Trace file (MCAP).
    pub(crate) trace: PathBuf,
    /// Export only channels matching these globs (`*`, `?`; comma-separated or repeated).
    #[arg(long)]
    pub(crate) channels: Vec<String>,
    /// Start of the time window, s.
    #[arg(long)]
    pub(crate) from: Option<f64>,
    /// End of the time window, s.
    #[arg(long)]
    pub(crate) to: Option<f64>,
    /// Leave out damaged chunks (a CRC or size that does not match) with a warning,
    /// instead of failing.
    #[arg(long)]
    pub(crate) skip_bad_chunks: bool,
}

/// Run `dfc export`.
pub(crate) fn run(args: &ExportArgs) -> ExitCode {
    let trace = match super::open_trace_with(&args.trace, args.skip_bad_chunks) {
        Ok(t) => t,
        Err(code) => return code,
    };
    let select = Selector::new(&args.channels);
    let cols: Vec<_> = trace
        .channels
        .iter()
        .filter(|c| c.spec.kind.len() == 1 && select.matches(&c.spec.name))
        .collect();
    if cols.is_empty() {
        eprintln!(
            "error: no scalar channel of {} matches {:?}",
            args.trace.display(),
            args.channels
        );
        return ExitCode::from(2);
    }
    // Channels are recorded together, step by step; a file cut short may end
    // one sample early on some of them, so rows stop at the shortest.
    let rows = cols.iter().map(|c| c.len()).min().unwrap_or(0);
    let from = args.from.unwrap_or(f64::NEG_INFINITY);
    let to = args.to.unwrap_or(f64::INFINITY);
    let mut out = std::io::stdout().lock();
    let header: Vec<&str> = cols.iter().map(|c| c.spec.name.as_str()).collect();
    if writeln!(out, "t,{}", header.join(",")).is_err() {
        return ExitCode::SUCCESS;
    }
    for i in 0..rows {
        let t = cols[0].times[i];
        if t < from || t > to {
            continue;
        }
        let mut line = format!("{t:.4}");
        for c in &cols {
            line.push_str(&format!(",{:.6}", c.sample(i)[0]));
        }
        // A closed pipe (`| head`) is not an error worth reporting.
        if writeln!(out, "{line}").is_err() {
            break;
        }
    }
    ExitCode::SUCCESS
}
