//! The symbol table and every lookup: names (with did-you-mean), signals,
//! coupling ends, the dimension of each field, the field of each readout, and the
//! evaluation order of selects.

use petgraph::graph::{DiGraph, NodeIndex};

use super::{Checker, End, Sym};
use crate::compile::ir::*;
use crate::diag::{Code, did_you_mean, show};
use crate::plan::{
    FieldId, MotorId, NodeId, ReadoutId, SelectId, SensorId, Signal, TimingId, TimingVar,
};

/// Unknown elements that get a did-you-mean search; later ones get none.
pub(super) const MAX_SUGGESTIONS: usize = 100;
/// At most this many names are listed in a hint.
const LISTED: usize = 12;

/// `"scope."`, or `""` at top level.
fn scope_prefix(scope: &str) -> String {
    if scope.is_empty() {
        String::new()
    } else {
        format!("{scope}.")
    }
}

/// The kind of name a reference needs: what its suggestions are drawn from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Want {
    /// A dimension (`over`).
    Dimension,
    /// A field (a readout's `field`).
    Field,
    /// A node or a field (a coupling end).
    End,
    /// A signal: a sensor, node, readout, select or timing variable.
    Signal,
}

impl Want {
    fn accepts(self, s: Sym) -> bool {
        match self {
            Want::Dimension => matches!(s, Sym::Dim(_)),
            Want::Field => matches!(s, Sym::Field(_)),
            Want::End => matches!(s, Sym::Node(_) | Sym::Field(_)),
            Want::Signal => matches!(
                s,
                Sym::Node(_)
                    | Sym::Readout(_)
                    | Sym::Select(_)
                    | Sym::Sensor(_)
                    | Sym::TimingVar(..)
            ),
        }
    }
    fn noun(self) -> &'static str {
        match self {
            Want::Dimension => "dimension",
            Want::Field => "field",
            Want::End => "node or field",
            Want::Signal => "signal",
        }
    }
    fn plural(self) -> &'static str {
        match self {
            Want::Dimension => "dimensions",
            Want::Field => "fields",
            Want::End => "nodes and fields",
            Want::Signal => "signals",
        }
    }
}

