//! Every subcommand of `dfc`, each with its argument struct and its `run`; the
//! `dfc` binary only parses the command line and calls them.
//!
//! Exit codes: 0 success, 1 a finding (e.g. traces differ), 2 usage or I/O error.

pub(crate) mod campaign;
pub(crate) mod check;
pub(crate) mod cora;
pub(crate) mod diff;
pub(crate) mod events;
pub(crate) mod export;
pub(crate) mod graph;
pub(crate) mod plot;
pub(crate) mod run;
pub(crate) mod schema;

use std::path::Path;
use std::process::ExitCode;

use dfc::trace::{ReadOptions, Trace};

/// Open a trace for a subcommand: on error print it and give exit code 2; warn
/// on stderr when the file was cut short.
fn open_trace(path: &Path) -> Result<Trace, ExitCode> {
    open_trace_with(path, false)
}

/// [`open_trace`], leaving out damaged chunks with a warning when `skip_bad_chunks`.
fn open_trace_with(path: &Path, skip_bad_chunks: bool) -> Result<Trace, ExitCode> {
    match Trace::open_with(path, ReadOptions { skip_bad_chunks }) {
        Ok(t) => {
            if let Some(info) = t.truncated() {
                eprintln!("warning: {}: {info}", path.display());
            }
            for s in t.skipped() {
                eprintln!("warning: {}: {s}", path.display());
            }
            Ok(t)
        }
        Err(e) => {
            eprintln!("error: {e}");
            Err(ExitCode::from(2))
        }
    }
}
