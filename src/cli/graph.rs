//! `dfc graph FILE`: the flattened dependency graph as Graphviz DOT.

use std::path::PathBuf;
use std::process::ExitCode;

use dfc::compile;

/// Print the flattened dependency graph as Graphviz DOT (pipe into `dot -Tsvg`).
#[derive(Debug, Clone, clap::Args)]
pub(crate) struct GraphArgs {
    /// Architecture file.
    pub(crate) file: PathBuf,
}

/// Run `dfc graph`: exit 0 with the DOT on stdout, 1 when the file has errors,
/// 2 when it cannot be read.
pub(crate) fn run(args: &GraphArgs) -> ExitCode {
    let (compiled, diags) = compile::check_file(&args.file, None);
    match compiled {
        Some(c) => {
            if !diags.items.is_empty() {
                eprint!("{}", diags.render());
            }
            print!("{}", compile::graph::to_dot(&c.graph, &c.plan.name));
            ExitCode::SUCCESS
        }
        None => {
            eprint!("{}", diags.render());
            ExitCode::from(if compile::is_io_failure(&diags) { 2 } else { 1 })
        }
    }
}
