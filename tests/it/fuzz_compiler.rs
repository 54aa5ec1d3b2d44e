//! The compiler never panics: on arbitrary bytes and text, and on structured
//! mutations of the shipped architectures (written beside copies of
//! architectures/lib so module resolution still works), `check_file` returns
//! normally, and every diagnostic points inside its file.

use std::ops::Range;
use std::path::{Path, PathBuf};

use dfc::compile::{Compiled, Diagnostics, check_file, check_source};
use dfc::plan::{Dynamics, InputPlan, Plan, Signal, TimingReads};
use proptest::prelude::*;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// A fresh scratch directory for one test function (tests run in parallel).
fn scratch(name: &str) -> PathBuf {
    crate::common::scratch(&format!("fuzz-{name}"))
}

/// What "every number in range" (the `Checked` proof) promises of a plan: the
/// runtime can integrate it without dividing by zero or starting from NaN.
fn plan_in_range(p: &Plan) -> Result<(), String> {
    let fin = |what: &str, v: f64| {
        if v.is_finite() {
            Ok(())
        } else {
            Err(format!("{what} = {v}"))
        }
    };
    let pos = |what: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(format!("{what} = {v}, not positive"))
        }
    };
    let dynamics = |name: &str, d: &Dynamics, u0: f64| -> Result<(), String> {
        pos(&format!("{name}: tau"), d.tau)?;
        fin(&format!("{name}: bias"), d.bias)?;
        pos(&format!("{name}: beta"), d.sigmoid.beta)?;
        fin(&format!("{name}: x0"), d.sigmoid.x0)?;
        fin(&format!("{name}: noise"), d.noise)?;
        fin(&format!("{name}: u0"), u0)
    };
    // A constant signal; NaN is the "no reading" value, allowed for time_to_impact.
    let sig = |what: &str, s: &Signal, nan_ok: bool| match s {
        Signal::Const(v) if !(v.is_finite() || (nan_ok && v.is_nan())) => {
            Err(format!("{what} = {v}"))
        }
        _ => Ok(()),
    };
    pos("dt", p.dt)?;
    for n in &p.nodes {
        dynamics(&n.name, &n.dyn_, n.u0)?;
    }
    for f in &p.fields {
        dynamics(&f.name, &f.dyn_, f.u0)?;
        for d in &f.axes {
            pos(&format!("{}: step", f.name), d.step())?;
        }
        if let Some(k) = &f.kernel {
            fin(&format!("{}: c_inh", f.name), k.global)?;
            for t in k.axes.iter().flat_map(|a| &a.taps) {
                fin(&format!("{}: kernel tap", f.name), *t)?;
            }
        }
    }
    let inputs = p.node_inputs.iter().map(|i| &i.input);
    for input in inputs.chain(p.field_inputs.iter().map(|i| &i.input)) {
        match input {
            InputPlan::Boost {
                signal,
                weight,
                sigmoid,
            } => {
                sig("boost", signal, false)?;
                fin("boost weight", *weight)?;
                if let Some(s) = sigmoid {
                    pos("boost beta", s.beta)?;
                }
            }
            InputPlan::Gauss {
                center,
                amplitude,
                sigma,
                gain,
                ..
            } => {
                sig("gauss centre", center, false)?;
                fin("gauss amplitude", *amplitude)?;
                pos("gauss sigma (samples)", *sigma)?;
                if let Some(g) = gain {
                    sig("gauss gain", g, false)?;
                }
            }
            InputPlan::GaussAxes {
                axes,
                amplitude,
                gain,
            } => {
                for a in axes.iter().flatten() {
                    sig("gauss centre", &a.center, false)?;
                    pos("gauss sigma (samples)", a.sigma)?;
                }
                fin("gauss amplitude", *amplitude)?;
                if let Some(g) = gain {
                    sig("gauss gain", g, false)?;
                }
            }
            InputPlan::Near {
                a,
                b,
                within,
                weight,
            } => {
                sig("near", a, false)?;
                sig("near to", b, false)?;
                pos("near within", *within)?;
                fin("near weight", *weight)?;
            }
            InputPlan::Window {
                signal,
                above,
                below,
                weight,
            } => {
                sig("window", signal, false)?;
                sig("window above", above, false)?;
                sig("window below", below, false)?;
                fin("window weight", *weight)?;
            }
        }
    }
    let c = &p.couplings;
    let weights = (c.node_node.iter().map(|w| w.weight))
        .chain(c.node_field.iter().map(|w| w.weight))
        .chain(c.field_node.iter().map(|w| w.weight))
        .chain(c.field_field.iter().map(|w| w.weight))
        .chain(c.projections.iter().map(|w| w.weight));
    for w in weights {
        fin("coupling weight", w)?;
    }
    for r in &p.readouts {
        pos(&format!("{}: tau", r.name), r.tau)?;
        fin(&format!("{}: init", r.name), r.init)?;
    }
    for t in &p.timings {
        pos(&format!("{}: tau", t.name), t.params.tau)?;
        fin(&format!("{}: x0", t.name), t.x0)?;
        // An absent time-to-impact is NaN: the frequency rule then keeps its
        // last value.
        let names = TimingReads::<Signal>::NAMES;
        for (what, s) in names.into_iter().zip(t.reads.each()) {
            sig(what, s, what == "time_to_impact")?;
        }
    }
    for s in &p.sensors {
        fin(&format!("{}: init", s.name), s.init)?;
    }
    Ok(())
}

