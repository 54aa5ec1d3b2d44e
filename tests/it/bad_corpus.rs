//! The bad-architecture corpus (tests/bad/, manifest tests/bad/expected.toml): every
//! case yields exactly its one diagnostic, at the expected line, with the expected
//! severity; every code the compiler can emit has a case; module mistakes are
//! reported once per use site; and every shipped architecture checks clean.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use dfc::compile::{Diagnostics, Severity, WorldPorts, check_file, check_source};
use dfc::diag::{Code, FileId};
use dfc::world::PortDecl;
use serde::Deserialize;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    pub case: Vec<Case>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    pub file: String,
    pub code: String,
    line: Option<usize>,
    pub severity: String,
    #[serde(rename = "in")]
    primary_in: Option<String>,
    #[serde(default)]
    trace: Vec<usize>,
    hint: Option<String>,
    #[serde(default)]
    world: bool,
}

fn bad_dir() -> PathBuf {
    Path::new(ROOT).join("tests/bad")
}

pub fn manifest() -> Manifest {
    let text = std::fs::read_to_string(bad_dir().join("expected.toml")).expect("manifest");
    toml::from_str(&text).expect("manifest parses")
}

/// The only world the corpus knows: what `world = true` cases are checked against.
pub struct TestWorld {
    sensors: Vec<PortDecl>,
    motors: Vec<PortDecl>,
    arrays: Vec<dfc::plan::ArrayPortDecl>,
}

impl TestWorld {
    pub fn new() -> Self {
        Self {
            sensors: vec![
                PortDecl::new("ball.tim", "s", "time to impact"),
                PortDecl::new("arm.x", "m", "end-effector position"),
            ],
            motors: vec![PortDecl::new("arm.x_cmd", "m", "end-effector command")],
            // A camera's salience along x: 21 samples over [0, 1] m.
            arrays: vec![dfc::plan::ArrayPortDecl {
                name: "camera.row".into(),
                unit: "1".into(),
                axes: vec![dfc::plan::DimPlan {
                    name: "x".into(),
                    min: 0.0,
                    max: 1.0,
                    samples: 21,
                    unit: "m".into(),
                }],
                doc: "salience along x".into(),
            }],
        }
    }
    fn ports(&self) -> WorldPorts<'_> {
        WorldPorts {
            name: "test",
            sensors: &self.sensors,
            motors: &self.motors,
            arrays: &self.arrays,
        }
    }
}

fn run_case(c: &Case, world: &TestWorld) -> Diagnostics {
    run_case_in(&bad_dir(), c, world)
}

/// Check case `c` found in `dir` (as given: a relative `dir` gives relative paths
/// in the messages).
pub fn run_case_in(dir: &Path, c: &Case, world: &TestWorld) -> Diagnostics {
    let path = dir.join(&c.file);
    if dfc::robot::description::is_robot_file(&path) {
        return dfc::robot::description::check_file(&path).1;
    }
    let ports = c.world.then(|| world.ports());
    if c.world {
        let text = std::fs::read_to_string(&path).expect("world cases are text");
        check_source(&path, text, ports).1
    } else {
        check_file(&path, ports).1
    }
}

