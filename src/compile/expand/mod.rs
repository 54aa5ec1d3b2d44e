//! Expansion: module instances inlined under their instance names, constraint sugar
//! turned into ordinary nodes and couplings (Figs. 2.7–2.9, Table A.5 weights as
//! defaults), defaults applied, `$param`s bound, every number checked finite.
//!
//! Names written in a file are local to it: in an instance `mm` of a module, `up.int`
//! means `mm.up.int`. A module sees the outside only through its parameters, whose
//! names are qualified at the `use` site.

// `!(x > 0.0)` is deliberate throughout: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use std::collections::{HashMap, HashSet};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::ir::*;
use crate::diag::{Code, Diagnostic, FileId, Label, Sources};
use crate::spec::{self, ParsedFile};

mod elements;
mod modules;
mod sugar;
mod values;

/// Deepest module nesting accepted.
pub(super) const MAX_DEPTH: usize = 16;
/// Most module instances in one architecture (all levels together): modules
/// that use others several times multiply, and 8 levels of 10 are 10⁸.
pub(super) const MAX_INSTANCES: usize = 10_000;
/// Most elements (dimensions, nodes, fields, couplings, readouts, timing systems,
/// selects, ports) an architecture's module instances may bring.
pub(super) const MAX_ELEMENTS: usize = 1_000_000;
/// Largest file read, bytes.
pub(super) const MAX_FILE_BYTES: u64 = crate::files::MAX_TEXT_BYTES;

/// Built-in defaults: Table A.3 for τ, h, β, x0; no noise and no self-excitation
/// unless asked for.
#[derive(Debug, Clone, Copy)]
struct Defaults {
    tau: f64,
    h: f64,
    beta: f64,
    x0: f64,
    noise: f64,
    self_exc: f64,
    sensor_hold: f64,
}

impl Default for Defaults {
    fn default() -> Self {
        Self {
            tau: 0.022,
            h: -5.0,
            beta: 5.0,
            x0: 0.0,
            noise: 0.0,
            self_exc: 0.0,
            sensor_hold: 5.0,
        }
    }
}

/// A bound module parameter.
#[derive(Debug, Clone)]
enum Bound {
    Num(f64),
    /// A full name (qualified at the use site), and where it was written.
    Name(String, Arc<Via>),
}

/// One file being expanded under one scope.
struct Ctx<'a> {
    file: FileId,
    dir: PathBuf,
    scope: String,
    env: &'a HashMap<String, Bound>,
    /// Declared parameters whose binding was already reported as wrong (unbound or
    /// of the wrong kind): their uses stay silent so one mistake is one diagnostic.
    failed: &'a HashSet<String>,
    trace: Arc<[Label]>,
    defaults: Defaults,
    depth: usize,
}

impl Ctx<'_> {
    pub(super) fn origin(&self, span: Range<usize>) -> Origin {
        Origin {
            file: self.file,
            span,
            trace: self.trace.clone(),
        }
    }
    pub(super) fn qualify(&self, name: &str) -> String {
        if self.scope.is_empty() {
            name.to_string()
        } else {
            format!("{}.{name}", self.scope)
        }
    }
}

struct Loaded {
    file: FileId,
    parsed: Arc<ParsedFile>,
    diags: Vec<Diagnostic>,
}

/// Expands an entry file and everything it uses.
pub(super) struct Expander {
    /// Files read.
    pub sources: Sources,
    /// Problems found.
    pub diags: Vec<Diagnostic>,
    /// The result.
    pub ir: Ir,
    cache: HashMap<PathBuf, Loaded>,
    stack: Vec<PathBuf>,
    /// A header section (`[architecture]`, `[module]`, `[defaults]`) of the entry
    /// file could not be read: only what was read is reported, nothing is
    /// checked further. (A syntax error elsewhere damages only its own table.)
    pub unreadable: bool,
    /// The entry file is a module checked on its own: its open parameters are
    /// unknown, so the checks that need the whole architecture are skipped.
    pub module_entry: bool,
    /// [`MAX_INSTANCES`] was reached (and said once).
    instances_capped: bool,
}

/// Read a file as text, with a diagnostic when it cannot be: a regular file of
/// at most [`MAX_FILE_BYTES`], checked before it is read (`crate::files`).
pub(super) fn read_text(path: &Path) -> Result<String, String> {
    crate::files::read_text(path, MAX_FILE_BYTES, "architecture files").map_err(|e| e.to_string())
}