/// A successful compilation's plan is in range; a failed one has an error.
fn assert_sound(c: &Option<Compiled>, d: &Diagnostics) -> Result<(), TestCaseError> {
    assert_well_placed(d)?;
    match c {
        Some(c) => {
            prop_assert!(!d.has_errors());
            if let Err(e) = plan_in_range(&c.plan) {
                return Err(TestCaseError::fail(format!("plan out of range: {e}")));
            }
        }
        // A module file given as the entry is checked on its own: clean, and
        // still no plan (`compile` says it has nothing to run).
        None => prop_assert!(
            d.has_errors() || entry_is_module(d),
            "no plan and no error:\n{}",
            d.render()
        ),
    }
    Ok(())
}

/// Whether the entry file (the first read) is a module file, not an architecture.
fn entry_is_module(d: &Diagnostics) -> bool {
    d.sources.iter().next().is_some_and(|(_, _, text)| {
        let (p, _) = dfc::spec::parse_file(dfc::diag::FileId(0), text);
        p.module.is_some() && p.architecture.is_none()
    })
}

/// Every span of every diagnostic lies within its file, and rendering works.
fn assert_well_placed(d: &Diagnostics) -> Result<(), TestCaseError> {
    for item in &d.items {
        let labels = item.primary.iter().chain(&item.related).chain(&item.trace);
        for l in labels {
            let len = d.sources.text(l.file).len();
            prop_assert!(
                l.span.start <= l.span.end && l.span.end <= len,
                "{}: span {:?} outside {} ({len} bytes)",
                item.code,
                l.span,
                d.sources.path(l.file)
            );
        }
    }
    let _ = d.render();
    let _ = d.to_json();
    Ok(())
}

proptest! {
    #[test]
    fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..2048)) {
        let dir = scratch_once("bytes");
        let path = dir.join("input.toml");
        std::fs::write(&path, &bytes).unwrap();
        let (c, d) = check_file(&path, None);
        assert_sound(&c, &d)?;
    }

    #[test]
    fn arbitrary_text_never_panics(text in any::<String>()) {
        let path = Path::new(ROOT).join("architectures/fuzz_input.toml");
        let (c, d) = check_source(&path, text, None);
        assert_sound(&c, &d)?;
    }

    #[test]
    fn toml_shaped_text_never_panics(
        lines in prop::collection::vec(toml_line(), 0..40)
    ) {
        let path = Path::new(ROOT).join("architectures/fuzz_input.toml");
        let (c, d) = check_source(&path, lines.join("\n"), None);
        assert_sound(&c, &d)?;
    }

    #[test]
    fn mutated_architectures_never_panic(
        target in 0usize..64,
        mutations in prop::collection::vec(mutation(), 1..5),
    ) {
        let dir = scratch_once("mutants");
        let files = shipped();
        let entries: Vec<&PathBuf> = files
            .iter()
            .filter(|(_, t)| !is_module(t))
            .map(|(p, _)| p)
            .collect();
        let entry = entries[target % entries.len()];
        // Mutate either the entry file or one of the modules (it may use); every
        // other file is a pristine copy.
        let victim = (target / entries.len()) % files.len();
        let mut mutated = Vec::new();
        for (i, (rel, text)) in files.iter().enumerate() {
            let mut bytes = text.clone().into_bytes();
            if i == victim {
                for m in &mutations {
                    bytes = m.apply(&bytes);
                }
                mutated = bytes.clone();
            }
            let p = dir.join(rel);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(&p, &bytes).unwrap();
        }
        let (c, d) = check_file(&dir.join(entry), None);
        assert_sound(&c, &d)?;
        // The mutation is seen: the victim file on disk is what was compiled.
        prop_assert_eq!(std::fs::read(dir.join(&files[victim].0)).unwrap(), mutated);
    }
}