/// Check one case; `Err` says what is wrong with it.
fn verify(c: &Case, world: &TestWorld) -> Result<(), String> {
    let diags = run_case(c, world);
    let rendered = diags.render();
    let [d] = diags.items.as_slice() else {
        return Err(format!(
            "expected exactly one diagnostic, got {}:\n{rendered}",
            diags.items.len()
        ));
    };
    if d.code.as_str() != c.code {
        return Err(format!("expected {}, got:\n{rendered}", c.code));
    }
    let severity = match d.severity {
        Severity::Error => "error",
        Severity::Warning => "warning",
    };
    if severity != c.severity {
        return Err(format!("expected a {}, got:\n{rendered}", c.severity));
    }
    if let Some(h) = &c.hint
        && !d.hint.as_deref().unwrap_or("").contains(h.as_str())
    {
        return Err(format!("hint should contain {h:?}:\n{rendered}"));
    }
    match (&d.primary, c.line) {
        (None, None) => {}
        (None, Some(_)) => return Err(format!("no primary label:\n{rendered}")),
        (Some(_), None) => return Err(format!("unexpected primary label:\n{rendered}")),
        (Some(p), Some(line)) => {
            let path = diags.sources.path(p.file);
            let want = bad_dir().join(c.primary_in.as_deref().unwrap_or(&c.file));
            if Path::new(path) != want {
                return Err(format!("primary label in {path}, not {}", want.display()));
            }
            let text = diags.sources.text(p.file);
            if p.span.start > p.span.end || p.span.end > text.len() {
                return Err(format!("span {:?} outside the file", p.span));
            }
            let (l, col) = diags.sources.line_col(p.file, p.span.start);
            if l != line {
                return Err(format!("expected line {line}, got {l}:\n{rendered}"));
            }
            let place = format!("{path}:{l}:{col}");
            if !rendered.contains(&place) {
                return Err(format!("rendered text lacks {place}:\n{rendered}"));
            }
            // The machine-readable form says the same.
            let json = diags.to_json();
            let j = &json["diagnostics"][0];
            if j["code"] != c.code.as_str()
                || j["line"] != line
                || j["column"] != col
                || j["file"] != path
                || j["severity"] != c.severity.as_str()
            {
                return Err(format!("JSON disagrees: {j}"));
            }
        }
    }
    let trace: Vec<usize> = d
        .trace
        .iter()
        .map(|t| diags.sources.line_col(t.file, t.span.start).0)
        .collect();
    if trace != c.trace {
        return Err(format!(
            "expected trace lines {:?}, got {trace:?}:\n{rendered}",
            c.trace
        ));
    }
    // The outermost frame is the `use` in the case file itself.
    if let Some(outer) = d.trace.last() {
        let p = diags.sources.path(outer.file);
        if Path::new(p) != bad_dir().join(&c.file) {
            return Err(format!("outermost trace frame in {p}, not the case file"));
        }
    }
    Ok(())
}

#[test]
fn every_case_yields_exactly_its_diagnostic() {
    let m = manifest();
    assert!(m.case.len() >= 36, "only {} cases", m.case.len());
    let world = TestWorld::new();
    let failures: Vec<String> = m
        .case
        .iter()
        .filter_map(|c| verify(c, &world).err().map(|e| format!("{}: {e}", c.file)))
        .collect();
    assert!(
        failures.is_empty(),
        "{} of {} cases fail:\n\n{}",
        failures.len(),
        m.case.len(),
        failures.join("\n")
    );
}

#[test]
fn every_case_file_is_in_the_manifest() {
    let listed: BTreeSet<String> = manifest().case.into_iter().map(|c| c.file).collect();
    for e in std::fs::read_dir(bad_dir()).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        if name.ends_with(".toml") && name != "expected.toml" {
            assert!(listed.contains(&name), "{name} has no manifest entry");
        }
    }
    assert!(
        !bad_dir().join("does_not_exist.toml").exists(),
        "the dfc::io case relies on this file being absent"
    );
}

/// Every [`Code`] that the parser or the compiler names somewhere (a variant that
/// nothing raises is dead and has no business in the catalogue).
fn emitted_codes() -> BTreeSet<String> {
    let mut text = String::new();
    let mut dirs = vec![
        Path::new(ROOT).join("src/compile"),
        Path::new(ROOT).join("src/spec"),
        Path::new(ROOT).join("src/robot"),
    ];
    while let Some(dir) = dirs.pop() {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                text += &std::fs::read_to_string(&p).unwrap();
            }
        }
    }
    Code::ALL
        .iter()
        .filter(|c| {
            let name = format!("Code::{c:?}");
            text.match_indices(&name)
                .any(|(i, _)| !text[i + name.len()..].starts_with(|ch: char| ch.is_alphanumeric()))
        })
        .map(|c| c.as_str().to_string())
        .collect()
}

