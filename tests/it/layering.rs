//! The stages name only the stages below them (ARCHITECTURE.md, "Layers"): the
//! test reads the sources and fails when a file of one stage names a stage it
//! must not, by a `crate::` path or a `use crate::{...}` group.

use std::collections::BTreeSet;
use std::path::Path;

use crate::common::repo;

/// Each stage and the stages it must not name.
const FORBIDDEN: &[(&str, &[&str])] = &[
    (
        "diag",
        &[
            "spec", "compile", "plan", "runtime", "world", "trace", "plot", "cli", "thesis",
        ],
    ),
    (
        "spec",
        &[
            "compile", "plan", "runtime", "world", "trace", "plot", "cli", "thesis",
        ],
    ),
    (
        "compile",
        &["runtime", "world", "trace", "plot", "cli", "thesis", "live"],
    ),
    (
        "plan",
        &[
            "spec", "compile", "runtime", "world", "trace", "plot", "cli", "thesis",
        ],
    ),
    (
        "runtime",
        &["spec", "compile", "trace", "plot", "cli", "thesis", "live"],
    ),
    (
        "world",
        &[
            "spec", "compile", "runtime", "trace", "plot", "cli", "thesis", "live",
        ],
    ),
    ("trace", &["spec", "compile", "cli", "thesis", "live"]),
    ("campaign", &["spec", "compile", "trace", "cli", "live"]),
    // A live run's server and worker sit beside the trace recorder: they read
    // what the runtime publishes and recompile through the compiler, never the
    // command line's.
    ("live", &["spec", "cli", "thesis", "campaign", "plot"]),
    (
        "plot",
        &[
            "spec", "compile", "plan", "runtime", "world", "trace", "cli", "thesis",
        ],
    ),
    // The facade embedders call (the Python package) strings the stages
    // together; it never goes through the command line or a live session.
    ("api", &["cli", "live"]),
];

/// The facade sits above every stage of [`FORBIDDEN`]: none of them names it.
const ABOVE_ALL: &str = "api";

/// The top-level modules a source text names through `crate::`.
fn named_stages(text: &str) -> BTreeSet<String> {
    let code: String = text
        .lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n");
    let mut out = BTreeSet::new();
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect()
    };
    for (i, _) in code.match_indices("crate::") {
        let rest = &code[i + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            // `use crate::{a::b, c, d::{e, f}}`: the first segment of each item.
            let mut depth = 0;
            let mut item_start = true;
            for (k, ch) in group.char_indices() {
                match ch {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => item_start = true,
                    c if item_start && c.is_ascii_alphabetic() => {
                        out.insert(ident(&group[k..]));
                        item_start = false;
                    }
                    _ => {}
                }
            }
        } else {
            out.insert(ident(rest));
        }
    }
    out
}

fn sources(stage: &str) -> Vec<(String, String)> {
    let mut files = Vec::new();
    let file = repo(&format!("src/{stage}.rs"));
    if file.is_file() {
        files.push(file);
    }
    let mut dirs = vec![repo(&format!("src/{stage}"))];
    while let Some(d) = dirs.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in rd {
            let p = e.unwrap().path();
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                files.push(p);
            }
        }
    }
    files
        .into_iter()
        .map(|p| {
            let rel = p.strip_prefix(repo("")).unwrap_or(&p).display().to_string();
            (rel, std::fs::read_to_string(&p).unwrap())
        })
        .collect()
}

#[test]
fn stages_name_only_the_stages_below_them() {
    let mut found = Vec::new();
    let mut files = 0;
    for (stage, forbidden) in FORBIDDEN {
        for (path, text) in sources(stage) {
            files += 1;
            for named in named_stages(&text) {
                if forbidden.contains(&named.as_str())
                    || (named == ABOVE_ALL && *stage != ABOVE_ALL)
                {
                    found.push(format!("{path} ({stage}) names {named}"));
                }
            }
        }
    }
    assert!(files > 40, "only {files} source files read");
    assert!(found.is_empty(), "layering broken:\n{}", found.join("\n"));
}

#[test]
fn the_reader_sees_paths_and_use_groups() {
    let text = "use crate::plan::{A, B};\nuse crate::{runtime::x, world};\n// crate::compile in a comment\nlet x = crate::trace::f();";
    let named: Vec<String> = named_stages(text).into_iter().collect();
    assert_eq!(named, ["plan", "runtime", "trace", "world"]);
    assert!(Path::new(&repo("src/lib.rs")).is_file());
}

/// The command line belongs to the binary (`src/main.rs` declares `mod cli`), not
/// to the library: it reaches the library through its public API only.
#[test]
fn the_command_line_is_the_binarys_not_the_librarys() {
    let declares_cli = |path: &str| {
        std::fs::read_to_string(repo(path))
            .unwrap()
            .lines()
            .map(|l| l.trim_start())
            .any(|l| l.strip_prefix("pub ").unwrap_or(l).starts_with("mod cli"))
    };
    assert!(
        !declares_cli("src/lib.rs"),
        "src/lib.rs declares a cli module"
    );
    assert!(
        declares_cli("src/main.rs"),
        "src/main.rs does not declare mod cli"
    );
}