/// One scratch directory per test function and process, created on first use.
fn scratch_once(name: &'static str) -> PathBuf {
    use std::collections::HashMap;
    use std::sync::{Mutex, OnceLock};
    static DIRS: OnceLock<Mutex<HashMap<&'static str, PathBuf>>> = OnceLock::new();
    let mut m = DIRS.get_or_init(Default::default).lock().unwrap();
    m.entry(name).or_insert_with(|| scratch(name)).clone()
}

/// Whether a file is a module file rather than an architecture.
fn is_module(text: &str) -> bool {
    let (parsed, _) = dfc::spec::parse_file(dfc::diag::FileId(0), text);
    parsed.module.is_some()
}

/// Every file under architectures/, as (relative path, text), sorted.
fn shipped() -> &'static [(PathBuf, String)] {
    use std::sync::OnceLock;
    static FILES: OnceLock<Vec<(PathBuf, String)>> = OnceLock::new();
    FILES.get_or_init(|| {
        let root = Path::new(ROOT).join("architectures");
        let mut out = Vec::new();
        let mut dirs = vec![root.clone()];
        while let Some(d) = dirs.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    dirs.push(p);
                } else if p.extension().is_some_and(|x| x == "toml") {
                    let rel = p.strip_prefix(&root).unwrap().to_path_buf();
                    out.push((rel, std::fs::read_to_string(&p).unwrap()));
                }
            }
        }
        out.sort();
        assert!(!out.is_empty());
        out
    })
}

/// Lines that look like TOML of the architecture language, to get past the parser.
fn toml_line() -> impl Strategy<Value = String> {
    let key = prop::sample::select(vec![
        "name",
        "dt",
        "tau",
        "h",
        "beta",
        "self",
        "input",
        "init",
        "over",
        "range",
        "samples",
        "from",
        "to",
        "weight",
        "sign",
        "silences",
        "module",
        "bind",
        "kernel",
        "inputs",
        "field",
        "cases",
        "default",
        "unit",
        "hold",
        "between",
        "by",
        "inhibits",
        "released_by",
        "c_post",
        "c_hopf",
        "target",
        "current",
        "post",
        "half_cycle",
        "rule",
        "substeps",
        "kind",
    ]);
    let value = prop::sample::select(vec![
        "0.02",
        "-5.0",
        "nan",
        "inf",
        "-inf",
        "1e9",
        "1e308",
        "0",
        "-1",
        "2",
        "\"a\"",
        "\"x\"",
        "\"$p\"",
        "\"lib/eb.toml\"",
        "[0.0, 1.0]",
        "[1.0]",
        "[]",
        "true",
        "\"excitatory\"",
        "{ c_exc = 5.0, sigma = 2.0 }",
        "[{ constant = 1.0 }]",
        "[{ gauss = \"a\", amplitude = 3.0, sigma = 0.0 }]",
        "{ p = \"a\" }",
        "[{ when = \"s\", value = \"s\" }]",
        "\"number\"",
        "\"fixed\"",
    ]);
    let header = prop::sample::select(vec![
        "[architecture]",
        "[module]",
        "[module.params]",
        "[defaults]",
        "[dimension.x]",
        "[node.a]",
        "[node.b]",
        "[field.f]",
        "[[couple]]",
        "[readout.r]",
        "[timing.t]",
        "[select.s]",
        "[sensor.s]",
        "[motor.m]",
        "[use.u]",
        "[precondition.p]",
        "[suppression.q]",
        "[competition.c]",
        "[nodes.z]",
    ]);
    prop_oneof![
        header.prop_map(str::to_string),
        (key, value).prop_map(|(k, v)| format!("{k} = {v}")),
    ]
}

