//! `dfc schema [--robot]`: the JSON Schema of the architecture format, or of
//! robot description files.

use std::process::ExitCode;

/// Print the JSON Schema of the architecture format (editors with TOML schema
/// support validate and complete architecture files with it).
#[derive(Debug, Clone, clap::Args)]
pub(crate) struct SchemaArgs {
    /// The schema of robot description files (robots/*.toml) instead.
    #[arg(long)]
    pub(crate) robot: bool,
}

/// Run `dfc schema`.
pub(crate) fn run(args: &SchemaArgs) -> ExitCode {
    if args.robot {
        print!("{}", dfc::robot::description::json_schema());
    } else {
        print!("{}", dfc::spec::json_schema());
    }
    ExitCode::SUCCESS
}
