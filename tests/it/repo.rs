//! Keeps the repository's documents true: the paths ARCHITECTURE.md names exist,
//! the checked-in schema is what `dfc schema` prints, and every architecture file
//! starts with a `#:schema` line.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn toml_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            toml_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "toml") {
            out.push(p);
        }
    }
}

#[test]
fn architecture_md_names_only_existing_paths() {
    let text = std::fs::read_to_string(root().join("ARCHITECTURE.md")).unwrap();
    let mut checked = 0;
    for (i, chunk) in text.split('`').enumerate() {
        // Odd chunks are inside backticks.
        if i % 2 == 0 || chunk.contains(' ') || !chunk.contains('/') {
            continue;
        }
        let path = chunk.trim_end_matches('/');
        if path.contains('*') {
            let dir = path.split('*').next().unwrap();
            assert!(
                root().join(dir).exists(),
                "ARCHITECTURE.md names {chunk}, but {dir} does not exist"
            );
        } else {
            assert!(
                root().join(path).exists(),
                "ARCHITECTURE.md names {chunk}, which does not exist"
            );
        }
        checked += 1;
    }
    assert!(
        checked >= 10,
        "only {checked} paths found: is the test still reading the file right?"
    );
}

#[test]
fn checked_in_schema_is_current() {
    let on_disk = std::fs::read_to_string(root().join("schemas/architecture.schema.json")).unwrap();
    assert!(
        on_disk == dfc::spec::json_schema(),
        "schemas/architecture.schema.json is stale: run `cargo run -- schema > schemas/architecture.schema.json`"
    );
}

#[test]
fn every_architecture_file_declares_its_schema() {
    let mut files = Vec::new();
    toml_files(&root().join("architectures"), &mut files);
    assert!(!files.is_empty());
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        let first = text.lines().next().unwrap_or("");
        assert!(
            first.starts_with("#:schema "),
            "{} does not start with a #:schema line",
            f.display()
        );
        let rel = first.trim_start_matches("#:schema ").trim();
        let schema = f.parent().unwrap().join(rel);
        assert!(
            schema.exists(),
            "{}: #:schema points at {}, which does not exist",
            f.display(),
            schema.display()
        );
    }
}