/// A structured edit of a file; the numbers pick where, modulo what is there.
#[derive(Debug, Clone)]
pub enum Mutation {
    DeleteLine(usize),
    DuplicateLine(usize),
    ReplaceNumber(usize, &'static str),
    SwapStrings(usize, usize),
    Truncate(usize),
}

pub fn mutation() -> impl Strategy<Value = Mutation> {
    let replacement = prop::sample::select(vec![
        "nan",
        "inf",
        "-inf",
        "+inf",
        "1e308",
        "-1e308",
        "1e9",
        "4294967296",
        "-1.0",
        "-6",
        "0",
        "0.0",
        "1e-320",
        "\"str\"",
        "\"$p\"",
        "true",
        "[]",
        "{}",
    ]);
    // Truncation mostly yields a syntax error, so it is drawn less often.
    prop_oneof![
        2 => any::<usize>().prop_map(Mutation::DeleteLine),
        2 => any::<usize>().prop_map(Mutation::DuplicateLine),
        4 => (any::<usize>(), replacement).prop_map(|(i, r)| Mutation::ReplaceNumber(i, r)),
        3 => (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::SwapStrings(a, b)),
        1 => any::<usize>().prop_map(Mutation::Truncate),
    ]
}

impl Mutation {
    pub fn apply(&self, bytes: &[u8]) -> Vec<u8> {
        match *self {
            Mutation::DeleteLine(i) | Mutation::DuplicateLine(i) => {
                let lines: Vec<&[u8]> = bytes.split(|&b| b == b'\n').collect();
                let k = i % lines.len();
                let mut out: Vec<&[u8]> = Vec::new();
                for (j, l) in lines.iter().enumerate() {
                    if j != k || matches!(self, Mutation::DuplicateLine(_)) {
                        out.push(l);
                    }
                    if j == k && matches!(self, Mutation::DuplicateLine(_)) {
                        out.push(l);
                    }
                }
                out.join(&b'\n')
            }
            Mutation::ReplaceNumber(i, r) => {
                let nums = numbers(bytes);
                if nums.is_empty() {
                    return bytes.to_vec();
                }
                let at = nums[i % nums.len()].clone();
                [&bytes[..at.start], r.as_bytes(), &bytes[at.end..]].concat()
            }
            Mutation::SwapStrings(a, b) => {
                let s = strings(bytes);
                if s.len() < 2 {
                    return bytes.to_vec();
                }
                let (x, y) = (s[a % s.len()].clone(), s[b % s.len()].clone());
                let (x, y) = if x.start <= y.start { (x, y) } else { (y, x) };
                if x == y || x.end > y.start {
                    return bytes.to_vec();
                }
                [
                    &bytes[..x.start],
                    &bytes[y.clone()],
                    &bytes[x.end..y.start],
                    &bytes[x],
                    &bytes[y.end..],
                ]
                .concat()
            }
            Mutation::Truncate(i) => bytes[..i % (bytes.len() + 1)].to_vec(),
        }
    }
}

/// Byte ranges of numeric literals (a digit run with '.', 'e', sign and '_').
fn numbers(b: &[u8]) -> Vec<Range<usize>> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = b[i].is_ascii_digit()
            && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_'));
        if !starts {
            i += 1;
            continue;
        }
        let s = if i > 0 && (b[i - 1] == b'-' || b[i - 1] == b'+') {
            i - 1
        } else {
            i
        };
        let mut e = i;
        while e < b.len()
            && (b[e].is_ascii_digit()
                || matches!(b[e], b'.' | b'e' | b'E' | b'_')
                || (matches!(b[e], b'-' | b'+') && matches!(b[e - 1], b'e' | b'E')))
        {
            e += 1;
        }
        out.push(s..e);
        i = e;
    }
    out
}

/// Byte ranges of basic strings, quotes included, within one line.
fn strings(b: &[u8]) -> Vec<Range<usize>> {
    let mut out = Vec::new();
    let mut open = None;
    for (i, &c) in b.iter().enumerate() {
        match (c, open) {
            (b'\n', _) => open = None,
            (b'"', None) => open = Some(i),
            (b'"', Some(s)) => {
                out.push(s..i + 1);
                open = None;
            }
            _ => {}
        }
    }
    out
}

#[test]
fn mutations_do_what_they_say() {
    let text = b"a = 1.5\nb = \"x\"\nc = \"y\" # -2e3\n";
    assert_eq!(numbers(text), vec![4..7, 26..30]);
    assert_eq!(strings(text), vec![12..15, 20..23]);
    assert_eq!(
        Mutation::ReplaceNumber(1, "nan").apply(text),
        b"a = 1.5\nb = \"x\"\nc = \"y\" # nan\n"
    );
    assert_eq!(
        Mutation::SwapStrings(0, 1).apply(text),
        b"a = 1.5\nb = \"y\"\nc = \"x\" # -2e3\n"
    );
    assert_eq!(
        Mutation::DeleteLine(1).apply(text),
        b"a = 1.5\nc = \"y\" # -2e3\n"
    );
    assert_eq!(
        Mutation::DuplicateLine(0).apply(text),
        b"a = 1.5\na = 1.5\nb = \"x\"\nc = \"y\" # -2e3\n"
    );
    assert_eq!(Mutation::Truncate(3).apply(text), b"a =");
}

