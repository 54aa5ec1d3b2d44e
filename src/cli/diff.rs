//! `dfc diff A B [--atol X] [--rtol Y] [--channels GLOB]`.

use std::path::PathBuf;
use std::process::ExitCode;

use dfc::trace::Selector;
use dfc::trace::diff::{DiffOptions, diff};

/// Compare two traces: exit 0 when every shared channel agrees within
/// |a − b| ≤ atol + rtol·max(|a|, |b|), the world's events match and neither
/// ends before the other, else 1.
#[derive(Debug, Clone, clap::Args)]
pub(crate) struct DiffArgs {
    /// First trace.
    pub(crate) a: PathBuf,
    /// Second trace.
    pub(crate) b: PathBuf,
    /// Absolute tolerance.
    #[arg(long, default_value_t = 1e-9)]
    pub(crate) atol: f64,
    /// Relative tolerance.
    #[arg(long, default_value_t = 1e-9)]
    pub(crate) rtol: f64,
    /// Compare only channels matching these globs (`*`, `?`; comma-separated or repeated).
    #[arg(long)]
    pub(crate) channels: Vec<String>,
    /// Leave out damaged chunks (a CRC or size that does not match) with a warning,
    /// instead of failing.
    #[arg(long)]
    pub(crate) skip_bad_chunks: bool,
}

/// Run `dfc diff`.
pub(crate) fn run(args: &DiffArgs) -> ExitCode {
    let (a, b) = match (
        super::open_trace_with(&args.a, args.skip_bad_chunks),
        super::open_trace_with(&args.b, args.skip_bad_chunks),
    ) {
        (Ok(a), Ok(b)) => (a, b),
        (Err(c), _) | (_, Err(c)) => return c,
    };
    if [args.atol, args.rtol]
        .iter()
        .any(|x| x.is_nan() || *x < 0.0)
    {
        eprintln!("error: --atol and --rtol must be non-negative numbers");
        return ExitCode::from(2);
    }
    let opts = DiffOptions {
        atol: args.atol,
        rtol: args.rtol,
        channels: Selector::new(&args.channels),
        ..DiffOptions::default()
    };
    let report = diff(&a, &b, &opts);
    print!(
        "{}",
        report.render(&args.a.display().to_string(), &args.b.display().to_string())
    );
    if report.agrees() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}