#[test]
fn every_code_has_a_case() {
    let emitted = emitted_codes();
    let all: BTreeSet<String> = Code::ALL.iter().map(|c| c.as_str().to_string()).collect();
    let dead: Vec<&String> = all.difference(&emitted).collect();
    assert!(dead.is_empty(), "codes nothing raises: {dead:?}");
    let covered: BTreeSet<String> = manifest().case.into_iter().map(|c| c.code).collect();
    // No file raises dfc::internal unless the checker has a bug.
    let internal = Code::Internal.as_str().to_string();
    let missing: Vec<&String> = emitted
        .difference(&covered)
        .filter(|c| **c != internal)
        .collect();
    assert!(missing.is_empty(), "codes without a case: {missing:?}");
    let unknown: Vec<&String> = covered.difference(&emitted).collect();
    assert!(
        unknown.is_empty(),
        "cases expect codes never emitted: {unknown:?}"
    );
}

/// An entry file using `module` twice, as `first` and `second`.
fn used_twice(module: &str) -> String {
    format!(
        r#"[architecture]
name = "twice"
dt = 0.02

[use.first]
module = "modules/{module}"

[use.second]
module = "modules/{module}"
"#
    )
}

fn assert_once_per_use(module: &str, code: &str, line_in_module: usize) {
    let entry = bad_dir().join("used_twice.toml");
    let (compiled, diags) = check_source(&entry, used_twice(module), None);
    assert!(compiled.is_none());
    let rendered = diags.render();
    assert_eq!(diags.items.len(), 2, "{rendered}");
    let mut use_lines = Vec::new();
    for d in &diags.items {
        assert_eq!(d.code.as_str(), code, "{rendered}");
        let p = d.primary.as_ref().expect("placed");
        assert!(diags.sources.path(p.file).ends_with(module));
        assert_eq!(
            diags.sources.line_col(p.file, p.span.start).0,
            line_in_module
        );
        let [frame] = d.trace.as_slice() else {
            panic!("one frame expected:\n{rendered}");
        };
        assert_eq!(diags.sources.path(frame.file), entry.display().to_string());
        use_lines.push(diags.sources.line_col(frame.file, frame.span.start).0);
    }
    use_lines.sort();
    assert_eq!(use_lines, [5, 8], "{rendered}");
    assert!(rendered.contains("while expanding `first`"), "{rendered}");
    assert!(rendered.contains("while expanding `second`"), "{rendered}");
}

#[test]
fn a_module_mistake_is_reported_once_per_use_site() {
    assert_once_per_use("bad_key.toml", "dfc::unknown-key", 8);
}

#[test]
fn a_module_syntax_error_is_reported_once_per_use_site() {
    assert_once_per_use("syntax.toml", "dfc::toml-syntax", 5);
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
fn every_shipped_architecture_checks_clean() {
    let mut files = Vec::new();
    toml_files(&Path::new(ROOT).join("architectures"), &mut files);
    files.sort();
    let mut modules = BTreeSet::new();
    let mut used = BTreeSet::new();
    let mut architectures = 0;
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        let (parsed, diags) = dfc::spec::parse_file(FileId(0), &text);
        assert!(diags.is_empty(), "{}: {diags:#?}", f.display());
        if parsed.module.is_some() {
            modules.insert(f.canonicalize().unwrap());
            continue;
        }
        architectures += 1;
        let (compiled, diags) = check_file(f, None);
        assert!(
            diags.items.is_empty(),
            "{} does not check clean:\n{}",
            f.display(),
            diags.render()
        );
        assert!(compiled.is_some(), "{}", f.display());
        for (_, p, _) in diags.sources.iter() {
            used.insert(Path::new(p).canonicalize().unwrap());
        }
    }
    assert!(architectures >= 1, "no architecture in architectures/");
    let unused: Vec<_> = modules.difference(&used).collect();
    assert!(
        unused.is_empty(),
        "module files no architecture compiles: {unused:?}"
    );
}

