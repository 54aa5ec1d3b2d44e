//! Subcommands that live in the library so they can be tested and reused; the
//! `dfc` binary parses their argument structs and calls their `run`.
//!
//! Exit codes: 0 success, 1 a finding (e.g. traces differ), 2 usage or I/O error.

pub mod cora;
pub mod diff;
pub mod events;
pub mod export;
pub mod plot;
pub mod run;

use std::path::Path;
use std::process::ExitCode;

use crate::trace::Trace;

/// Open a trace for a subcommand: on error print it and give exit code 2; warn
/// on stderr when the file was cut short.
fn open_trace(path: &Path) -> Result<Trace, ExitCode> {
    match Trace::open(path) {
        Ok(t) => {
            if let Some(info) = t.truncated() {
                eprintln!("warning: {}: {info}", path.display());
            }
            Ok(t)
        }
        Err(e) => {
            eprintln!("error: {e}");
            Err(ExitCode::from(2))
        }
    }
}
