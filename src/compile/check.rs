//! Resolve and validate: look every name up, check every rule of "Compiler
//! checks" (design.md), and build the dependency graph. The result, [`Checked`],
//! is the proof lowering requires: every reference resolved to an index, every
//! number in range.

// `!(x > 0.0)` is deliberate throughout: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use std::collections::HashMap;

use petgraph::graph::{DiGraph, NodeIndex};

use super::ir::*;
use crate::diag::{Code, Diagnostic, did_you_mean, show};
use crate::plan::{Signal, TimingVar};
use crate::world::PortDecl;

/// Largest sample count of one dimension.
pub const MAX_SAMPLES: f64 = 1_000_000.0;
/// Largest total number of field samples.
pub const MAX_TOTAL_SAMPLES: usize = 20_000_000;

/// What a name refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sym {
    /// Node `i`.
    Node(u32),
    /// Field `i`.
    Field(u32),
    /// Dimension `i`.
    Dim(u32),
    /// Readout `i`.
    Readout(u32),
    /// Timing system `i` itself.
    Timing(u32),
    /// A variable of timing system `i`.
    TimingVar(u32, TimingVar),
    /// Select `i`.
    Select(u32),
    /// Sensor `i`.
    Sensor(u32),
    /// Motor `i`.
    Motor(u32),
}

impl Sym {
    fn what(self) -> &'static str {
        match self {
            Sym::Node(_) => "a node",
            Sym::Field(_) => "a field",
            Sym::Dim(_) => "a dimension",
            Sym::Readout(_) => "a readout",
            Sym::Timing(_) => "a timing system",
            Sym::TimingVar(..) => "a timing variable",
            Sym::Select(_) => "a select",
            Sym::Sensor(_) => "a sensor port",
            Sym::Motor(_) => "a motor port",
        }
    }
}

/// Kind of an edge of the dependency graph.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EdgeKind {
    /// A weighted coupling (or input) between dynamic elements.
    Coupling(f64),
    /// A signal read (gate, target, boost source, ...).
    Signal,
}

/// The flattened dependency graph: elements and what flows between them.
#[derive(Debug, Clone, Default)]
pub struct Graph {
    /// Nodes are `(full name, kind)`.
    pub graph: DiGraph<(String, &'static str), EdgeKind>,
    index: HashMap<String, NodeIndex>,
}

impl Graph {
    fn node(&mut self, name: &str, kind: &'static str) -> NodeIndex {
        if let Some(&i) = self.index.get(name) {
            return i;
        }
        let i = self.graph.add_node((name.to_string(), kind));
        self.index.insert(name.to_string(), i);
        i
    }
    fn edge(&mut self, from: &str, to: &str, kind: EdgeKind) {
        if let (Some(&a), Some(&b)) = (self.index.get(from), self.index.get(to)) {
            self.graph.add_edge(a, b, kind);
        }
    }
}

/// A resolved coupling.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum End {
    /// Node index.
    Node(u32),
    /// Field index.
    Field(u32),
}

/// The validated architecture: the IR plus every lookup already done.
#[derive(Debug)]
pub struct Checked {
    /// The expanded elements.
    pub ir: Ir,
    /// Dimension index of each field.
    pub field_dims: Vec<u32>,
    /// Resolved ends of each coupling.
    pub couple_ends: Vec<(End, End)>,
    /// Every name and what it refers to.
    syms: HashMap<String, Sym>,
    /// Field index of each readout.
    pub readout_fields: Vec<u32>,
    /// Selects in evaluation order.
    pub select_order: Vec<u32>,
    /// The dependency graph.
    pub graph: Graph,
}

impl Checked {
    /// The resolved signal of `s` (checked to resolve before this proof was made).
    pub fn signal(&self, s: &SigIr) -> Signal {
        match s {
            SigIr::Lit(v) => Signal::Const(*v),
            SigIr::Ref(r) => match self.syms.get(&r.name) {
                Some(Sym::Node(i)) => Signal::NodeOutput(*i),
                Some(Sym::Readout(i)) => Signal::Readout(*i),
                Some(Sym::Select(i)) => Signal::Select(*i),
                Some(Sym::Sensor(i)) => Signal::Sensor(*i),
                Some(Sym::TimingVar(i, v)) => Signal::Timing(*i, *v),
                // Unreachable for a checked IR: `check` rejects every other case.
                _ => Signal::Const(0.0),
            },
        }
    }
}

/// The ports a world offers, for `dfc check --world`.
#[derive(Debug, Clone)]
pub struct WorldPorts<'a> {
    /// World name.
    pub name: &'a str,
    /// Sensors it provides.
    pub sensors: &'a [PortDecl],
    /// Motors it accepts.
    pub motors: &'a [PortDecl],
}

struct Checker<'w> {
    diags: Vec<Diagnostic>,
    syms: HashMap<String, Sym>,
    origins: HashMap<String, Origin>,
    world: Option<WorldPorts<'w>>,
    /// Did-you-mean searches done for unknown elements.
    suggested: usize,
    /// Nodes and fields with dt/tau > 1: (dt/tau, where, name), reported
    /// together by [`Checker::euler_elements`].
    euler: Vec<(f64, Origin, String)>,
}

/// More elements than this over the Euler limit are reported as one problem of `dt`.
const EULER_GROUP: usize = 3;

/// Unknown elements that get a did-you-mean search; later ones get none.
const MAX_SUGGESTIONS: usize = 100;