#[test]
fn the_unmutated_copies_check_clean() {
    let dir = scratch("pristine");
    for (rel, text) in shipped() {
        let p = dir.join(rel);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(&p, text).unwrap();
    }
    let mut entries = 0;
    for (rel, text) in shipped() {
        if is_module(text) {
            continue;
        }
        entries += 1;
        let (compiled, d) = check_file(&dir.join(rel), None);
        assert!(compiled.is_some() && d.items.is_empty(), "{}", d.render());
    }
    assert!(entries >= 1);
}

/// Every number of a small architecture that touches each element kind, set in
/// turn to each extreme a TOML float can hold: either the compiler rejects it, or
/// the plan is in range. `<v>` marks a slot and its sensible value.
#[test]
fn extreme_numbers_are_rejected_or_harmless() {
    const TEMPLATE: &str = r#"
[architecture]
name = "extreme"
dt = <0.02>

[defaults]
sensor_hold = <5>

[dimension.x]
range = [<0.0>, <1.0>]
samples = <11>

[dimension.y]
range = [<0.0>, <1.0>]
samples = 11

[sensor.s]
init = <0.5>
hold = <5>

[node.a]
tau = <0.022>
h = <-5.0>
beta = <5.0>
x0 = <0.0>
noise = <0.0>
self = <4.0>
input = <6.0>
init = <-5.0>
inputs = [{ boost = "s", weight = <3.0>, sigmoid = { beta = <5.0>, x0 = <0.0> } }, { near = "s", to = <0.5>, within = <0.01>, weight = <3.0> }]

[field.f]
over = "x"
tau = <0.022>
h = <-5.0>
init = <-5.0>
kernel = { c_exc = <5.0>, c_inh = <0.2>, sigma = <2.0>, truncate = <5.0> }
inputs = [{ gauss = <0.5>, amplitude = <3.0>, sigma = <2.0> }, { gauss = "s", amplitude = 3.0, width = <0.1>, gain = <1.0> }, { constant = <6.0> }]

[field.g]
over = "y"
kernel = { c_exc = 5.0, width = <0.1>, half_width = <4>, normalize = true }
inputs = [{ constant = 6.0 }]

[[couple]]
from = "f"
to = "g"
weight = <1.0>

[[couple]]
from = "f"
to = "a"
weight = <1.0>
sign = "excitatory"

[readout.r]
field = "f"
tau = <1.0>
init = <0.5>

[timing.t]
rule = "coupling"
tau = <1.0>
a = <3.0>
noise = <0.0>
coupling = <1.0>
arrive = <0.01>
min_half_cycle = <0.1>
substeps = <1>
c_post = <1.0>
c_hopf = "a"
target = "r"
current = "s"
post = <0.5>
half_cycle = <0.8>
init = <0.5>

[select.c]
cases = [{ when = "a", value = <0.5> }]
default = <0.5>

[motor.m]
from = "c"
"#;
    const EXTREMES: [&str; 12] = [
        "5e-324",
        "1e-320",
        "1e-200",
        "1e-30",
        "1e30",
        "1e200",
        "1e308",
        "-1e308",
        "0.0",
        "-0.0",
        "-1e-320",
        "1.7976931348623157e308",
    ];
    // Literal text between slots, and each slot's sensible value.
    let mut text = Vec::new();
    let mut sane = Vec::new();
    for (k, part) in TEMPLATE.split('<').enumerate() {
        if k == 0 {
            text.push(part);
            continue;
        }
        let (v, rest) = part.split_once('>').unwrap();
        sane.push(v);
        text.push(rest);
    }
    let fill = |values: &[&str]| {
        let mut out = text[0].to_string();
        for (v, t) in values.iter().zip(&text[1..]) {
            out.push_str(v);
            out.push_str(t);
        }
        out
    };
    let path = Path::new(ROOT).join("architectures/extreme.toml");
    let (c, d) = check_source(&path, fill(&sane), None);
    assert!(
        c.is_some() && !d.has_errors(),
        "the sane template must compile:\n{}",
        d.render()
    );
    let mut failures = Vec::new();
    for slot in 0..sane.len() {
        for x in EXTREMES {
            let mut values = sane.clone();
            values[slot] = x;
            let (c, d) = check_source(&path, fill(&values), None);
            if let Err(e) = assert_sound(&c, &d) {
                failures.push(format!("slot {slot} ({}) = {x}: {e}", sane[slot]));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
