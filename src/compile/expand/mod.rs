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
use std::rc::Rc;

use super::ir::*;
use crate::diag::{Code, Diagnostic, FileId, Label, Sources};
use crate::spec::{self, ParsedFile};

mod elements;
mod modules;
mod sugar;
mod values;

/// Deepest module nesting accepted.
pub(super) const MAX_DEPTH: usize = 16;
/// Largest file read, bytes.
pub(super) const MAX_FILE_BYTES: u64 = 4 << 20;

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
    /// A full name (qualified at the use site).
    Name(String),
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
    trace: Rc<[Label]>,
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
    parsed: Rc<ParsedFile>,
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
}

/// Read a file as text, with a diagnostic when it cannot be.
pub(super) fn read_text(path: &Path) -> Result<String, String> {
    let meta =
        std::fs::metadata(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    if meta.is_dir() {
        return Err(format!(
            "{} is a directory, not an architecture file",
            path.display()
        ));
    }
    if meta.len() > MAX_FILE_BYTES {
        return Err(format!(
            "{} is {} bytes; architecture files are at most {MAX_FILE_BYTES}",
            path.display(),
            meta.len()
        ));
    }
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    String::from_utf8(bytes)
        .map_err(|_| format!("{} is not UTF-8 text (a binary file?)", path.display()))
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
        };
        let display = path.display().to_string();
        let file = ex.sources.add(display, text);
        let (parsed, mut diags) = spec::parse_file(file, ex.sources.text(file));
        ex.diags.append(&mut diags);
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
                    trace: Rc::from(Vec::new()),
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
        let env = HashMap::new();
        let failed = HashSet::new();
        let ctx = Ctx {
            file,
            dir,
            scope: String::new(),
            env: &env,
            failed: &failed,
            trace: Rc::from(Vec::new()),
            defaults: Defaults::default(),
            depth: 0,
        };
        ex.expand(&parsed, ctx);
        ex
    }

    fn expand(&mut self, p: &ParsedFile, mut cx: Ctx<'_>) {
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
        for d in &p.dimensions {
            self.dimension(&cx, d);
        }
        for n in &p.nodes {
            self.node(&cx, n);
        }
        for f in &p.fields {
            self.field(&cx, f);
        }
        for c in &p.couples {
            self.couple(&cx, c);
        }
        for r in &p.readouts {
            self.readout(&cx, r);
        }
        for t in &p.timings {
            self.timing(&cx, t);
        }
        for s in &p.selects {
            self.select(&cx, s);
        }
        for s in &p.sensors {
            self.sensor(&cx, s);
        }
        for m in &p.motors {
            self.motor(&cx, m);
        }
        for c in &p.preconditions {
            self.precondition(&cx, c);
        }
        for c in &p.suppressions {
            self.suppression(&cx, c);
        }
        for c in &p.competitions {
            self.competition(&cx, c);
        }
        for u in &p.uses {
            self.use_module(&cx, u);
        }
    }
}
