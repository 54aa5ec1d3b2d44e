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

use toml::Spanned;

use super::ir::*;
use crate::diag::{Code, Diagnostic, FileId, Label, Sources, did_you_mean};
use crate::runtime::timing::{TimeRule, TimingParams};
use crate::spec::{self, Item, Num, ParamKind, ParsedFile, Sig};

/// Deepest module nesting accepted.
pub const MAX_DEPTH: usize = 16;
/// Largest file read, bytes.
pub const MAX_FILE_BYTES: u64 = 4 << 20;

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

/// A partner of a constraint node as written: its name (absent when optional and
/// not given), the link, and the weight if the file gives one.
type SugarLink<'a> = (Option<&'a Spanned<String>>, Link, Option<&'a Spanned<Num>>);

/// How a constraint node is coupled to one of its partners.
#[derive(Debug, Clone, Copy)]
struct Link {
    /// Weight when the file gives none (Tables A.5, A.6).
    default: f64,
    sign: Sign,
    /// From the constraint node to the partner (else from the partner).
    outgoing: bool,
}

impl Link {
    /// The partner excites the constraint node.
    const fn excite(default: f64) -> Self {
        Self {
            default,
            sign: Sign::Excitatory,
            outgoing: false,
        }
    }
    /// The partner switches the constraint node off (c_CoS,p = −6).
    const RELEASE: Link = Link {
        default: -6.0,
        sign: Sign::Inhibitory,
        outgoing: false,
    };
    /// The constraint node holds the partner off (c_p,i = c_s,i = −6).
    const INHIBIT: Link = Link {
        default: -6.0,
        sign: Sign::Inhibitory,
        outgoing: true,
    };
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
    fn origin(&self, span: Range<usize>) -> Origin {
        Origin {
            file: self.file,
            span,
            trace: self.trace.clone(),
        }
    }
    fn qualify(&self, name: &str) -> String {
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
pub struct Expander {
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
pub fn read_text(path: &Path) -> Result<String, String> {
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
    pub fn run(path: &Path, text: String) -> Self {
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
                            format!("dt must be a positive number of seconds, not {dt}"),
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

    // ---- values -------------------------------------------------------------

    fn num(&mut self, cx: &Ctx<'_>, n: &Spanned<Num>) -> Option<f64> {
        let at = cx.origin(n.span());
        let v = match n.get_ref() {
            Num::Lit(v) => *v,
            Num::Param(s) => {
                match self.param(cx, s, &at)? {
                    Bound::Num(v) => v,
                    Bound::Name(name) => {
                        self.diags.push(
                        at.error(Code::ParamKind, format!("'{s}' is bound to the name '{name}', but a number is needed here"), "needs a number")
                            .hint("bind this parameter to a number at the use site"),
                    );
                        return None;
                    }
                }
            }
        };
        if !v.is_finite() {
            self.diags.push(
                at.error(
                    Code::NonFinite,
                    format!("{v} is not a finite number"),
                    "not finite",
                )
                .hint("NaN and infinite values are not allowed in an architecture"),
            );
            return None;
        }
        Some(v)
    }

    fn opt_num(&mut self, cx: &Ctx<'_>, n: Option<&Spanned<Num>>) -> Option<f64> {
        n.and_then(|n| self.num(cx, n))
    }

    fn param(&mut self, cx: &Ctx<'_>, written: &str, at: &Origin) -> Option<Bound> {
        let Some(name) = written.strip_prefix('$') else {
            self.diags.push(
                at.error(
                    Code::TypeMismatch,
                    format!("expected a number, found the string \"{written}\""),
                    "not a number",
                )
                .hint("write a number (without quotes), or \"$param\" in a module file"),
            );
            return None;
        };
        if let Some(b) = cx.env.get(name) {
            return Some(b.clone());
        }
        if cx.failed.contains(name) {
            return None;
        }
        let mut d = at.error(
            Code::UnknownParam,
            format!("unknown parameter '${name}'"),
            "not declared",
        );
        d = match did_you_mean(name, cx.env.keys().map(String::as_str)) {
            Some(s) => d.hint(format!("did you mean '${s}'?")),
            None if cx.scope.is_empty() => {
                d.hint("parameters exist only in module files, under [module.params]")
            }
            None => d.hint("declare it under [module.params] of this module file"),
        };
        self.diags.push(d);
        None
    }

    fn name_ref(&mut self, cx: &Ctx<'_>, s: &Spanned<String>) -> Option<Ref> {
        let at = cx.origin(s.span());
        let written = s.get_ref();
        let name = if written.starts_with('$') {
            match self.param(cx, written, &at)? {
                Bound::Name(n) => n,
                Bound::Num(v) => {
                    self.diags.push(
                        at.error(
                            Code::ParamKind,
                            format!(
                                "'{written}' is bound to the number {v}, but a name is needed here"
                            ),
                            "needs a name",
                        )
                        .hint("bind this parameter to an element or dimension name"),
                    );
                    return None;
                }
            }
        } else if spec::read::valid_name(written) {
            cx.qualify(written)
        } else {
            self.diags.push(
                at.error(
                    Code::BadName,
                    format!("'{written}' is not a valid name"),
                    "here",
                )
                .hint("names are letters, digits, '_' and '-', with '.' between parts"),
            );
            return None;
        };
        Some(Ref {
            name,
            scope: cx.scope.clone(),
            at,
        })
    }

    fn sig(&mut self, cx: &Ctx<'_>, s: &Spanned<Sig>) -> Option<SigIr> {
        let at = cx.origin(s.span());
        match s.get_ref() {
            Sig::Lit(v) if v.is_finite() => Some(SigIr::Lit(*v)),
            Sig::Lit(v) => {
                self.diags.push(
                    at.error(
                        Code::NonFinite,
                        format!("{v} is not a finite number"),
                        "not finite",
                    )
                    .hint("NaN and infinite values are not allowed in an architecture"),
                );
                None
            }
            Sig::Name(n) => {
                if n.starts_with('$') {
                    return match self.param(cx, n, &at)? {
                        Bound::Num(v) => Some(SigIr::Lit(v)),
                        Bound::Name(name) => Some(SigIr::Ref(Ref {
                            name,
                            scope: cx.scope.clone(),
                            at,
                        })),
                    };
                }
                let sp = Spanned::new(s.span(), n.clone());
                self.name_ref(cx, &sp).map(SigIr::Ref)
            }
        }
    }

    fn opt_sig(&mut self, cx: &Ctx<'_>, s: Option<&Spanned<Sig>>) -> Option<Option<SigIr>> {
        match s {
            None => Some(None),
            Some(s) => self.sig(cx, s).map(Some),
        }
    }

    fn dynamics(
        &mut self,
        cx: &Ctx<'_>,
        tau: Option<&Spanned<Num>>,
        h: Option<&Spanned<Num>>,
        beta: Option<&Spanned<Num>>,
        x0: Option<&Spanned<Num>>,
        noise: Option<&Spanned<Num>>,
    ) -> DynIr {
        let d = cx.defaults;
        DynIr {
            tau: self.opt_num(cx, tau).unwrap_or(d.tau),
            h: self.opt_num(cx, h).unwrap_or(d.h),
            beta: self.opt_num(cx, beta).unwrap_or(d.beta),
            x0: self.opt_num(cx, x0).unwrap_or(d.x0),
            noise: self.opt_num(cx, noise).unwrap_or(d.noise),
        }
    }

    fn inputs(
        &mut self,
        cx: &Ctx<'_>,
        list: &[Spanned<spec::InputSpec>],
        field: bool,
    ) -> Vec<InputIr> {
        let mut out = Vec::new();
        for s in list {
            let at = cx.origin(s.span());
            let i = s.get_ref();
            let kinds = [
                i.constant.is_some(),
                i.gauss.is_some(),
                i.boost.is_some(),
                i.near.is_some(),
            ]
            .iter()
            .filter(|&&b| b)
            .count();
            if kinds != 1 {
                self.diags.push(
                    at.error(Code::BadInput, "an input needs exactly one of 'constant', 'gauss', 'boost' or 'near'", "this input")
                        .hint("e.g. { boost = \"ball.catchable\", weight = 3.0 } or { gauss = \"arm.x\", amplitude = 3.0, sigma = 5.0 }"),
                );
                continue;
            }
            let kind = if let Some(c) = &i.constant {
                let Some(v) = self.num(cx, c) else { continue };
                InputKind::Constant(v)
            } else if let Some(g) = &i.gauss {
                if !field {
                    self.diags.push(
                        at.error(
                            Code::BadInput,
                            "a Gaussian input needs a field; nodes have no dimension",
                            "gauss on a node",
                        )
                        .hint("use { boost = ..., weight = ... } for a node"),
                    );
                    continue;
                }
                let width = match (&i.sigma, &i.width) {
                    (Some(s), None) => self.num(cx, s).map(Width::Samples),
                    (None, Some(w)) => self.num(cx, w).map(Width::Units),
                    _ => {
                        self.diags.push(
                            at.error(Code::BadInput, "a Gaussian input needs its width as 'sigma' (samples) or 'width' (dimension unit), not both", "this input")
                                .hint("add sigma = 5.0 (samples) or width = 0.02 (in the dimension's unit)"),
                        );
                        None
                    }
                };
                let center = self.sig(cx, g);
                let amplitude = match &i.amplitude {
                    Some(a) => self.num(cx, a),
                    None => {
                        self.diags.push(
                            at.error(
                                Code::MissingKey,
                                "a Gaussian input needs an 'amplitude'",
                                "this input",
                            )
                            .hint("add amplitude = 3.0"),
                        );
                        None
                    }
                };
                let gain = self.opt_sig(cx, i.gain.as_ref());
                let (Some(width), Some(center), Some(amplitude), Some(gain)) =
                    (width, center, amplitude, gain)
                else {
                    continue;
                };
                InputKind::Gauss {
                    center,
                    amplitude,
                    width,
                    gain,
                }
            } else if let Some(b) = &i.boost {
                let signal = self.sig(cx, b);
                let weight = self.opt_num(cx, i.weight.as_ref()).unwrap_or(1.0);
                let sigmoid = match &i.sigmoid {
                    Some(sg) => {
                        let beta = self.num(cx, &sg.beta);
                        let x0 = self.opt_num(cx, sg.x0.as_ref()).unwrap_or(0.0);
                        beta.map(|b| Some((b, x0)))
                    }
                    None => Some(None),
                };
                let (Some(signal), Some(sigmoid)) = (signal, sigmoid) else {
                    continue;
                };
                InputKind::Boost {
                    signal,
                    weight,
                    sigmoid,
                }
            } else {
                let Some(a) = i.near.as_ref().and_then(|n| self.sig(cx, n)) else {
                    continue;
                };
                let (Some(to), Some(within)) = (&i.to, &i.within) else {
                    self.diags.push(
                        at.error(Code::MissingKey, "a 'near' input needs 'to' (the other signal) and 'within' (the distance)", "this input")
                            .hint("e.g. { near = \"mm.timing.x\", to = \"base\", within = 0.01, weight = 3.0 }"),
                    );
                    continue;
                };
                let b = self.sig(cx, to);
                let within = self.num(cx, within);
                let weight = self.opt_num(cx, i.weight.as_ref()).unwrap_or(1.0);
                let (Some(b), Some(within)) = (b, within) else {
                    continue;
                };
                InputKind::Near {
                    a,
                    b,
                    within,
                    weight,
                }
            };
            out.push(InputIr { kind, at });
        }
        out
    }

    // ---- elements -----------------------------------------------------------

    fn dimension(&mut self, cx: &Ctx<'_>, d: &Item<spec::DimensionSpec>) {
        let s = &d.spec;
        let range_at = cx.origin(s.range.span());
        let vals: Vec<Option<f64>> = s.range.get_ref().iter().map(|v| self.num(cx, v)).collect();
        let samples = self.num(cx, &s.samples);
        if vals.len() != 2 {
            self.diags.push(
                range_at
                    .error(
                        Code::BadDimension,
                        format!("a range has two values [min, max], not {}", vals.len()),
                        "here",
                    )
                    .hint("e.g. range = [0.2, 0.6]"),
            );
            return;
        }
        let (Some(min), Some(max), Some(samples)) = (vals[0], vals[1], samples) else {
            return;
        };
        self.ir.dims.push(DimIr {
            name: cx.qualify(&d.name),
            at: cx.origin(d.name_span.clone()),
            min,
            max,
            range_at,
            samples,
            samples_at: cx.origin(s.samples.span()),
            unit: s
                .unit
                .as_ref()
                .map_or_else(|| "1".to_string(), |u| u.get_ref().clone()),
        });
    }

    fn node(&mut self, cx: &Ctx<'_>, n: &Item<spec::NodeSpec>) {
        let s = &n.spec;
        let dynp = self.dynamics(
            cx,
            s.tau.as_ref(),
            s.h.as_ref(),
            s.beta.as_ref(),
            s.x0.as_ref(),
            s.noise.as_ref(),
        );
        let self_exc = self
            .opt_num(cx, s.self_exc.as_ref())
            .unwrap_or(cx.defaults.self_exc);
        let mut inputs = self.inputs(cx, &s.inputs, false);
        if let Some(i) = &s.input
            && let Some(v) = self.num(cx, i)
        {
            inputs.push(InputIr {
                kind: InputKind::Constant(v),
                at: cx.origin(i.span()),
            });
        }
        let init = self.opt_num(cx, s.init.as_ref());
        self.ir.nodes.push(NodeIr {
            name: cx.qualify(&n.name),
            at: cx.origin(n.name_span.clone()),
            dynp,
            self_exc,
            inputs,
            init,
        });
    }

    fn field(&mut self, cx: &Ctx<'_>, f: &Item<spec::FieldSpec>) {
        let s = &f.spec;
        let Some(over) = self.name_ref(cx, &s.over) else {
            return;
        };
        let dynp = self.dynamics(
            cx,
            s.tau.as_ref(),
            s.h.as_ref(),
            s.beta.as_ref(),
            s.x0.as_ref(),
            s.noise.as_ref(),
        );
        let kernel = s.kernel.as_ref().and_then(|k| {
            let at = cx.origin(k.span());
            let k = k.get_ref();
            let c_exc = self.num(cx, &k.c_exc)?;
            let c_inh = self.opt_num(cx, k.c_inh.as_ref()).unwrap_or(0.0);
            let width = match (&k.sigma, &k.width) {
                (Some(s), None) => Width::Samples(self.num(cx, s)?),
                (None, Some(w)) => Width::Units(self.num(cx, w)?),
                _ => {
                    self.diags.push(
                        at.error(Code::BadKernel, "a kernel needs its width as 'sigma' (samples) or 'width' (dimension unit), not both", "this kernel")
                            .hint("Table A.4 uses sigma = 5.0 (samples)"),
                    );
                    return None;
                }
            };
            let truncate = match (&k.truncate, &k.half_width) {
                (Some(t), None) => Truncate::Widths(self.num(cx, t)?),
                (None, Some(h)) => Truncate::Samples(self.num(cx, h)?),
                (None, None) => Truncate::Widths(5.0),
                (Some(_), Some(_)) => {
                    self.diags.push(
                        at.error(Code::BadKernel, "give 'truncate' (in widths) or 'half_width' (in samples), not both", "this kernel"),
                    );
                    return None;
                }
            };
            Some(KernelIr {
                c_exc,
                c_inh,
                width,
                truncate,
                normalize: k.normalize,
                at,
            })
        });
        let inputs = self.inputs(cx, &s.inputs, true);
        let init = self.opt_num(cx, s.init.as_ref());
        self.ir.fields.push(FieldIr {
            name: cx.qualify(&f.name),
            at: cx.origin(f.name_span.clone()),
            over,
            dynp,
            kernel,
            circular: s
                .boundary
                .as_ref()
                .is_some_and(|b| *b.get_ref() == spec::BoundarySpec::Circular),
            inputs,
            init,
        });
    }

    fn couple(&mut self, cx: &Ctx<'_>, c: &Item<spec::CoupleSpec>) {
        let s = &c.spec;
        let from = self.name_ref(cx, &s.from);
        let to = self.name_ref(cx, &s.to);
        let weight = self.num(cx, &s.weight);
        let (Some(from), Some(to), Some(weight)) = (from, to, weight) else {
            return;
        };
        self.ir.couples.push(CoupleIr {
            from,
            to,
            weight,
            weight_at: cx.origin(s.weight.span()),
            sign: s.sign.as_ref().map(|s| match s.get_ref() {
                spec::SignSpec::Excitatory => Sign::Excitatory,
                spec::SignSpec::Inhibitory => Sign::Inhibitory,
            }),
            silences: s.silences,
            role: "coupling".into(),
        });
    }

    fn readout(&mut self, cx: &Ctx<'_>, r: &Item<spec::ReadoutSpec>) {
        let s = &r.spec;
        let Some(field) = self.name_ref(cx, &s.field) else {
            return;
        };
        let tau = self.opt_num(cx, s.tau.as_ref()).unwrap_or(1.0);
        let init = self.opt_num(cx, s.init.as_ref());
        self.ir.readouts.push(ReadoutIr {
            name: cx.qualify(&r.name),
            at: cx.origin(r.name_span.clone()),
            field,
            tau,
            init,
        });
    }

    fn timing(&mut self, cx: &Ctx<'_>, t: &Item<spec::TimingSpec>) {
        let s = &t.spec;
        let d = TimingParams::default();
        let rule = match s.rule.as_ref().map(|r| *r.get_ref()) {
            None | Some(spec::RuleSpec::Frequency) => TimeRule::Frequency,
            Some(spec::RuleSpec::Fixed) => TimeRule::Fixed,
            Some(spec::RuleSpec::Coupling) => TimeRule::Coupling,
        };
        let substeps = self
            .opt_num(cx, s.substeps.as_ref())
            .unwrap_or(f64::from(d.substeps));
        if !(1.0..=1000.0).contains(&substeps) || substeps.fract() != 0.0 {
            let at = s
                .substeps
                .as_ref()
                .map_or_else(|| cx.origin(t.name_span.clone()), |v| cx.origin(v.span()));
            self.diags.push(at.error(
                Code::BadTiming,
                format!("substeps must be a whole number from 1 to 1000, not {substeps}"),
                "here",
            ));
        }
        let a = self.opt_num(cx, s.a.as_ref()).unwrap_or(d.a);
        let params = TimingParams {
            tau: self.opt_num(cx, s.tau.as_ref()).unwrap_or(d.tau),
            a,
            update_rate: self.opt_num(cx, s.update_rate.as_ref()).unwrap_or(a),
            noise: self.opt_num(cx, s.noise.as_ref()).unwrap_or(d.noise),
            rule,
            coupling: self.opt_num(cx, s.coupling.as_ref()).unwrap_or(d.coupling),
            arrive: self.opt_num(cx, s.arrive.as_ref()).unwrap_or(d.arrive),
            min_half_cycle: self
                .opt_num(cx, s.min_half_cycle.as_ref())
                .unwrap_or(d.min_half_cycle),
            substeps: substeps.clamp(1.0, 1000.0) as u32,
            length_scale: self
                .opt_num(cx, s.length_scale.as_ref())
                .unwrap_or(d.length_scale),
        };
        let c_post = self.sig(cx, &s.c_post);
        let c_hopf = self.sig(cx, &s.c_hopf);
        let c_up = self.opt_sig(cx, s.c_up.as_ref());
        let target = self.sig(cx, &s.target);
        let current = self.sig(cx, &s.current);
        let post = self.sig(cx, &s.post);
        let half_cycle = self.sig(cx, &s.half_cycle);
        let tti = self.opt_sig(cx, s.time_to_impact.as_ref());
        let rule_gate = self.opt_sig(cx, s.rule_gate.as_ref());
        let init = self.opt_num(cx, s.init.as_ref()).unwrap_or(0.0);
        let (
            Some(c_post),
            Some(c_hopf),
            Some(c_up),
            Some(target),
            Some(current),
            Some(post),
            Some(half_cycle),
            Some(tti),
            Some(rule_gate),
        ) = (
            c_post, c_hopf, c_up, target, current, post, half_cycle, tti, rule_gate,
        )
        else {
            return;
        };
        if rule == TimeRule::Frequency && tti.is_none() {
            self.diags.push(
                cx.origin(t.name_span.clone())
                    .error(
                        Code::MissingKey,
                        "the frequency rule (eq. 3.3) needs 'time_to_impact'",
                        "this timing system",
                    )
                    .hint("add time_to_impact = \"ball.tim\", or rule = \"fixed\""),
            );
            return;
        }
        self.ir.timings.push(TimingIr {
            name: cx.qualify(&t.name),
            at: cx.origin(t.name_span.clone()),
            params,
            c_post,
            c_hopf,
            c_up: c_up.unwrap_or(SigIr::Lit(0.0)),
            target,
            current,
            post,
            half_cycle,
            time_to_impact: tti.unwrap_or(SigIr::Lit(f64::NAN)),
            rule_gate: rule_gate.unwrap_or(SigIr::Lit(1.0)),
            init,
        });
    }

    fn select(&mut self, cx: &Ctx<'_>, s: &Item<spec::SelectSpec>) {
        let mut cases = Vec::new();
        for c in &s.spec.cases {
            let (Some(w), Some(v)) = (self.sig(cx, &c.when), self.sig(cx, &c.value)) else {
                return;
            };
            cases.push((w, v));
        }
        let Some(default) = self.sig(cx, &s.spec.default) else {
            return;
        };
        self.ir.selects.push(SelectIr {
            name: cx.qualify(&s.name),
            at: cx.origin(s.name_span.clone()),
            cases,
            default,
        });
    }

    fn sensor(&mut self, cx: &Ctx<'_>, s: &Item<spec::SensorSpec>) {
        let at = cx.origin(s.name_span.clone());
        if !cx.scope.is_empty() {
            self.diags.push(
                at.error(Code::PortInModule, "ports are declared in the architecture file, not in a module", "sensor in a module")
                    .hint("declare the sensor in the architecture and pass it to the module as a signal parameter"),
            );
            return;
        }
        let hold = self
            .opt_num(cx, s.spec.hold.as_ref())
            .unwrap_or(cx.defaults.sensor_hold);
        let init = self.opt_num(cx, s.spec.init.as_ref()).unwrap_or(0.0);
        self.ir.sensors.push(SensorIr {
            name: s.name.clone(),
            at,
            unit: s
                .spec
                .unit
                .as_ref()
                .map_or_else(|| "1".into(), |u| u.get_ref().clone()),
            hold,
            init,
        });
    }

    fn motor(&mut self, cx: &Ctx<'_>, m: &Item<spec::MotorSpec>) {
        let at = cx.origin(m.name_span.clone());
        if !cx.scope.is_empty() {
            self.diags.push(
                at.error(
                    Code::PortInModule,
                    "ports are declared in the architecture file, not in a module",
                    "motor in a module",
                )
                .hint("declare the motor in the architecture with from = \"instance.signal\""),
            );
            return;
        }
        let Some(from) = self.sig(cx, &m.spec.from) else {
            return;
        };
        self.ir.motors.push(MotorIr {
            name: m.name.clone(),
            at,
            from,
            unit: m
                .spec
                .unit
                .as_ref()
                .map_or_else(|| "1".into(), |u| u.get_ref().clone()),
        });
    }

    // ---- constraint sugar ---------------------------------------------------

    #[allow(clippy::too_many_arguments)]
    fn sugar_node(
        &mut self,
        cx: &Ctx<'_>,
        name: String,
        name_span: Range<usize>,
        self_exc: Option<&Spanned<Num>>,
        init: Option<&Spanned<Num>>,
    ) -> String {
        let d = cx.defaults;
        let self_exc = self.opt_num(cx, self_exc).unwrap_or(4.0);
        let init = self.opt_num(cx, init);
        self.ir.nodes.push(NodeIr {
            name: name.clone(),
            at: cx.origin(name_span),
            dynp: DynIr {
                tau: d.tau,
                h: d.h,
                beta: d.beta,
                x0: d.x0,
                noise: d.noise,
            },
            self_exc,
            inputs: Vec::new(),
            init,
        });
        name
    }

    /// Add the coupling between a constraint node `node` and `other`, with the
    /// link's direction, sign and default weight (Table A.5).
    fn sugar_link(
        &mut self,
        cx: &Ctx<'_>,
        node: &str,
        other: Ref,
        link: Link,
        weight: Option<&Spanned<Num>>,
        role: &str,
    ) {
        let (w, weight_at) = match weight {
            Some(w) => match self.num(cx, w) {
                Some(v) => (v, cx.origin(w.span())),
                None => return,
            },
            None => (link.default, other.at.clone()),
        };
        let me = Ref {
            name: node.to_string(),
            scope: cx.scope.clone(),
            at: other.at.clone(),
        };
        let (from, to) = if link.outgoing {
            (me, other)
        } else {
            (other, me)
        };
        self.ir.couples.push(CoupleIr {
            from,
            to,
            weight: w,
            weight_at,
            sign: Some(link.sign),
            silences: link.sign == Sign::Inhibitory,
            role: role.to_string(),
        });
    }

    /// Resolve each `(name, link, weight)` and add its coupling to `node`.
    fn sugar_links(&mut self, cx: &Ctx<'_>, node: &str, role: &str, links: [SugarLink<'_>; 4]) {
        for (other, link, weight) in links {
            if let Some(o) = other
                && let Some(r) = self.name_ref(cx, o)
            {
                self.sugar_link(cx, node, r, link, weight, role);
            }
        }
    }

    fn precondition(&mut self, cx: &Ctx<'_>, c: &Item<spec::PreconditionSpec>) {
        let s = &c.spec;
        let name = self.sugar_node(
            cx,
            cx.qualify(&c.name),
            c.name_span.clone(),
            s.self_exc.as_ref(),
            s.init.as_ref(),
        );
        let role = format!("precondition '{name}'");
        self.sugar_links(
            cx,
            &name,
            &role,
            [
                (
                    s.activated_by.as_ref(),
                    Link::excite(6.0),
                    s.activation.as_ref(),
                ),
                (s.boosted_by.as_ref(), Link::excite(3.0), s.boost.as_ref()),
                (Some(&s.released_by), Link::RELEASE, s.release.as_ref()),
                (Some(&s.inhibits), Link::INHIBIT, s.inhibition.as_ref()),
            ],
        );
    }

    fn suppression(&mut self, cx: &Ctx<'_>, c: &Item<spec::SuppressionSpec>) {
        let s = &c.spec;
        let name = self.sugar_node(
            cx,
            cx.qualify(&c.name),
            c.name_span.clone(),
            s.self_exc.as_ref(),
            s.init.as_ref(),
        );
        let role = format!("suppression '{name}'");
        self.sugar_links(
            cx,
            &name,
            &role,
            [
                (Some(&s.by), Link::excite(3.0), s.activation.as_ref()),
                (s.boosted_by.as_ref(), Link::excite(3.0), s.boost.as_ref()),
                (None, Link::RELEASE, None),
                (Some(&s.inhibits), Link::INHIBIT, s.inhibition.as_ref()),
            ],
        );
    }

    fn competition(&mut self, cx: &Ctx<'_>, c: &Item<spec::CompetitionSpec>) {
        let s = &c.spec;
        let between = s.between.get_ref();
        if between.len() != 2 {
            self.diags.push(
                cx.origin(s.between.span())
                    .error(
                        Code::BadConstraint,
                        format!(
                            "a competition is between two intention nodes, not {}",
                            between.len()
                        ),
                        "here",
                    )
                    .hint("between = [\"a.int\", \"b.int\"]"),
            );
            return;
        }
        let (Some(a), Some(b)) = (
            self.name_ref(cx, &between[0]),
            self.name_ref(cx, &between[1]),
        ) else {
            return;
        };
        let boost = s.boosted_by.as_ref().and_then(|bb| self.name_ref(cx, bb));
        let role = format!("competition '{}'", cx.qualify(&c.name));
        // Two suppressions, each switched on by one intention node and inhibiting
        // the other (Fig. 2.9).
        for (k, (own, other)) in [(a.clone(), b.clone()), (b, a)].into_iter().enumerate() {
            let local = format!("{}.sup_{k}", c.name);
            let name = self.sugar_node(
                cx,
                cx.qualify(&local),
                c.name_span.clone(),
                s.self_exc.as_ref(),
                None,
            );
            self.sugar_link(
                cx,
                &name,
                own,
                Link::excite(3.0),
                s.activation.as_ref(),
                &role,
            );
            if let Some(bst) = &boost {
                self.sugar_link(
                    cx,
                    &name,
                    bst.clone(),
                    Link::excite(3.0),
                    s.boost.as_ref(),
                    &role,
                );
            }
            self.sugar_link(
                cx,
                &name,
                other,
                Link::INHIBIT,
                s.inhibition.as_ref(),
                &role,
            );
        }
    }

    // ---- modules ------------------------------------------------------------

    fn use_module(&mut self, cx: &Ctx<'_>, u: &Item<spec::UseSpec>) {
        let use_at = cx.origin(u.name_span.clone());
        let mod_at = cx.origin(u.spec.module.span());
        let rel = u.spec.module.get_ref();
        let path = cx.dir.join(rel);
        if cx.depth + 1 > MAX_DEPTH {
            self.diags.push(
                mod_at
                    .error(
                        Code::ModuleDepth,
                        format!("modules nest deeper than {MAX_DEPTH} levels"),
                        "here",
                    )
                    .hint("a module probably uses itself through another module"),
            );
            return;
        }
        let canon = std::fs::canonicalize(&path).unwrap_or_else(|_| path.clone());
        if self.stack.contains(&canon) {
            self.diags.push(
                mod_at.error(Code::ModuleCycle, format!("module '{rel}' uses itself"), "this use closes a cycle")
                    .hint("a module cannot contain an instance of itself, directly or through other modules"),
            );
            return;
        }
        let loaded =
            match self.load(&path, &canon) {
                Ok(l) => l,
                Err(msg) => {
                    self.diags
                        .push(mod_at.error(Code::ModuleNotFound, msg, "this module").hint(
                            format!(
                                "module paths are relative to the file that uses them ({})",
                                cx.dir.display()
                            ),
                        ));
                    return;
                }
            };
        let (file, parsed, parse_diags) = loaded;
        let frame = Label::new(
            cx.file,
            u.name_span.clone(),
            format!("while expanding `{}` from {rel}", cx.qualify(&u.name)),
        );
        let mut trace: Vec<Label> = vec![frame];
        trace.extend(cx.trace.iter().cloned());
        let trace: Rc<[Label]> = Rc::from(trace);
        for mut d in parse_diags {
            d.trace = trace.to_vec();
            self.diags.push(d);
        }
        let Some((m, _)) = &parsed.module else {
            if parsed.architecture.is_some() {
                self.diags.push(
                    mod_at
                        .error(
                            Code::NotAModule,
                            format!("'{rel}' is an architecture, not a module file"),
                            "not a module",
                        )
                        .hint("a module file has a [module] section instead of [architecture]"),
                );
            }
            return;
        };
        // Bind parameters at the use site.
        let mut env: HashMap<String, Bound> = HashMap::new();
        let mut failed: HashSet<String> = HashSet::new();
        for (key, value) in &u.spec.bind {
            let at = cx.origin(value.span());
            let Some(decl) = m.params.get(key) else {
                let mut d = at.error(
                    Code::UnknownParam,
                    format!("module '{rel}' has no parameter '{key}'"),
                    "not a parameter of this module",
                );
                let names: Vec<&str> = m.params.keys().map(String::as_str).collect();
                d = match did_you_mean(key, names.iter().copied()) {
                    Some(s) => d.hint(format!("did you mean '{s}'?")),
                    None => d.hint(format!("its parameters are: {}", names.join(", "))),
                };
                self.diags.push(d);
                continue;
            };
            let kind = *decl.get_ref().kind.get_ref();
            match self.bind_value(cx, key, kind, value, &at) {
                Some(b) => {
                    env.insert(key.clone(), b);
                }
                None => {
                    failed.insert(key.clone());
                }
            }
        }
        let mcx_scope = cx.qualify(&u.name);
        for (key, decl) in &m.params {
            if env.contains_key(key) || u.spec.bind.contains_key(key) {
                continue;
            }
            match &decl.get_ref().default {
                Some(def) => {
                    // A default is written in the module: names are local to the instance.
                    let kind = *decl.get_ref().kind.get_ref();
                    let inner = Ctx {
                        file,
                        dir: path.parent().map(Path::to_path_buf).unwrap_or_default(),
                        scope: mcx_scope.clone(),
                        env: &HashMap::new(),
                        failed: &HashSet::new(),
                        trace: trace.clone(),
                        defaults: cx.defaults,
                        depth: cx.depth + 1,
                    };
                    let at = inner.origin(def.span());
                    match self.bind_value(&inner, key, kind, def, &at) {
                        Some(b) => {
                            env.insert(key.clone(), b);
                        }
                        None => {
                            failed.insert(key.clone());
                        }
                    }
                }
                None => {
                    failed.insert(key.clone());
                    self.diags.push(
                        use_at
                            .error(
                                Code::UnboundParam,
                                format!("parameter '{key}' of module '{rel}' is not bound"),
                                "this instance",
                            )
                            .related(file, decl.span(), "declared here")
                            .hint(format!("add {key} = ... to bind of [use.{}]", u.name)),
                    );
                }
            }
        }
        self.stack.push(canon);
        let inner = Ctx {
            file,
            dir: path.parent().map(Path::to_path_buf).unwrap_or_default(),
            scope: mcx_scope,
            env: &env,
            failed: &failed,
            trace,
            defaults: cx.defaults,
            depth: cx.depth + 1,
        };
        self.expand(&parsed, inner);
        self.stack.pop();
    }

    fn bind_value(
        &mut self,
        cx: &Ctx<'_>,
        key: &str,
        kind: ParamKind,
        value: &Spanned<Sig>,
        at: &Origin,
    ) -> Option<Bound> {
        let b = match value.get_ref() {
            Sig::Lit(v) => {
                if !v.is_finite() {
                    self.diags.push(at.error(
                        Code::NonFinite,
                        format!("{v} is not a finite number"),
                        "not finite",
                    ));
                    return None;
                }
                Bound::Num(*v)
            }
            Sig::Name(n) if n.starts_with('$') => self.param(cx, n, at)?,
            Sig::Name(n) => {
                if !spec::read::valid_name(n) {
                    self.diags.push(at.error(
                        Code::BadName,
                        format!("'{n}' is not a valid name"),
                        "here",
                    ));
                    return None;
                }
                Bound::Name(cx.qualify(n))
            }
        };
        let ok = matches!(
            (kind, &b),
            (ParamKind::Number, Bound::Num(_))
                | (ParamKind::Signal, _)
                | (ParamKind::Element | ParamKind::Dimension, Bound::Name(_))
        );
        if !ok {
            let found = match &b {
                Bound::Num(v) => format!("the number {v}"),
                Bound::Name(n) => format!("the name '{n}'"),
            };
            self.diags.push(
                at.error(
                    Code::ParamKind,
                    format!(
                        "parameter '{key}' takes {} {}, not {found}",
                        if kind == ParamKind::Element {
                            "an"
                        } else {
                            "a"
                        },
                        kind.name()
                    ),
                    "wrong kind",
                )
                .hint(match kind {
                    ParamKind::Number => "write a number".to_string(),
                    ParamKind::Element => "write the name of a node or field".to_string(),
                    ParamKind::Dimension => "write the name of a dimension".to_string(),
                    ParamKind::Signal => "write a number or a name".to_string(),
                }),
            );
            return None;
        }
        Some(b)
    }

    fn load(
        &mut self,
        path: &Path,
        canon: &Path,
    ) -> Result<(FileId, Rc<ParsedFile>, Vec<Diagnostic>), String> {
        if let Some(l) = self.cache.get(canon) {
            return Ok((l.file, l.parsed.clone(), l.diags.clone()));
        }
        let text = read_text(path)?;
        let file = self.sources.add(path.display().to_string(), text);
        let (parsed, diags) = spec::parse_file(file, self.sources.text(file));
        let parsed = Rc::new(parsed);
        self.cache.insert(
            canon.to_path_buf(),
            Loaded {
                file,
                parsed: parsed.clone(),
                diags: diags.clone(),
            },
        );
        Ok((file, parsed, diags))
    }
}
