//! `dfc events TRACE [--json]`.

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use dfc::trace::events::{EventOptions, extract, human_line_in, json_line, position_unit};

/// Print the events of a trace in time order: node on/off, field peaks formed,
/// moved and lost (with position), and the world's events.
#[derive(Debug, Clone, clap::Args)]
pub(crate) struct EventsArgs {
    /// Trace file (MCAP).
    pub(crate) trace: PathBuf,
    /// One JSON object per line: {"t": 0.34, "source": "mtc.int", "event": "on"}.
    #[arg(long)]
    pub(crate) json: bool,
    /// Hysteresis half-width: a node turns on above +BAND, off below −BAND.
    #[arg(long, default_value_t = 0.5)]
    pub(crate) band: f64,
    /// Smallest peak displacement reported, as a fraction of the field's range.
    #[arg(long, default_value_t = 0.05)]
    pub(crate) move_fraction: f64,
    /// Leave out damaged chunks (a CRC or size that does not match) with a warning,
    /// instead of failing.
    #[arg(long)]
    pub(crate) skip_bad_chunks: bool,
}

/// Run `dfc events`.
pub(crate) fn run(args: &EventsArgs) -> ExitCode {
    let trace = match super::open_trace_with(&args.trace, args.skip_bad_chunks) {
        Ok(t) => t,
        Err(code) => return code,
    };
    let opts = EventOptions {
        band: args.band,
        move_fraction: args.move_fraction,
    };
    let mut out = std::io::stdout().lock();
    for e in extract(&trace, &opts) {
        let line = if args.json {
            json_line(&e)
        } else {
            human_line_in(&e, position_unit(&trace, &e.source))
        };
        // A closed pipe (`| head`) is not an error worth reporting.
        if writeln!(out, "{line}").is_err() {
            break;
        }
    }
    ExitCode::SUCCESS
}