#[test]
fn silencing_counts_the_strongest_excitatory_input_not_the_sum() {
    // 'a' is excited by 'x' (6) and 'y' (3), which need not be on together: the
    // inhibition must beat 4 + 6 − 5 = 5, not 4 + 9 − 5 = 8. A task node (constant
    // input above |h|) is on all the time, so its excitation adds.
    let arch = |inhibition: f64, tonic_y: bool| {
        format!(
            "[architecture]\nname = \"s\"\ndt = 0.02\n[node.x]\n[node.y]\n{}[node.a]\nself = 4.0\n\
             [[couple]]\nfrom = \"x\"\nto = \"a\"\nweight = 6.0\n\
             [[couple]]\nfrom = \"y\"\nto = \"a\"\nweight = 3.0\n\
             [[couple]]\nfrom = \"x\"\nto = \"a\"\nweight = {inhibition}\nsilences = true\n",
            if tonic_y { "input = 6.0\n" } else { "" }
        )
    };
    let path = bad_dir().join("inline.toml");
    let errors = |text: String| check_source(&path, text, None).1.error_count();
    assert_eq!(errors(arch(-5.5, false)), 0);
    assert_eq!(errors(arch(-4.5, false)), 1);
    assert_eq!(
        errors(arch(-7.5, true)),
        1,
        "a tonic 'y' is always on: 4 + 6 + 3 − 5 = 8"
    );
    assert_eq!(errors(arch(-8.5, true)), 0);
}

/// The rendered diagnostic of corpus case `file`, which must be its only one.
fn rendered_case(file: &str) -> String {
    let m = manifest();
    let c = m.case.iter().find(|c| c.file == file).expect("case");
    let diags = run_case(c, &TestWorld::new());
    assert_eq!(diags.items.len(), 1, "{}", diags.render());
    diags.render()
}

#[test]
fn a_dimension_bound_at_a_use_site_is_reported_there_once() {
    let r = rendered_case("module_bound_dimension_unknown.toml");
    assert!(
        r.contains("the dimension 'aperture' bound to `dim` does not exist"),
        "{r}"
    );
    // At the binding, with both of the module's uses of `$dim` beside it only
    // once (one binding, one diagnostic).
    assert!(r.contains("module_bound_dimension_unknown.toml:13:"), "{r}");
    // (the module's fields span `$dim` at lines 29 and 35; one is shown)
    assert!(
        r.contains("lib/eb.toml:29:") ^ r.contains("lib/eb.toml:35:"),
        "{r}"
    );
    assert!(r.contains("`$dim` is used here as a dimension"), "{r}");
    assert!(!r.contains("pass outside names in"), "{r}");
    // Suggestions are dimensions only.
    let r = rendered_case("unknown_dimension_kind.toml");
    assert!(!r.contains("'colour'"), "a field is no dimension:\n{r}");
}

#[test]
fn a_unit_mismatch_through_a_parameter_names_the_sensor_and_its_line() {
    let r = rendered_case("unit_through_param.toml");
    assert!(r.contains("(sensor 'hand.x') is in 'cm'"), "{r}");
    // The sensor's unit and the binding, each with its place.
    assert!(r.contains("unit_through_param.toml:8:"), "{r}");
    assert!(r.contains("sensor 'hand.x' is in 'cm'"), "{r}");
    assert!(r.contains("unit_through_param.toml:18:"), "{r}");
    assert!(r.contains("`target` is bound to 'hand.x' here"), "{r}");
}

#[test]
fn after_a_syntax_error_the_other_tables_are_still_checked() {
    // [node.b] is damaged; [node.c]'s coupling from 'b' goes into it (skipped),
    // the one from 'nowhere' names nothing (reported).
    let text = "[architecture]\nname = \"s\"\ndt = 0.02\n\
                [node.b]\nself =\n\
                [node.c]\nself = 4.0\ninput = 6.0\n\
                [[couple]]\nfrom = \"b\"\nto = \"c\"\nweight = 1.0\n\
                [[couple]]\nfrom = \"nowhere\"\nto = \"c\"\nweight = 1.0\n";
    let (compiled, diags) = check_source(&bad_dir().join("inline.toml"), text.into(), None);
    assert!(compiled.is_none());
    let codes: Vec<&str> = diags.items.iter().map(|d| d.code.as_str()).collect();
    assert_eq!(
        codes,
        ["dfc::toml-syntax", "dfc::unknown-element"],
        "{}",
        diags.render()
    );
    assert!(diags.items[1].message.contains("'nowhere'"));
    // Without a readable [architecture] nothing more is checked.
    let text = "[architecture]\nname = \"s\ndt = 0.02\n[[couple]]\nfrom = \"x\"\nto = \"y\"\nweight = 1.0\n";
    let (_, diags) = check_source(&bad_dir().join("inline.toml"), text.into(), None);
    assert_eq!(diags.items.len(), 1, "{}", diags.render());
}
