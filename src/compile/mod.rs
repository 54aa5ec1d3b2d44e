//! The compiler: architecture files → validated dependency graph → [`Plan`].
//!
//! ```text
//! parse (spec::parse_file, spans kept) → expand (modules, sugar, defaults)
//!   → check (resolve names, validate, petgraph graph) → lower (Plan)
//! ```
//! Every stage returns all of its diagnostics and carries on where it safely can;
//! lowering takes the checker's `Checked` proof, so it cannot run on an invalid
//! architecture.

mod check;
mod expand;
pub mod graph;
mod ir;
mod lower;
pub mod tune;

use std::path::Path;

use crate::diag::Code;
pub use crate::diag::{Diagnostic, Diagnostics, Severity};
pub use check::WorldPorts;

use crate::plan::Plan;

/// A successful compilation: the plan, its graph, and any warnings.
#[derive(Debug)]
pub struct Compiled {
    /// The lowered plan.
    pub plan: Plan,
    /// The flattened dependency graph.
    pub graph: graph::Graph,
}

/// Compile an architecture file into a [`Plan`]. Warnings are dropped; use
/// [`check_file`] to see them.
pub fn compile(path: impl AsRef<Path>) -> Result<Plan, Diagnostics> {
    let (compiled, diags) = check_file(path.as_ref(), None);
    compiled.map(|c| c.plan).ok_or(diags)
}

/// Compile and report everything: the result when there is no error, and all
/// diagnostics (errors and warnings) in source order. With `world`, the ports are
/// checked against the world's.
pub fn check_file(path: &Path, world: Option<WorldPorts<'_>>) -> (Option<Compiled>, Diagnostics) {
    let text = match expand::read_text(path) {
        Ok(t) => t,
        Err(msg) => {
            let mut d = Diagnostics::default();
            d.items.push(
                Diagnostic::error(Code::Io, msg)
                    .hint("give the path of an architecture .toml file"),
            );
            return (None, d);
        }
    };
    check_source(path, text, world)
}

/// Like [`check_file`] for text already in memory (`path` names it in messages and
/// anchors relative module paths).
pub fn check_source(
    path: &Path,
    text: String,
    world: Option<WorldPorts<'_>>,
) -> (Option<Compiled>, Diagnostics) {
    match tune::Expanded::from_source(path, text) {
        Ok(ex) => {
            let (tuned, diags) = ex.check(world, &Default::default());
            (tuned.map(|t| t.compiled), diags)
        }
        Err(diags) => (None, diags),
    }
}

/// Whether `path`'s diagnostics are an I/O failure rather than problems in the file
/// (for exit code 2).
pub fn is_io_failure(d: &Diagnostics) -> bool {
    d.items.iter().any(|d| d.code == Code::Io)
}