/// Resolve and validate `ir`. Returns the proof for lowering when there is no error;
/// diagnostics (warnings included) either way.
pub fn check(ir: Ir, world: Option<WorldPorts<'_>>) -> (Option<Checked>, Vec<Diagnostic>) {
    let mut c = Checker {
        diags: Vec::new(),
        syms: HashMap::new(),
        origins: HashMap::new(),
        world,
        suggested: 0,
        euler: Vec::new(),
    };
    c.declare_all(&ir);
    let mut graph = Graph::default();
    for n in &ir.nodes {
        graph.node(&n.name, "node");
    }
    for n in &ir.nodes {
        if n.self_exc != 0.0 {
            graph.edge(&n.name, &n.name, EdgeKind::Coupling(n.self_exc));
        }
    }
    for f in &ir.fields {
        graph.node(&f.name, "field");
    }
    for r in &ir.readouts {
        graph.node(&r.name, "readout");
    }
    for t in &ir.timings {
        graph.node(&t.name, "timing");
    }
    for s in &ir.selects {
        graph.node(&s.name, "select");
    }
    for s in &ir.sensors {
        graph.node(&s.name, "sensor");
    }
    for m in &ir.motors {
        graph.node(&m.name, "motor");
    }

    // Dimensions and sizes.
    let mut total = 0usize;
    for d in &ir.dims {
        c.dimension(d);
    }
    let mut field_dims = Vec::new();
    for f in &ir.fields {
        let dim = match c.lookup(&f.over) {
            Some(Sym::Dim(i)) => Some(i),
            Some(other) => {
                c.diags.push(
                    f.over
                        .at
                        .error(
                            Code::WrongKind,
                            format!("'{}' is {}, not a dimension", f.over.name, other.what()),
                            "needs a dimension",
                        )
                        .hint(
                            "declare the dimension with [dimension.NAME] range = [..] samples = N",
                        ),
                );
                None
            }
            None => None,
        };
        field_dims.push(dim.unwrap_or(u32::MAX));
        if let Some(i) = dim {
            total = total.saturating_add(samples_of(&ir.dims[i as usize]));
        }
    }
    if total > MAX_TOTAL_SAMPLES {
        let at = ir.fields.first().map(|f| f.at.clone());
        let mut d = Diagnostic::error(
            Code::AbsurdSize,
            format!("the fields hold {total} samples in all; the limit is {MAX_TOTAL_SAMPLES}"),
        )
        .hint("use fewer samples per dimension");
        if let Some(at) = at {
            d = d
                .at(at.file, at.span.clone(), "first field")
                .with_trace(&at.trace);
        }
        c.diags.push(d);
    }

    // Elements.
    let dt = ir.dt;
    for n in &ir.nodes {
        c.dynamics(&n.dynp, dt, &n.at, &n.name);
        c.bias(n.dynp.h, &n.inputs, &n.at, &n.name);
        for i in &n.inputs {
            c.input(i, &mut graph, &n.name, None, &ir);
        }
    }
    for (k, f) in ir.fields.iter().enumerate() {
        c.dynamics(&f.dynp, dt, &f.at, &f.name);
        c.bias(f.dynp.h, &f.inputs, &f.at, &f.name);
        // An unusable dimension is reported once, by `dimension`; widths in its
        // unit are not checked against it.
        let dim = ir
            .dims
            .get(field_dims[k] as usize)
            .filter(|d| usable_dim(d));
        if let (Some(kernel), Some(dim)) = (&f.kernel, dim) {
            c.kernel(kernel, dim);
        }
        for i in &f.inputs {
            c.input(i, &mut graph, &f.name, dim, &ir);
        }
    }
    c.euler_elements(dt, ir.dt_at.as_ref());
    let mut couple_ends = Vec::new();
    for cp in &ir.couples {
        let from = c.end(&cp.from, "from");
        let to = c.end(&cp.to, "to");
        if let (Some(a), Some(b)) = (from, to) {
            if let (End::Field(fa), End::Field(fb)) = (a, b) {
                c.field_pair(&ir, &field_dims, fa, fb, cp);
            }
            graph.edge(&cp.from.name, &cp.to.name, EdgeKind::Coupling(cp.weight));
            couple_ends.push((a, b));
        } else {
            couple_ends.push((End::Node(u32::MAX), End::Node(u32::MAX)));
        }
        c.sign(cp);
    }
    c.silencing(&ir, &couple_ends, &field_dims);
    // The bound on each element's input is only meaningful once every coupling
    // and dimension resolved: an unresolved one would make its target look dead.
    if !c.diags.iter().any(Diagnostic::is_error) {
        c.never_active(&ir, &couple_ends, &field_dims);
    }

    let mut readout_fields = Vec::new();
    for r in &ir.readouts {
        let f = match c.lookup(&r.field) {
            Some(Sym::Field(i)) => i,
            Some(other) => {
                c.diags.push(r.field.at.error(
                    Code::WrongKind,
                    format!(
                        "'{}' is {}; a readout reads a field",
                        r.field.name,
                        other.what()
                    ),
                    "needs a field",
                ));
                u32::MAX
            }
            None => u32::MAX,
        };
        if !(r.tau.is_finite() && r.tau > 0.0) {
            c.diags.push(r.at.error(
                Code::BadTau,
                format!("readout tau must be positive, not {}", r.tau),
                "this readout",
            ));
        }
        graph.edge(&r.field.name, &r.name, EdgeKind::Signal);
        readout_fields.push(f);
    }
    for t in &ir.timings {
        let p = &t.params;
        if !(p.tau > 0.0) {
            c.diags.push(t.at.error(
                Code::BadTau,
                format!("timing tau must be positive, not {}", p.tau),
                "this timing system",
            ));
        } else {
            let ratio = dt / (p.tau * f64::from(p.substeps));
            c.euler(ratio, &t.at, &t.name, "dt / (tau · substeps)");
            // The postural pull (eq. 3.1) and the update (eq. 3.8) are rates too.
            let rate = p.a.max(p.update_rate);
            if rate.is_finite() && rate > 0.0 {
                let what = "dt · max(a, update_rate) / (tau · substeps)";
                let fix = "lower a or update_rate, or raise substeps";
                c.euler_hint(ratio * rate, &t.at, &t.name, what, fix);
            }
        }
        for (what, v) in [
            ("a", p.a),
            ("update_rate", p.update_rate),
            ("arrive", p.arrive),
            ("min_half_cycle", p.min_half_cycle),
            ("noise", p.noise),
            ("coupling", p.coupling),
        ] {
            if v < 0.0 || ((what == "arrive" || what == "min_half_cycle") && v <= 0.0) {
                c.diags.push(t.at.error(
                    Code::BadTiming,
                    format!("timing '{what}' must be positive, not {v}"),
                    "this timing system",
                ));
            }
        }
        for s in [
            &t.c_post,
            &t.c_hopf,
            &t.c_up,
            &t.target,
            &t.current,
            &t.post,
            &t.half_cycle,
            &t.time_to_impact,
            &t.rule_gate,
        ] {
            c.signal(s, &mut graph, &t.name);
        }
    }
    for s in &ir.selects {
        for (g, v) in &s.cases {
            c.signal(g, &mut graph, &s.name);
            c.signal(v, &mut graph, &s.name);
        }
        c.signal(&s.default, &mut graph, &s.name);
    }
    for s in &ir.sensors {
        if !(0.0..=1e6).contains(&s.hold) || s.hold.fract() != 0.0 {
            c.diags.push(s.at.error(
                Code::BadPort,
                format!(
                    "hold must be a whole number of steps from 0 to 1000000, not {}",
                    s.hold
                ),
                "this sensor",
            ));
        }
    }
    for m in &ir.motors {
        c.signal(&m.from, &mut graph, &m.name);
    }
    c.ports(&ir);
    let select_order = c.select_order(&ir);

    let failed = c.diags.iter().any(Diagnostic::is_error);
    let diags = c.diags;
    if failed {
        return (None, diags);
    }
    (
        Some(Checked {
            ir,
            field_dims,
            couple_ends,
            syms: c.syms.clone(),
            readout_fields,
            select_order,
            graph,
        }),
        diags,
    )
}

