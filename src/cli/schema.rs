//! `dfc schema`: the JSON Schema of the architecture format.

use std::process::ExitCode;

/// Print the JSON Schema of the architecture format (editors with TOML schema
/// support validate and complete architecture files with it).
#[derive(Debug, Clone, clap::Args)]
pub struct SchemaArgs {}

/// Run `dfc schema`.
pub fn run(_args: &SchemaArgs) -> ExitCode {
    print!("{}", crate::spec::json_schema());
    ExitCode::SUCCESS
}
