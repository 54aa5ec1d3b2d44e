//! `docs/diagnostics.md` is generated from the `Code` enum (what triggers each
//! code) and the bad corpus (a minimal file that does, what `dfc check` prints for
//! it, and its fix): this test fails when the page is not what the code and the
//! corpus give; `DFC_BLESS=1 cargo test diagnostics_doc` rewrites it.

use std::fmt::Write as _;
use std::path::Path;

use dfc::diag::Code;

use super::bad_corpus::{TestWorld, manifest, run_case_in};
use crate::common::{golden::BLESS_VAR, repo};

fn generate() -> String {
    let cases = manifest().case;
    let world = TestWorld::new();
    let mut out = String::from(
        "# Diagnostics\n\n\
         Every problem `dfc check` reports carries a stable code. This page is generated \
         from the `Code` enum (`src/diag.rs`) and the bad corpus (`tests/bad/`, one \
         problem per file): for each code, what triggers it, a minimal file that does, \
         what `dfc check` prints for it, and the fix. `cargo test diagnostics_doc` keeps \
         it current; `DFC_BLESS=1 cargo test diagnostics_doc` rewrites it.\n\n",
    );
    for code in Code::ALL {
        let _ = writeln!(out, "- [`{code}`](#{}) — {}", anchor(*code), code.summary());
    }
    for code in Code::ALL {
        if *code == Code::Internal {
            // No file triggers it unless dfc has a bug: no corpus case to show.
            let _ = writeln!(
                out,
                "\n## {}\n\n{} (error)\n\nNo file should trigger it: a file that does has \
                 found a bug in dfc's checker.\n",
                code.as_str(),
                code.summary()
            );
            continue;
        }
        let c = cases
            .iter()
            .find(|c| c.code == code.as_str())
            .unwrap_or_else(|| panic!("{code} has no case in tests/bad/expected.toml"));
        let _ = writeln!(out, "\n## {}\n", code.as_str());
        let _ = writeln!(out, "{} ({})\n", code.summary(), c.severity);
        let file = format!("tests/bad/{}", c.file);
        let diags = run_case_in(Path::new("tests/bad"), c, &world);
        match std::fs::read(repo(&file)) {
            Ok(bytes) if !bytes.contains(&0) => {
                let text = String::from_utf8_lossy(&bytes);
                let _ = writeln!(
                    out,
                    "`{file}`{}:\n\n```toml\n{}\n```\n",
                    excerpt_note(&text),
                    excerpt(&text, &diags)
                );
            }
            Ok(_) => {
                let _ = writeln!(out, "`{file}` (a binary file).\n");
            }
            Err(_) => {
                let _ = writeln!(out, "`{file}` (a file that does not exist).\n");
            }
        }
        let shown = diags.render();
        let _ = writeln!(out, "```text\n{}\n```\n", shown.trim_end());
        let hint = diags
            .items
            .first()
            .and_then(|d| d.hint.clone())
            .unwrap_or_else(|| "see the message".to_owned());
        let _ = writeln!(out, "**Fix:** {hint}");
    }
    out
}

/// Files longer than this are shown around the problem only.
const SHOWN_LINES: usize = 40;

fn excerpt_note(text: &str) -> &'static str {
    if text.lines().count() > SHOWN_LINES {
        " (excerpt)"
    } else {
        ""
    }
}

/// The whole file, or for a long one the lines around the primary label.
fn excerpt(text: &str, d: &dfc::diag::Diagnostics) -> String {
    let lines: Vec<&str> = text.trim_end().lines().collect();
    if lines.len() <= SHOWN_LINES {
        return lines.join("\n");
    }
    let at = d
        .items
        .first()
        .and_then(|x| x.primary.as_ref())
        .map_or(1, |p| d.sources.line_col(p.file, p.span.start).0);
    let (lo, hi) = (at.saturating_sub(4), (at + 3).min(lines.len()));
    let mut shown = Vec::new();
    if lo > 0 {
        shown.push("# ...".to_owned());
    }
    shown.extend(lines[lo..hi].iter().map(|l| (*l).to_owned()));
    if hi < lines.len() {
        shown.push("# ...".to_owned());
    }
    shown.join("\n")
}

/// GitHub's anchor of a `## dfc::code` heading.
fn anchor(code: Code) -> String {
    code.as_str().replace("::", "")
}

#[test]
fn diagnostics_catalogue_is_current() {
    let fresh = generate();
    let path = repo("docs/diagnostics.md");
    if std::env::var_os(BLESS_VAR).is_some() {
        std::fs::write(&path, &fresh).unwrap();
        return;
    }
    let on_disk = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        on_disk == fresh,
        "docs/diagnostics.md is stale: {BLESS_VAR}=1 cargo test diagnostics_doc"
    );
}