/// "coupling 'a' → 'b'", naming the constraint a sugar coupling came from.
fn describe(cp: &CoupleIr) -> String {
    let ends = format!("coupling '{}' → '{}'", cp.from.name, cp.to.name);
    if cp.role == "coupling" {
        ends
    } else {
        format!("{ends} of {}", cp.role)
    }
}

/// Metric distance between neighbouring samples of `d`.
fn step_of(d: &DimIr) -> f64 {
    (d.max - d.min) / (d.samples - 1.0)
}

/// Whether `d` passes every check of `Checker::dimension`.
fn usable_dim(d: &DimIr) -> bool {
    d.samples.fract() == 0.0
        && d.samples >= 2.0
        && d.samples <= MAX_SAMPLES
        && d.min < d.max
        && step_of(d).is_normal()
}

/// A width in samples with which `exp(−d²/2σ²)` can be computed: positive, and
/// with a square that neither overflows nor underflows (a σ² of 0 makes the
/// centre 0/0 = NaN).
fn usable_width(sigma: f64) -> bool {
    sigma > 0.0 && (sigma * sigma).is_normal()
}

fn samples_of(d: &DimIr) -> usize {
    if d.samples.is_finite() && d.samples >= 2.0 && d.samples <= MAX_SAMPLES {
        d.samples as usize
    } else {
        0
    }
}