impl Checker<'_> {
    fn declare(&mut self, name: &str, sym: Sym, at: &Origin) {
        if let Some((prev_sym, prev)) = self.syms.get(name) {
            let prev_what = prev_sym.what();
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
        self.syms.insert(name.to_string(), (sym, at.clone()));
    }

    pub(super) fn declare_all(&mut self, ir: &Ir) {
        for (i, d) in ir.dims.iter().enumerate() {
            self.declare(&d.name, Sym::Dim(DimId::new(i)), &d.at);
        }
        for (i, n) in ir.nodes.iter().enumerate() {
            self.declare(&n.name, Sym::Node(NodeId::new(i)), &n.at);
        }
        for (i, f) in ir.fields.iter().enumerate() {
            self.declare(&f.name, Sym::Field(FieldId::new(i)), &f.at);
        }
        for (i, r) in ir.readouts.iter().enumerate() {
            self.declare(&r.name, Sym::Readout(ReadoutId::new(i)), &r.at);
        }
        for (i, t) in ir.timings.iter().enumerate() {
            let id = TimingId::new(i);
            self.declare(&t.name, Sym::Timing(id), &t.at);
            for v in TimingVar::ALL {
                let name = format!("{}.{}", t.name, v.name());
                self.declare(&name, Sym::TimingVar(id, v), &t.at);
            }
        }
        for (i, s) in ir.selects.iter().enumerate() {
            self.declare(&s.name, Sym::Select(SelectId::new(i)), &s.at);
        }
        for (i, s) in ir.sensors.iter().enumerate() {
            self.declare(&s.name, Sym::Sensor(SensorId::new(i)), &s.at);
            if !s.over.is_empty() {
                self.array_sensors.insert(i);
            }
        }
        for (i, m) in ir.motors.iter().enumerate() {
            // Motors are written to, never read: a motor may share its name with
            // the sensor that reads the same joint back.
            if let Some((Sym::Sensor(_), _)) = self.syms.get(&m.name) {
                continue;
            }
            self.declare(&m.name, Sym::Motor(MotorId::new(i)), &m.at);
        }
    }

    /// Look `r` up; when it names nothing, report it once, suggesting only names
    /// of the kind `want` (a dimension for `over`, a field for a readout).
    pub(super) fn lookup(&mut self, r: &Ref, want: Want) -> Option<Sym> {
        if let Some(&(s, _)) = self.syms.get(&r.name) {
            return Some(s);
        }
        if self.dropped.is_dropped(&r.name) {
            return None;
        }
        if let Some(via) = &r.via {
            self.unknown_bound(r, via, want);
            return None;
        }
        let prefix = scope_prefix(&r.scope);
        let written = r.name.strip_prefix(&prefix).unwrap_or(&r.name).to_string();
        let local: Vec<String> = self.names_of(&prefix, want);
        let mut d = r.at.error(
            Code::UnknownElement,
            format!("unknown element '{written}'"),
            "not defined",
        );
        // Each suggestion scans every name: past a budget (a file this broken is
        // not a few typos) stop suggesting, so that checking stays linear.
        self.suggested += 1;
        let guess = if self.suggested <= MAX_SUGGESTIONS {
            did_you_mean(&written, local.iter().map(String::as_str))
        } else {
            None
        };
        d = match guess {
            Some(s) => d.hint(format!("did you mean '{s}'?")),
            None if !r.scope.is_empty() => d.hint("inside a module only its own elements and its parameters are visible; pass outside names in as parameters"),
            None if !local.is_empty() && local.len() <= LISTED => {
                d.hint(format!("the {} here: {}", want.plural(), local.join(", ")))
            }
            None => d.hint("define it, or check the spelling"),
        };
        self.diags.push(d);
        None
    }

    /// The names of kind `want` under `prefix`, without it, sorted.
    fn names_of(&self, prefix: &str, want: Want) -> Vec<String> {
        let mut names: Vec<String> = self
            .syms
            .iter()
            .filter(|(_, (s, _))| want.accepts(*s))
            .filter_map(|(k, _)| k.strip_prefix(prefix))
            .map(str::to_string)
            .collect();
        names.sort();
        names
    }

    /// A name bound to a module parameter that names nothing: reported once per
    /// binding, at the binding (where it is fixed), with the module's use of it
    /// beside; suggestions are the names of the kind needed where it was written.
    fn unknown_bound(&mut self, r: &Ref, via: &Via, want: Want) {
        let key = (via.at.file, via.at.span.start);
        if !self.bound_reported.insert(key) {
            return;
        }
        let prefix = scope_prefix(&via.scope);
        let local = self.names_of(&prefix, want);
        let mut d = via
            .at
            .error(
                Code::UnknownElement,
                format!(
                    "the {} '{}' bound to `{}` does not exist",
                    want.noun(),
                    via.written,
                    via.param
                ),
                format!("no {} '{}' here", want.noun(), via.written),
            )
            .related(
                r.at.file,
                r.at.span.clone(),
                format!("`${}` is used here as a {}", via.param, want.noun()),
            );
        self.suggested += 1;
        let guess = if self.suggested <= MAX_SUGGESTIONS {
            did_you_mean(&via.written, local.iter().map(String::as_str))
        } else {
            None
        };
        let listed = if local.is_empty() {
            format!("there is no {} here", want.noun())
        } else if local.len() <= LISTED {
            format!("the {} here: {}", want.plural(), local.join(", "))
        } else {
            format!("{} {} here", local.len(), want.plural())
        };
        d = match guess {
            Some(s) => d.hint(format!("did you mean '{s}'? ({listed})")),
            None => d.hint(format!(
                "{listed}; declare '{}' or bind `{}` to one of them",
                via.written, via.param
            )),
        };
        self.diags.push(d);
    }

    /// Resolve one signal of the arena.
    pub(super) fn signal(&mut self, s: &SigIr) -> Option<Signal> {
        let r = match s {
            SigIr::Lit(v) => return Some(Signal::Const(*v)),
            SigIr::Ref(r) => r,
        };
        let sym = self.lookup(r, Want::Signal)?;
        let hint = match sym {
            Sym::Node(i) => return Some(Signal::NodeOutput(i)),
            Sym::Readout(i) => return Some(Signal::Readout(i)),
            Sym::Select(i) => return Some(Signal::Select(i)),
            Sym::Sensor(i) if !self.array_sensors.contains(&i.index()) => {
                return Some(Signal::Sensor(i));
            }
            Sym::Sensor(_) => format!(
                "'{}' carries a pattern: enter it into a field with inputs = [{{ pattern = \"{}\", weight = ... }}]",
                r.name, r.name
            ),
            Sym::TimingVar(i, v) => return Some(Signal::Timing(i, v)),
            Sym::Field(_) => {
                "read a field's peak position with [readout.NAME] field = \"...\"".to_string()
            }
            Sym::Timing(_) => format!(
                "name one of its variables, e.g. '{}.x' or '{}.x_init'",
                r.name, r.name
            ),
            Sym::Dim(_) | Sym::Motor(_) => {
                "a signal is a number, a sensor, a node, a readout, a select or a timing variable"
                    .to_string()
            }
        };
        self.diags.push(
            r.at.error(
                Code::NotASignal,
                format!(
                    "'{}' is {}, which cannot be read as a signal",
                    r.name,
                    sym.what()
                ),
                "not a signal",
            )
            .hint(hint),
        );
        None
    }

    fn end(&mut self, r: &Ref, which: &str) -> Option<End> {
        let sym = self.lookup(r, Want::End)?;
        let hint = match sym {
            Sym::Node(i) => return Some(End::Node(i)),
            Sym::Field(i) => return Some(End::Field(i)),
            Sym::Sensor(_) | Sym::Readout(_) | Sym::Select(_) | Sym::TimingVar(..) => {
                "signals enter nodes and fields as inputs: inputs = [{ boost = \"...\", weight = ... }]"
            }
            Sym::Dim(_) | Sym::Timing(_) | Sym::Motor(_) => "couplings connect nodes and fields",
        };
        self.diags.push(
            r.at.error(
                Code::BadCouplingEnd,
                format!(
                    "'{}' is {} and cannot be the '{which}' end of a coupling",
                    r.name,
                    sym.what()
                ),
                "not a node or field",
            )
            .hint(hint),
        );
        None
    }

    /// Both ends of a coupling (each end reported on its own).
    pub(super) fn ends(&mut self, cp: &CoupleIr) -> Option<(End, End)> {
        let from = self.end(&cp.from, "from");
        let to = self.end(&cp.to, "to");
        Some((from?, to?))
    }

    /// The dimension a field spans.
    /// The dimensions of a field's axes, when every one resolves to a different
    /// dimension.
    pub(super) fn field_dim(&mut self, f: &FieldIr) -> Option<Vec<DimId>> {
        let dims: Vec<Option<DimId>> = f.over.iter().map(|o| self.axis_dim(o)).collect();
        let dims: Vec<DimId> = dims.into_iter().collect::<Option<_>>()?;
        for (i, d) in dims.iter().enumerate() {
            if dims[..i].contains(d) {
                self.diags.push(
                    f.over[i]
                        .at
                        .error(
                            Code::BadAxis,
                            format!(
                                "field '{}' spans the dimension '{}' twice",
                                f.name, f.over[i].name
                            ),
                            "an axis repeated",
                        )
                        .hint("each axis of a field is a different dimension"),
                );
                return None;
            }
        }
        Some(dims)
    }

    fn axis_dim(&mut self, over: &Ref) -> Option<DimId> {
        match self.lookup(over, Want::Dimension)? {
            Sym::Dim(i) => Some(i),
            other => {
                if let Some(via) = &over.via
                    && !self.bound_reported.insert((via.at.file, via.at.span.start))
                {
                    return None;
                }
                let mut d = match &over.via {
                    // Bound at a use site: that is where to fix it.
                    Some(via) => via
                        .at
                        .error(
                            Code::WrongKind,
                            format!(
                                "'{}', bound to `{}`, is {}, not a dimension",
                                via.written,
                                via.param,
                                other.what()
                            ),
                            "needs a dimension",
                        )
                        .related(
                            over.at.file,
                            over.at.span.clone(),
                            format!("`${}` is used here as a dimension", via.param),
                        ),
                    None => over.at.error(
                        Code::WrongKind,
                        format!("'{}' is {}, not a dimension", over.name, other.what()),
                        "needs a dimension",
                    ),
                };
                let scope = over.via.as_ref().map_or(&over.scope, |v| &v.scope);
                let dims = self.names_of(&scope_prefix(scope), Want::Dimension);
                d = if dims.is_empty() || dims.len() > LISTED {
                    d.hint("declare the dimension with [dimension.NAME] range = [..] samples = N")
                } else {
                    d.hint(format!("the dimensions here: {}", dims.join(", ")))
                };
                self.diags.push(d);
                None
            }
        }
    }

    /// An array sensor's grid: per axis its dimension with the sensor's own
    /// `samples` and `range` where it gives them, each checked as a
    /// dimension is. `None` for a scalar sensor or when an axis is unusable.
    pub(super) fn sensor_grid(&mut self, ir: &Ir, s: &SensorIr) -> Option<Vec<DimIr>> {
        if s.over.is_empty() {
            return None;
        }
        let dims: Vec<Option<DimId>> = s.over.iter().map(|o| self.axis_dim(o)).collect();
        let dims: Vec<DimId> = dims.into_iter().collect::<Option<_>>()?;
        let mut grid = Vec::with_capacity(dims.len());
        let mut ok = true;
        for (d, (samples, range)) in dims.iter().zip(&s.grid) {
            let mut g = ir.dims[d.index()].clone();
            if samples.is_some() || range.is_some() {
                if let Some(n) = samples {
                    g.samples = *n;
                    g.samples_at = s.grid_at.clone();
                }
                if let Some((lo, hi)) = range {
                    (g.min, g.max) = (*lo, *hi);
                    g.range_at = s.grid_at.clone();
                }
                // The dimension itself is checked where it is declared.
                self.dimension(&g);
            }
            ok &= super::usable_dim(&g);
            grid.push(g);
        }
        ok.then_some(grid)
    }

    /// The array sensor a pattern input reads (its index in `ir.sensors`).
    pub(super) fn pattern_sensor(&mut self, ir: &Ir, r: &Ref) -> Option<usize> {
        let sym = self.lookup(r, Want::Signal)?;
        let hint = match sym {
            Sym::Sensor(i) if !ir.sensors[i.index()].over.is_empty() => return Some(i.index()),
            Sym::Sensor(_) => format!(
                "'{}' is a scalar sensor: enter it with {{ gauss = \"{}\", ... }} or {{ boost = \"{}\", ... }}, or give it over = [...] to make it carry a pattern",
                r.name, r.name, r.name
            ),
            _ => "a pattern input reads an array sensor: [sensor.\"NAME\"] over = [\"x\", ...]"
                .to_string(),
        };
        self.diags.push(
            r.at.error(
                Code::BadInput,
                format!(
                    "'{}' is {}, not an array sensor",
                    r.name,
                    if let Sym::Sensor(_) = sym {
                        "a scalar sensor"
                    } else {
                        sym.what()
                    }
                ),
                "not an array sensor",
            )
            .hint(hint),
        );
        None
    }

    /// The axis of its field a readout reads: the only one, or the one named.
    pub(super) fn readout_axis(&mut self, r: &ReadoutIr, f: Option<&FieldIr>) -> Option<usize> {
        let f = f?;
        match &r.axis {
            None if f.over.len() == 1 => Some(0),
            None => {
                self.diags.push(
                    r.at.error(
                        Code::BadAxis,
                        format!(
                            "readout '{}' reads field '{}', which spans {} axes: say which",
                            r.name,
                            f.name,
                            f.over.len()
                        ),
                        "which axis?",
                    )
                    .hint(format!(
                        "add axis = \"{}\" (eq. 3.10 along one axis)",
                        f.axis_names[0]
                    )),
                );
                None
            }
            Some((name, at)) => {
                let i = f
                    .axis_names
                    .iter()
                    .zip(&f.over)
                    .position(|(w, o)| w == name || &o.name == name);
                if i.is_none() {
                    self.diags.push(
                        at.error(
                            Code::BadAxis,
                            format!("field '{}' does not span '{name}'", f.name),
                            "not an axis of the field",
                        )
                        .hint(format!("its axes: {}", f.axis_names.join(", "))),
                    );
                }
                i
            }
        }
    }

    pub(super) fn readout(&mut self, r: &ReadoutIr) -> Option<FieldId> {
        if !(r.tau.is_finite() && r.tau > 0.0) {
            self.diags.push(r.at.error(
                Code::BadTau,
                format!("readout tau must be positive, not {}", show(r.tau)),
                "this readout",
            ));
        }
        match self.lookup(&r.field, Want::Field)? {
            Sym::Field(i) => Some(i),
            other => {
                self.diags.push(r.field.at.error(
                    Code::WrongKind,
                    format!(
                        "'{}' is {}; a readout reads a field",
                        r.field.name,
                        other.what()
                    ),
                    "needs a field",
                ));
                None
            }
        }
    }

    /// Order the selects (the only non-dynamic elements) so that each reads only
    /// earlier ones; a cycle is an algebraic loop.
    pub(super) fn select_order(&mut self, ir: &Ir, signals: &[Option<Signal>]) -> Vec<SelectId> {
        let mut g: DiGraph<SelectId, ()> = DiGraph::new();
        let idx: Vec<NodeIndex> = (0..ir.selects.len())
            .map(|i| g.add_node(SelectId::new(i)))
            .collect();
        for (i, s) in ir.selects.iter().enumerate() {
            let reads = s.cases.iter().flat_map(|&(a, b)| [a, b]).chain([s.default]);
            for r in reads {
                if let Some(Signal::Select(j)) = signals[r.index()] {
                    g.add_edge(idx[j.index()], idx[i], ());
                }
            }
        }
        match petgraph::algo::toposort(&g, None) {
            Ok(order) => order.into_iter().map(|n| g[n]).collect(),
            Err(cycle) => {
                let s = &ir.selects[g[cycle.node_id()].index()];
                self.diags.push(s.at.error(Code::AlgebraicLoop, format!("select '{}' depends on itself through other selects", s.name), "in a loop")
                    .hint("selects are computed, not integrated; a loop among them has no solution. Break it with a node or readout"));
                Vec::new()
            }
        }
    }
}