impl Expander {
    /// Expand the entry file `path` whose text is `text`.
    pub(super) fn run(path: &Path, text: String) -> Self {
        let mut ex = Expander {
            sources: Sources::default(),
            diags: Vec::new(),
            ir: Ir::default(),
            cache: HashMap::new(),
            stack: Vec::new(),
            unreadable: false,
            module_entry: false,
            instances_capped: false,
        };
        let display = path.display().to_string();
        let file = ex.sources.add(display, text);
        let (parsed, mut diags) = spec::parse_file(file, ex.sources.text(file));
        ex.diags.append(&mut diags);
        // A syntax error damages its own table: the others are expanded and
        // checked (references into the damaged ones are not reported, see
        // `ParsedFile::unreadable`). Without a readable header nothing is.
        ex.unreadable |= parsed.header_failed;
        if parsed.header_failed {
            return ex;
        }
        let canon = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
        ex.stack.push(canon);
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        match &parsed.architecture {
            Some((a, _)) => {
                ex.ir.name = a.name.get_ref().clone();
                let dt = *a.dt.get_ref();
                let at = Origin {
                    file,
                    span: a.dt.span(),
                    trace: Arc::from(Vec::new()),
                };
                ex.ir.dt = dt;
                ex.ir.dt_at = Some(at.clone());
                if !(dt.is_finite() && dt > 0.0) {
                    ex.diags.push(
                        at.error(
                            Code::BadDt,
                            format!(
                                "dt must be a positive number of seconds, not {}",
                                crate::diag::show(dt)
                            ),
                            "here",
                        )
                        .hint("Tables A.2/A.3 use dt = 0.02"),
                    );
                }
            }
            // A module file given on its own is checked as a module: its declared
            // parameters are open (their uses are silent), the rest is checked.
            None if parsed.module.is_some() => ex.module_entry = true,
            None if ex.diags.is_empty() => {
                let mut d = Diagnostic::error(
                    Code::MissingHeader,
                    "no [architecture] section: this is not an architecture file",
                )
                .hint("start the file with [architecture] name = \"...\" and dt = 0.02");
                if let Some((_, span)) = &parsed.module {
                    d = d
                        .at(file, span.clone(), "this is a module file")
                        .hint("a module file is used from an architecture with [use.NAME] module = \"...\"");
                } else {
                    d = d.at(file, 0..0, "here");
                }
                ex.diags.push(d);
            }
            None => {}
        }
        if let (Some(_), Some((_, span))) = (&parsed.architecture, &parsed.module) {
            ex.diags.push(
                Diagnostic::error(
                    Code::MissingHeader,
                    "a file is either an architecture or a module, not both",
                )
                .at(file, span.clone(), "remove this [module] section"),
            );
        }
        let mut env = HashMap::new();
        let mut failed = HashSet::new();
        if let (true, Some((m, _))) = (ex.module_entry, &parsed.module) {
            // Parameters without a default are open; a default that names one
            // (`default = "$target"`) is open too, silently.
            let open: HashSet<String> = m
                .params
                .iter()
                .filter(|(_, d)| d.get_ref().default.is_none())
                .map(|(k, _)| k.clone())
                .collect();
            for (key, decl) in &m.params {
                let d = decl.get_ref();
                let cx = Ctx {
                    file,
                    dir: dir.clone(),
                    scope: String::new(),
                    env: &HashMap::new(),
                    failed: &open,
                    trace: Arc::from(Vec::new()),
                    defaults: Defaults::default(),
                    depth: 0,
                };
                let bound = d.default.as_ref().and_then(|def| {
                    let at = cx.origin(def.span());
                    ex.bind_value(&cx, key, *d.kind.get_ref(), def, &at)
                });
                match bound {
                    Some(b) => {
                        env.insert(key.clone(), b);
                    }
                    None => {
                        failed.insert(key.clone());
                    }
                }
            }
        }
        let ctx = Ctx {
            file,
            dir,
            scope: String::new(),
            env: &env,
            failed: &failed,
            trace: Arc::from(Vec::new()),
            defaults: Defaults::default(),
            depth: 0,
        };
        ex.expand(&parsed, ctx);
        ex
    }

    fn expand(&mut self, p: &ParsedFile, mut cx: Ctx<'_>) {
        for (_, name) in &p.unreadable {
            self.ir.dropped.insert(cx.qualify(name));
        }
        if let Some(d) = &p.defaults {
            let base = cx.defaults;
            let mut nd = base;
            nd.tau = self.opt_num(&cx, d.tau.as_ref()).unwrap_or(base.tau);
            nd.h = self.opt_num(&cx, d.h.as_ref()).unwrap_or(base.h);
            nd.beta = self.opt_num(&cx, d.beta.as_ref()).unwrap_or(base.beta);
            nd.x0 = self.opt_num(&cx, d.x0.as_ref()).unwrap_or(base.x0);
            nd.noise = self.opt_num(&cx, d.noise.as_ref()).unwrap_or(base.noise);
            nd.self_exc = self
                .opt_num(&cx, d.self_exc.as_ref())
                .unwrap_or(base.self_exc);
            nd.sensor_hold = self
                .opt_num(&cx, d.sensor_hold.as_ref())
                .unwrap_or(base.sensor_hold);
            cx.defaults = nd;
        }
        // Each element, noting the ones that did not make it into the IR (their
        // problem is reported; references to them are not, again).
        macro_rules! each {
            ($list:expr, $f:ident, $table:ident) => {
                for item in &$list {
                    let before = self.ir.$table.len();
                    self.$f(&cx, item);
                    if self.ir.$table.len() == before {
                        self.ir.dropped.insert(cx.qualify(&item.name));
                    }
                    for k in before..self.ir.$table.len() {
                        let name = self.ir.$table[k].name.clone();
                        self.ir.scopes.insert(name, cx.scope.clone());
                    }
                }
            };
        }
        each!(p.dimensions, dimension, dims);
        each!(p.nodes, node, nodes);
        each!(p.fields, field, fields);
        for c in &p.couples {
            self.couple(&cx, c);
        }
        each!(p.readouts, readout, readouts);
        each!(p.timings, timing, timings);
        each!(p.selects, select, selects);
        each!(p.sensors, sensor, sensors);
        each!(p.motors, motor, motors);
        each!(p.preconditions, precondition, nodes);
        each!(p.suppressions, suppression, nodes);
        each!(p.competitions, competition, nodes);
        for u in &p.uses {
            if !self.use_module(&cx, u) {
                self.ir.dropped.insert(cx.qualify(&u.name));
            }
        }
    }
}