impl Checker<'_> {
    fn declare(&mut self, name: &str, sym: Sym, at: &Origin) {
        if let Some(prev) = self.origins.get(name) {
            let prev_what = self.syms[name].what();
            self.diags.push(
                at.error(
                    Code::DuplicateName,
                    format!("'{name}' is defined twice"),
                    format!("{} named '{name}'", sym.what()),
                )
                .related(
                    prev.file,
                    prev.span.clone(),
                    format!("{prev_what} of that name is here"),
                )
                .hint("names are shared by all element kinds; rename one of them"),
            );
            return;
        }
        self.syms.insert(name.to_string(), sym);
        self.origins.insert(name.to_string(), at.clone());
    }

    fn declare_all(&mut self, ir: &Ir) {
        for (i, d) in ir.dims.iter().enumerate() {
            self.declare(&d.name, Sym::Dim(i as u32), &d.at);
        }
        for (i, n) in ir.nodes.iter().enumerate() {
            self.declare(&n.name, Sym::Node(i as u32), &n.at);
        }
        for (i, f) in ir.fields.iter().enumerate() {
            self.declare(&f.name, Sym::Field(i as u32), &f.at);
        }
        for (i, r) in ir.readouts.iter().enumerate() {
            self.declare(&r.name, Sym::Readout(i as u32), &r.at);
        }
        for (i, t) in ir.timings.iter().enumerate() {
            self.declare(&t.name, Sym::Timing(i as u32), &t.at);
            for v in TimingVar::ALL {
                let name = format!("{}.{}", t.name, v.name());
                self.declare(&name, Sym::TimingVar(i as u32, v), &t.at);
            }
        }
        for (i, s) in ir.selects.iter().enumerate() {
            self.declare(&s.name, Sym::Select(i as u32), &s.at);
        }
        for (i, s) in ir.sensors.iter().enumerate() {
            self.declare(&s.name, Sym::Sensor(i as u32), &s.at);
        }
        for (i, m) in ir.motors.iter().enumerate() {
            // Motors are written to, never read: keep them out of the name space
            // shared with sensors only when names differ.
            if self.syms.contains_key(&m.name) && matches!(self.syms[&m.name], Sym::Sensor(_)) {
                continue;
            }
            self.declare(&m.name, Sym::Motor(i as u32), &m.at);
        }
    }

    fn lookup(&mut self, r: &Ref) -> Option<Sym> {
        if let Some(&s) = self.syms.get(&r.name) {
            return Some(s);
        }
        let prefix = if r.scope.is_empty() {
            String::new()
        } else {
            format!("{}.", r.scope)
        };
        let written = r.name.strip_prefix(&prefix).unwrap_or(&r.name).to_string();
        let local = self
            .syms
            .keys()
            .filter_map(|k| k.strip_prefix(prefix.as_str()));
        let mut d = r.at.error(
            Code::UnknownElement,
            format!("unknown element '{written}'"),
            "not defined",
        );
        // Each suggestion scans every name: past a budget (a file this broken is
        // not a few typos) stop suggesting, so that checking stays linear.
        self.suggested += 1;
        let guess = if self.suggested <= MAX_SUGGESTIONS {
            did_you_mean(&written, local)
        } else {
            None
        };
        d = match guess {
            Some(s) => d.hint(format!("did you mean '{s}'?")),
            None if !r.scope.is_empty() => d.hint("inside a module only its own elements and its parameters are visible; pass outside names in as parameters"),
            None => d.hint("define it, or check the spelling"),
        };
        self.diags.push(d);
        None
    }

    fn dimension(&mut self, d: &DimIr) {
        if !(d.samples.fract() == 0.0 && d.samples >= 2.0) {
            self.diags.push(
                d.samples_at
                    .error(
                        Code::BadDimension,
                        format!(
                            "samples must be a whole number ≥ 2, not {}",
                            show(d.samples)
                        ),
                        "here",
                    )
                    .hint("e.g. samples = 81"),
            );
        } else if d.samples > MAX_SAMPLES {
            self.diags.push(
                d.samples_at
                    .error(
                        Code::AbsurdSize,
                        format!(
                            "{} samples is absurd for one dimension; the limit is {MAX_SAMPLES}",
                            show(d.samples)
                        ),
                        "here",
                    )
                    .hint("DFT fields rarely need more than a few hundred samples"),
            );
        }
        if !(d.min < d.max) {
            self.diags.push(d.range_at.error(
                Code::BadDimension,
                format!(
                    "range [{}, {}] is empty: min must be below max",
                    show(d.min),
                    show(d.max)
                ),
                "here",
            ));
        } else if d.samples.fract() == 0.0
            && (2.0..=MAX_SAMPLES).contains(&d.samples)
            && !step_of(d).is_normal()
        {
            self.diags.push(
                d.range_at
                    .error(
                        Code::BadDimension,
                        format!(
                            "range [{}, {}] over {} samples gives a sample spacing of {}, which is not a usable number",
                            show(d.min),
                            show(d.max),
                            d.samples,
                            show(step_of(d))
                        ),
                        "here",
                    )
                    .hint("give the range in a unit in which its ends are of ordinary magnitude"),
            );
        }
    }

    fn euler(&mut self, ratio: f64, at: &Origin, name: &str, what: &str) {
        self.euler_hint(ratio, at, name, what, "make tau larger or dt smaller");
    }

    /// Euler stability of a rate: an error when `ratio` (step × rate) ≥ 2, a
    /// warning above 1; `fix` says which knobs lower it.
    fn euler_hint(&mut self, ratio: f64, at: &Origin, name: &str, what: &str, fix: &str) {
        if ratio >= 2.0 {
            self.diags.push(
                at.error(
                    Code::EulerUnstable,
                    format!("'{name}' is unstable under Euler: {what} = {ratio:.3} ≥ 2"),
                    "this element",
                )
                .hint(format!(
                    "{fix} ({what} must stay below 2, and should stay at or below 1)"
                )),
            );
        } else if ratio > 1.0 {
            self.diags.push(
                at.warning(
                    Code::EulerStability,
                    format!("'{name}' overshoots under Euler: {what} = {ratio:.3} > 1"),
                    "this element",
                )
                .hint(format!("{fix} so that {what} ≤ 1")),
            );
        }
    }

    /// The nodes and fields over the Euler limit: one problem each, or — when a
    /// `dt` too large for many of them is the cause (say, after changing it) — one
    /// problem at `dt` naming them, per severity.
    fn euler_elements(&mut self, dt: f64, dt_at: Option<&Origin>) {
        let all = std::mem::take(&mut self.euler);
        let (unstable, overshoot): (Vec<_>, Vec<_>) = all.into_iter().partition(|e| e.0 >= 2.0);
        for (group, limit) in [(unstable, 2.0), (overshoot, 1.0)] {
            let Some(dt_at) = dt_at.filter(|_| group.len() > EULER_GROUP) else {
                for (ratio, at, name) in &group {
                    self.euler(*ratio, at, name, "dt/tau");
                }
                continue;
            };
            let worst = group.iter().map(|e| e.0).fold(0.0, f64::max);
            let min_tau = group.iter().map(|e| dt / e.0).fold(f64::INFINITY, f64::min);
            let names: Vec<&str> = group.iter().map(|e| e.2.as_str()).collect();
            let listed = if names.len() > 5 {
                format!("{} and {} more", names[..4].join(", "), names.len() - 4)
            } else {
                names.join(", ")
            };
            let (mut d, fix) = if limit >= 2.0 {
                let d = dt_at.error(
                    Code::EulerUnstable,
                    format!(
                        "dt = {dt} s is unstable under Euler for {} elements (dt/tau up to {worst:.3} ≥ 2): {listed}",
                        group.len()
                    ),
                    "this dt",
                );
                let fix = format!(
                    "dt must stay below 2·tau = {:.4} s for every element, and should stay at or below tau = {min_tau:.4} s; or make those taus larger",
                    2.0 * min_tau
                );
                (d, fix)
            } else {
                let d = dt_at.warning(
                    Code::EulerStability,
                    format!(
                        "dt = {dt} s overshoots under Euler for {} elements (dt/tau up to {worst:.3} > 1): {listed}",
                        group.len()
                    ),
                    "this dt",
                );
                (
                    d,
                    format!(
                        "make dt at most the smallest tau, {min_tau:.4} s, or make those taus larger"
                    ),
                )
            };
            for (ratio, at, name) in group.iter().take(3) {
                d = d.related(
                    at.file,
                    at.span.clone(),
                    format!("'{name}': dt/tau = {ratio:.3}"),
                );
            }
            self.diags.push(d.hint(fix));
        }
    }

    fn dynamics(&mut self, d: &DynIr, dt: f64, at: &Origin, name: &str) {
        if !(d.tau > 0.0) {
            self.diags.push(at.error(
                Code::BadTau,
                format!("tau of '{name}' must be positive, not {}", d.tau),
                "this element",
            ));
        } else if dt > 0.0 && dt / d.tau > 1.0 {
            self.euler.push((dt / d.tau, at.clone(), name.to_owned()));
        }
        if d.noise < 0.0 {
            self.diags.push(at.error(
                Code::BadNoise,
                format!(
                    "noise of '{name}' is a standard deviation and cannot be negative ({})",
                    d.noise
                ),
                "this element",
            ));
        }
        if !(d.beta > 0.0) {
            self.diags.push(
                at.error(
                    Code::BadSigmoid,
                    format!("sigmoid beta of '{name}' must be positive, not {}", d.beta),
                    "this element",
                )
                .hint("Table A.3 uses beta = 5"),
            );
        }
    }

    /// The resting level plus the constant inputs (the plan's `bias`) must be a
    /// number: each is finite, but their sum can overflow.
    fn bias(&mut self, h: f64, inputs: &[InputIr], at: &Origin, name: &str) {
        // Summed as lowering sums it.
        let constants: f64 = inputs
            .iter()
            .map(|i| match i.kind {
                InputKind::Constant(c) => c,
                _ => 0.0,
            })
            .sum();
        let bias = h + constants;
        if !bias.is_finite() {
            self.diags.push(
                at.error(
                    Code::NonFinite,
                    format!(
                        "the resting level plus the constant inputs of '{name}' overflow to {bias}"
                    ),
                    "this element",
                )
                .hint("activation levels are of order 1-10 (Table A.3: h = -5)"),
            );
        }
    }

    fn kernel(&mut self, k: &KernelIr, dim: &DimIr) {
        if k.c_inh < 0.0 {
            self.diags.push(
                k.at.warning(
                    Code::SignMismatch,
                    format!(
                        "c_inh = {} is negative: global inhibition would excite",
                        k.c_inh
                    ),
                    "this kernel",
                )
                .hint("c_inh is subtracted (eq. 2.8); give it as a positive number"),
            );
        }
        let sigma = match k.width {
            Width::Samples(s) => s,
            Width::Units(w) => w / step_of(dim),
        };
        if !usable_width(sigma) {
            self.diags.push(
                k.at.error(
                    Code::BadKernel,
                    format!(
                        "kernel width must be a positive number of samples, not {}",
                        show(sigma)
                    ),
                    "this kernel",
                )
                .hint("Table A.4 uses sigma = 5.0 (samples)"),
            );
            return;
        }
        let half = match k.truncate {
            Truncate::Widths(t) => t * sigma,
            Truncate::Samples(h) => h,
        };
        if !(half >= 0.0) || half > MAX_SAMPLES {
            self.diags.push(
                k.at.error(
                    Code::BadKernel,
                    format!(
                        "kernel half-width of {} samples is out of range",
                        show(half)
                    ),
                    "this kernel",
                )
                .hint("truncate must be positive and the kernel no wider than the field"),
            );
        }
    }

    fn signal(&mut self, s: &SigIr, graph: &mut Graph, reader: &str) -> Option<Signal> {
        let SigIr::Ref(r) = s else {
            return None;
        };
        let sym = self.lookup(r)?;
        let sig = match sym {
            Sym::Node(i) => Signal::NodeOutput(i),
            Sym::Readout(i) => Signal::Readout(i),
            Sym::Select(i) => Signal::Select(i),
            Sym::Sensor(i) => Signal::Sensor(i),
            Sym::TimingVar(i, v) => Signal::Timing(i, v),
            other => {
                let hint = match other {
                    Sym::Field(_) => "read a field's peak position with [readout.NAME] field = \"...\"".to_string(),
                    Sym::Timing(_) => format!("name one of its variables, e.g. '{}.x' or '{}.x_init'", r.name, r.name),
                    _ => "a signal is a number, a sensor, a node, a readout, a select or a timing variable".to_string(),
                };
                self.diags.push(
                    r.at.error(
                        Code::NotASignal,
                        format!(
                            "'{}' is {}, which cannot be read as a signal",
                            r.name,
                            other.what()
                        ),
                        "not a signal",
                    )
                    .hint(hint),
                );
                return None;
            }
        };
        // A timing variable is drawn as an edge from its timing system.
        let src = match sym {
            Sym::TimingVar(..) => r.name.rsplit_once('.').map_or(r.name.as_str(), |(a, _)| a),
            _ => r.name.as_str(),
        };
        graph.edge(src, reader, EdgeKind::Signal);
        Some(sig)
    }

    #[allow(clippy::too_many_arguments)]
    fn input(
        &mut self,
        i: &InputIr,
        graph: &mut Graph,
        reader: &str,
        dim: Option<&DimIr>,
        _ir: &Ir,
    ) {
        match &i.kind {
            InputKind::Constant(_) => {}
            InputKind::Boost {
                signal, sigmoid, ..
            } => {
                self.signal(signal, graph, reader);
                if let Some((beta, _)) = sigmoid
                    && !(*beta > 0.0)
                {
                    self.diags.push(i.at.error(
                        Code::BadSigmoid,
                        format!("sigmoid beta must be positive, not {beta}"),
                        "this input",
                    ));
                }
            }
            InputKind::Gauss {
                center,
                width,
                gain,
                ..
            } => {
                self.signal(center, graph, reader);
                if let Some(g) = gain {
                    self.signal(g, graph, reader);
                }
                // In samples where the dimension is known (as lowering will use it).
                let w = match (width, dim) {
                    (Width::Units(u), Some(d)) => *u / step_of(d),
                    (Width::Samples(s) | Width::Units(s), _) => *s,
                };
                if !usable_width(w) {
                    self.diags.push(
                        i.at.error(
                            Code::BadInput,
                            format!(
                                "a Gaussian's width must be a positive number of samples, not {}",
                                show(w)
                            ),
                            "this input",
                        )
                        .hint(
                            "e.g. sigma = 2.0 (samples) or width = 0.02 (in the dimension's unit)",
                        ),
                    );
                }
                if let (Some(d), SigIr::Lit(c)) = (dim, center)
                    && (*c < d.min || *c > d.max)
                {
                    self.diags.push(i.at.warning(
                        Code::OutOfRange,
                        format!(
                            "Gaussian centre {c} lies outside the dimension [{}, {}]",
                            d.min, d.max
                        ),
                        "this input",
                    ));
                }
            }
            InputKind::Near { a, b, within, .. } => {
                self.signal(a, graph, reader);
                self.signal(b, graph, reader);
                if !(*within > 0.0) {
                    self.diags.push(i.at.error(
                        Code::BadInput,
                        format!("'within' must be positive, not {within}"),
                        "this input",
                    ));
                }
            }
        }
    }

    fn end(&mut self, r: &Ref, which: &str) -> Option<End> {
        match self.lookup(r)? {
            Sym::Node(i) => Some(End::Node(i)),
            Sym::Field(i) => Some(End::Field(i)),
            other => {
                let hint = match other {
                    Sym::Sensor(_) | Sym::Readout(_) | Sym::Select(_) | Sym::TimingVar(..) => {
                        "signals enter nodes and fields as inputs: inputs = [{ boost = \"...\", weight = ... }]"
                    }
                    _ => "couplings connect nodes and fields",
                };
                self.diags.push(
                    r.at.error(
                        Code::BadCouplingEnd,
                        format!(
                            "'{}' is {} and cannot be the '{which}' end of a coupling",
                            r.name,
                            other.what()
                        ),
                        "not a node or field",
                    )
                    .hint(hint),
                );
                None
            }
        }
    }

    fn field_pair(&mut self, ir: &Ir, dims: &[u32], a: u32, b: u32, cp: &CoupleIr) {
        let (da, db) = (dims[a as usize], dims[b as usize]);
        if da == db || da == u32::MAX || db == u32::MAX {
            return;
        }
        let (x, y) = (&ir.dims[da as usize], &ir.dims[db as usize]);
        if x.unit != y.unit {
            self.diags.push(
                cp.to.at.error(Code::DimensionMismatch, format!("'{}' spans '{}' ({}) but '{}' spans '{}' ({})", cp.from.name, x.name, x.unit, cp.to.name, y.name, y.unit), "different dimensions")
                    .hint("field→field couplings follow a shared dimension; give both dimensions the same unit to resample, or couple through a node"),
            );
        } else if x.max < y.min || y.max < x.min {
            self.diags.push(
                cp.to
                    .at
                    .warning(
                        Code::DimensionMismatch,
                        format!(
                            "'{}' and '{}' do not overlap: [{}, {}] vs [{}, {}]",
                            x.name, y.name, x.min, x.max, y.min, y.max
                        ),
                        "no overlap",
                    )
                    .hint("the coupling would carry nothing"),
            );
        }
    }

    fn sign(&mut self, cp: &CoupleIr) {
        let bad = match cp.sign {
            Some(Sign::Excitatory) => cp.weight < 0.0,
            Some(Sign::Inhibitory) => cp.weight > 0.0,
            None => false,
        };
        if bad {
            let (role, need) = match cp.sign {
                Some(Sign::Excitatory) => ("excitatory", "≥ 0"),
                _ => ("inhibitory", "≤ 0"),
            };
            self.diags.push(
                cp.weight_at
                    .error(
                        Code::SignMismatch,
                        format!("{} is {role} but its weight is {}", describe(cp), cp.weight),
                        format!("needs {need}"),
                    )
                    .hint(format!(
                        "an {role} coupling needs a weight {need}; write {}",
                        -cp.weight
                    )),
            );
        }
    }

    /// The inequality of sec. 2.2.2, `|c_CoS,i| > c_t,i − |h| + c_exc,i`, for every
    /// coupling that must silence its target: the inhibition must pull the target
    /// below threshold against its self-excitation, its constant inputs and its
    /// strongest other excitatory coupling.
    fn silencing(&mut self, ir: &Ir, ends: &[(End, End)], _dims: &[u32]) {
        // The strongest excitatory coupling into each node from another node,
        // computed once (per silencing coupling it made the check quadratic). The
        // silencing coupling itself is never among them: its weight is ≤ 0.
        // Nodes whose constant input alone exceeds |h| (task nodes) are on all the
        // time: their excitation adds to the strongest of the others, which may or
        // may not be on together and so count once.
        let tonic: Vec<bool> = ir
            .nodes
            .iter()
            .map(|n| constant_input(n) > n.dynp.h.abs())
            .collect();
        let mut strongest_in = vec![0.0f64; ir.nodes.len()];
        let mut tonic_in = vec![0.0f64; ir.nodes.len()];
        for (c, &e) in ir.couples.iter().zip(ends) {
            if let (End::Node(s), End::Node(t)) = e
                && c.weight > 0.0
                && s != t
                && (t as usize) < ir.nodes.len()
            {
                if tonic.get(s as usize).copied().unwrap_or(false) {
                    tonic_in[t as usize] += c.weight;
                } else {
                    let m = &mut strongest_in[t as usize];
                    *m = m.max(c.weight);
                }
            }
        }
        for (k, cp) in ir.couples.iter().enumerate() {
            let (End::Node(src), End::Node(t)) = ends[k] else {
                continue;
            };
            if !cp.silences || src == u32::MAX || cp.weight > 0.0 {
                continue;
            }
            let node = &ir.nodes[t as usize];
            let constant = constant_input(node);
            let strongest = strongest_in[t as usize];
            let tonic = tonic_in[t as usize];
            let bound = node.self_exc + constant + strongest + tonic - node.dynp.h.abs();
            if cp.weight.abs() <= bound {
                self.diags.push(
                    cp.weight_at
                        .error(Code::WeakInhibition, format!("{} cannot switch '{}' off", describe(cp), node.name), "too weak")
                        .hint(format!(
                            "sec. 2.2.2 needs |c| > c_exc + c_in + c_task + I − |h|: {} > {} + {} + {} + {} − {} = {} fails; make the weight below {}",
                            cp.weight.abs(), node.self_exc, strongest, tonic, constant, node.dynp.h.abs(), bound, -bound
                        )),
                );
            }
        }
    }

    /// Warn about nodes and fields that no input can ever bring above threshold.
    fn never_active(&mut self, ir: &Ir, ends: &[(End, End)], dims: &[u32]) {
        let mut node_max: Vec<f64> = ir.nodes.iter().map(|n| n.dynp.h).collect();
        let mut field_max: Vec<f64> = ir.fields.iter().map(|f| f.dynp.h).collect();
        let input_max = |inputs: &[InputIr]| -> f64 {
            inputs
                .iter()
                .map(|i| match &i.kind {
                    InputKind::Constant(c) => *c,
                    InputKind::Boost {
                        signal: SigIr::Lit(v),
                        weight,
                        sigmoid: None,
                    } => v * weight,
                    InputKind::Boost {
                        weight,
                        sigmoid: Some(_),
                        ..
                    } => weight.max(0.0),
                    InputKind::Boost { .. } => f64::INFINITY,
                    InputKind::Gauss { gain: Some(_), .. } => f64::INFINITY,
                    InputKind::Gauss { amplitude, .. } => amplitude.max(0.0),
                    InputKind::Near { weight, .. } => weight.max(0.0),
                })
                .sum()
        };
        for (n, m) in ir.nodes.iter().zip(node_max.iter_mut()) {
            *m += input_max(&n.inputs);
        }
        for (f, m) in ir.fields.iter().zip(field_max.iter_mut()) {
            *m += input_max(&f.inputs);
        }
        for (k, cp) in ir.couples.iter().enumerate() {
            if cp.weight <= 0.0 {
                continue;
            }
            let mass = |e: End| match e {
                End::Node(_) => 1.0,
                End::Field(f) => dims
                    .get(f as usize)
                    .and_then(|&d| ir.dims.get(d as usize))
                    .map_or(1.0, |d| d.samples),
            };
            let (a, b) = ends[k];
            match b {
                End::Node(t) if t != u32::MAX && a != End::Node(t) => {
                    node_max[t as usize] += cp.weight * mass(a);
                }
                End::Field(t) => {
                    field_max[t as usize] += cp.weight
                        * if matches!(a, End::Field(_)) {
                            1.0
                        } else {
                            mass(a)
                        }
                }
                _ => {}
            }
        }
        for (n, m) in ir.nodes.iter().zip(&node_max) {
            if *m <= 0.0 {
                self.diags.push(n.at.warning(Code::NeverActive, format!("node '{}' can never reach threshold: its largest possible input is {m}", n.name), "never turns on")
                    .hint(format!("h = {} and no input or coupling can lift it above 0; add an excitatory coupling or input", n.dynp.h)));
            }
        }
        for (f, m) in ir.fields.iter().zip(&field_max) {
            if *m <= 0.0 {
                self.diags.push(f.at.warning(Code::NeverActive, format!("field '{}' can never reach threshold: its largest possible input is {m}", f.name), "never forms a peak")
                    .hint(format!("h = {} and no input or coupling can lift it above 0", f.dynp.h)));
            }
        }
    }

    fn ports(&mut self, ir: &Ir) {
        let Some(w) = self.world.clone() else { return };
        for s in &ir.sensors {
            match w.sensors.iter().find(|p| p.name == s.name) {
                None => {
                    let names: Vec<&str> = w.sensors.iter().map(|p| p.name.as_str()).collect();
                    let mut d = s.at.error(
                        Code::MissingPort,
                        format!("world '{}' has no sensor '{}'", w.name, s.name),
                        "not provided by the world",
                    );
                    d = match did_you_mean(&s.name, names.iter().copied()) {
                        Some(n) => d.hint(format!("did you mean '{n}'?")),
                        None => d.hint(format!("its sensors are: {}", names.join(", "))),
                    };
                    self.diags.push(d);
                }
                Some(p) if p.unit != s.unit => {
                    self.diags.push(
                        s.at.error(
                            Code::PortUnit,
                            format!(
                                "sensor '{}' is declared in '{}' but world '{}' gives it in '{}'",
                                s.name, s.unit, w.name, p.unit
                            ),
                            "unit mismatch",
                        )
                        .hint(format!("write unit = \"{}\"", p.unit)),
                    );
                }
                Some(_) => {}
            }
        }
        for m in &ir.motors {
            match w.motors.iter().find(|p| p.name == m.name) {
                None => {
                    let names: Vec<&str> = w.motors.iter().map(|p| p.name.as_str()).collect();
                    let mut d = m.at.error(
                        Code::ExtraPort,
                        format!("world '{}' accepts no motor '{}'", w.name, m.name),
                        "the world has no such motor",
                    );
                    d = match did_you_mean(&m.name, names.iter().copied()) {
                        Some(n) => d.hint(format!("did you mean '{n}'?")),
                        None => d.hint(format!(
                            "its motors are: {}",
                            if names.is_empty() {
                                "(none)".to_string()
                            } else {
                                names.join(", ")
                            }
                        )),
                    };
                    self.diags.push(d);
                }
                Some(p) if p.unit != m.unit => {
                    self.diags.push(
                        m.at.error(
                            Code::PortUnit,
                            format!(
                                "motor '{}' is declared in '{}' but world '{}' takes '{}'",
                                m.name, m.unit, w.name, p.unit
                            ),
                            "unit mismatch",
                        )
                        .hint(format!("write unit = \"{}\"", p.unit)),
                    );
                }
                Some(_) => {}
            }
        }
    }

    /// Order the selects (the only non-dynamic elements) so that each reads only
    /// earlier ones; a cycle is an algebraic loop.
    fn select_order(&mut self, ir: &Ir) -> Vec<u32> {
        let mut g: DiGraph<u32, ()> = DiGraph::new();
        let idx: Vec<NodeIndex> = (0..ir.selects.len() as u32)
            .map(|i| g.add_node(i))
            .collect();
        for (i, s) in ir.selects.iter().enumerate() {
            let reads = s.cases.iter().flat_map(|(a, b)| [a, b]).chain([&s.default]);
            for r in reads {
                if let SigIr::Ref(r) = r
                    && let Some(Sym::Select(j)) = self.syms.get(&r.name).copied()
                {
                    g.add_edge(idx[j as usize], idx[i], ());
                }
            }
        }
        match petgraph::algo::toposort(&g, None) {
            Ok(order) => order.into_iter().map(|n| g[n]).collect(),
            Err(cycle) => {
                let s = &ir.selects[g[cycle.node_id()] as usize];
                self.diags.push(s.at.error(Code::AlgebraicLoop, format!("select '{}' depends on itself through other selects", s.name), "in a loop")
                    .hint("selects are computed, not integrated; a loop among them has no solution. Break it with a node or readout"));
                Vec::new()
            }
        }
    }
}

