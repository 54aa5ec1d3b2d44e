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

use crate::plan::{Plan, SourceFile};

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
    let (compiled, mut diags) = check_file(path.as_ref(), None);
    match compiled {
        Some(c) => Ok(c.plan),
        None => {
            if !diags.has_errors() {
                // A module file checks clean on its own but has nothing to run.
                diags.items.push(
                    Diagnostic::error(
                        Code::MissingHeader,
                        format!(
                            "{} is a module file: it has no [architecture] to run",
                            path.as_ref().display()
                        ),
                    )
                    .hint("run an architecture that uses it with [use.NAME] module = \"...\""),
                );
            }
            Err(diags)
        }
    }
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
    let ex = expand::Expander::run(path, text);
    let mut diags = Diagnostics {
        sources: ex.sources,
        items: ex.diags,
    };
    // Without a readable header (`[architecture]`, `[defaults]`) only the tables
    // that could be read were reported; anything further would guess at the rest.
    // After a syntax error elsewhere the other tables are checked, and what
    // referred into the damaged one is left unresolved silently.
    if ex.unreadable {
        diags.sort();
        return (None, diags);
    }
    // Expansion errors do not stop the checks of everything that expanded.
    let expanded = !diags.has_errors();
    let (checked, mut more) = check::check(ex.ir, world, expanded && !ex.module_entry);
    diags.items.append(&mut more);
    diags.sort();
    let Some(checked) = checked.filter(|_| expanded && !ex.module_entry) else {
        return (None, diags);
    };
    let sources = diags
        .sources
        .iter()
        .map(|(_, p, t)| SourceFile {
            path: p.to_string(),
            text: t.to_string(),
        })
        .collect();
    let plan = lower::lower(&checked, sources);
    let graph = graph::build(&checked);
    (Some(Compiled { plan, graph }), diags)
}

/// Whether `path`'s diagnostics are an I/O failure rather than problems in the file
/// (for exit code 2).
pub fn is_io_failure(d: &Diagnostics) -> bool {
    d.items.iter().any(|d| d.code == Code::Io)
}

#[cfg(test)]
mod send_tests {
    /// The IR and the tunable-parameter expansion may cross threads (a tuner's
    /// workers, a second front end): they share by `Arc`, not `Rc`.
    #[test]
    fn the_ir_and_the_tunable_expansion_are_send_and_sync() {
        fn send_sync<T: Send + Sync>() {}
        send_sync::<super::ir::Ir>();
        send_sync::<super::tune::Expanded>();
    }
}