/// Sum of a node's constant inputs (from +0: an empty f64 `sum` is −0, which a hint
/// would show as "-0").
fn constant_input(node: &NodeIr) -> f64 {
    node.inputs
        .iter()
        .map(|i| {
            if let InputKind::Constant(c) = i.kind {
                c
            } else {
                0.0
            }
        })
        .fold(0.0, |a, b| a + b)
}

#[cfg(test)]
mod tests {
    use std::fmt::Write as _;
    use std::path::Path;

    #[test]
    fn suggestions_stop_after_a_budget() {
        let mut text = String::from("[architecture]\nname = \"t\"\ndt = 0.02\n");
        for i in 0..150 {
            let _ = write!(
                text,
                "[node.n{i}]\nself = 4.0\ninput = 6.0\n[[couple]]\nfrom = \"m{i}\"\nto = \"n{i}\"\nweight = 1.0\n"
            );
        }
        let (c, d) = crate::compile::check_source(Path::new("t.toml"), text, None);
        assert!(c.is_none());
        assert_eq!(d.items.len(), 150);
        assert!(
            d.items
                .iter()
                .all(|d| d.code == crate::diag::Code::UnknownElement)
        );
        let guessed = d
            .items
            .iter()
            .filter(|d| {
                d.hint
                    .as_deref()
                    .is_some_and(|h| h.starts_with("did you mean"))
            })
            .count();
        assert_eq!(guessed, super::MAX_SUGGESTIONS);
    }
}
