//! Resolve and validate: look every name up, check every rule of "Compiler
//! checks" (design.md), and keep what was resolved. The result, [`Checked`], is
//! the proof lowering requires: every signal, coupling end, dimension and field
//! reference resolved to a typed index, every number in range — lowering never
//! looks a name up again.
//!
//! - [`resolve`]: the symbol table, name lookup with did-you-mean, signals and
//!   coupling ends, the evaluation order of selects.
//! - [`numeric`]: dimensions and sizes, time constants and Euler stability,
//!   sigmoids, kernels, input widths, timing parameters, sensor policies.
//! - [`couplings`]: field→field dimensions, declared signs, the sec. 2.2.2
//!   inequality.
//! - [`analyses`]: elements that can never reach threshold.
//! - [`units`]: the units of signals against their readers'.
//! - [`ports`]: the architecture's ports against a world's.

// `!(x > 0.0)` is deliberate throughout: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod analyses;
mod couplings;
mod numeric;
mod ports;
mod resolve;
mod units;

use std::collections::HashMap;

use super::ir::*;
use crate::diag::{Code, Diagnostic};
use crate::plan::{
    ArrayPortDecl, ElementKind, FieldId, MotorId, NodeId, PortDecl, ReadoutId, SelectId, SensorId,
    Signal, TimingId, TimingVar,
};

/// Largest sample count of one dimension.
pub(super) const MAX_SAMPLES: f64 = 1_000_000.0;
/// Largest total number of field samples.
pub(super) const MAX_TOTAL_SAMPLES: usize = 20_000_000;

/// What a name refers to. Select ids are in file order here; lowering renumbers
/// them into evaluation order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Sym {
    /// A dimension.
    Dim(DimId),
    /// A node.
    Node(NodeId),
    /// A field.
    Field(FieldId),
    /// A readout.
    Readout(ReadoutId),
    /// A timing system itself.
    Timing(TimingId),
    /// A variable of a timing system.
    TimingVar(TimingId, TimingVar),
    /// A select.
    Select(SelectId),
    /// A sensor port.
    Sensor(SensorId),
    /// A motor port.
    Motor(MotorId),
}

impl Sym {
    /// The kind of element named.
    pub(crate) fn kind(self) -> ElementKind {
        match self {
            Sym::Dim(_) => ElementKind::Dimension,
            Sym::Node(_) => ElementKind::Node,
            Sym::Field(_) => ElementKind::Field,
            Sym::Readout(_) => ElementKind::Readout,
            Sym::Timing(_) | Sym::TimingVar(..) => ElementKind::Timing,
            Sym::Select(_) => ElementKind::Select,
            Sym::Sensor(_) => ElementKind::Sensor,
            Sym::Motor(_) => ElementKind::Motor,
        }
    }

    /// For messages: "a node", "a timing variable".
    fn what(self) -> &'static str {
        match self {
            Sym::TimingVar(..) => "a timing variable",
            other => other.kind().what(),
        }
    }
}

/// A resolved end of a coupling.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum End {
    /// A node.
    Node(NodeId),
    /// A field.
    Field(FieldId),
}

/// The validated architecture: the IR plus everything resolved.
#[derive(Debug)]
pub(crate) struct Checked {
    /// The expanded elements.
    pub(crate) ir: Ir,
    /// Each entry of [`Ir::signals`], resolved.
    pub(crate) signals: Vec<Signal>,
    /// The dimensions of each field's axes.
    pub(crate) field_dims: Vec<Vec<DimId>>,
    /// The ends of each coupling.
    pub(crate) couple_ends: Vec<(End, End)>,
    /// The field each readout reads.
    pub(crate) readout_fields: Vec<FieldId>,
    /// The axis of its field each readout reads.
    pub(crate) readout_axes: Vec<usize>,
    /// How each field→field coupling maps its ends' axes (`None` for the
    /// others).
    pub(crate) projections: Vec<Option<couplings::AxisMap>>,
    /// Selects (file-order ids) in evaluation order: each reads only earlier ones.
    pub(crate) select_order: Vec<SelectId>,
    /// Each array sensor's grid (by index in `Ir::sensors`; empty for scalars).
    pub(crate) sensor_grids: Vec<Vec<DimIr>>,
    /// Each pattern input: `(field, input index in its list, sensor index in
    /// Ir::sensors, per field axis the sensor axis read)`.
    pub(crate) patterns: Vec<(FieldId, usize, usize, Vec<Option<usize>>)>,
}

impl Checked {
    /// The resolved signal `s`.
    pub(crate) fn signal(&self, s: SigId) -> Signal {
        self.signals[s.index()]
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
    /// Array sensors it provides.
    pub arrays: &'a [ArrayPortDecl],
}

struct Checker<'w> {
    diags: Vec<Diagnostic>,
    /// Every declared name: what it is and where it was declared.
    syms: HashMap<String, (Sym, Origin)>,
    world: Option<WorldPorts<'w>>,
    /// Did-you-mean searches done for unknown elements.
    suggested: usize,
    /// Nodes and fields with dt/tau > 1: (dt/tau, where, name), reported
    /// together by [`Checker::euler_elements`].
    euler: Vec<(f64, Origin, String)>,
    /// Elements expansion already reported (see [`Ir::dropped`]).
    dropped: Ir,
    /// Module-parameter bindings (file, offset) already reported as naming
    /// nothing: one binding used twice in a module is one diagnostic.
    bound_reported: std::collections::HashSet<(crate::diag::FileId, usize)>,
    /// The sensors (index in `Ir::sensors`) that carry a pattern (`over`).
    array_sensors: std::collections::HashSet<usize>,
}

impl Checker<'_> {
    fn failed(&self) -> bool {
        self.diags.iter().any(Diagnostic::is_error)
    }
}

/// Resolve and validate `ir`. Returns the proof for lowering when there is no error;
/// diagnostics (warnings included) either way.
///
/// `complete` is false when expansion already found errors (or a module is
/// checked on its own): every element that was expanded is still checked, so
/// one mistake does not hide the others, but references to what failed are not
/// reported again and the analyses that need every input of an element
/// (never-active, a CoS that can fire without its intention) are skipped — a
/// dropped input would make them wrong.
pub(crate) fn check(
    ir: Ir,
    world: Option<WorldPorts<'_>>,
    complete: bool,
) -> (Option<Checked>, Vec<Diagnostic>) {
    let mut c = Checker {
        diags: Vec::new(),
        syms: HashMap::new(),
        world,
        suggested: 0,
        euler: Vec::new(),
        dropped: Ir {
            dropped: ir.dropped.clone(),
            ..Ir::default()
        },
        bound_reported: Default::default(),
        array_sensors: Default::default(),
    };
    c.declare_all(&ir);
    // Every signal, once.
    let signals: Vec<Option<Signal>> = ir.signals.iter().map(|s| c.signal(s)).collect();

    // Dimensions and sizes.
    for d in &ir.dims {
        c.dimension(d);
    }
    let field_dims: Vec<Option<Vec<DimId>>> = ir.fields.iter().map(|f| c.field_dim(f)).collect();
    c.total_samples(&ir, &field_dims);

    // Elements.
    let dt = ir.dt;
    for n in &ir.nodes {
        c.dynamics(&n.dynp, dt, &n.at, &n.name);
        c.bias(n.dynp.h, &n.inputs, &n.at, &n.name);
        for i in &n.inputs {
            c.input(i, &[], &ir);
        }
    }
    for (f, dim) in ir.fields.iter().zip(&field_dims) {
        c.dynamics(&f.dynp, dt, &f.at, &f.name);
        c.bias(f.dynp.h, &f.inputs, &f.at, &f.name);
        // An unusable dimension is reported once, by `dimension`; widths in its
        // unit are not checked against it.
        let axes: Vec<Option<&DimIr>> = match dim {
            Some(d) => d
                .iter()
                .map(|d| Some(&ir.dims[d.index()]).filter(|d| usable_dim(d)))
                .collect(),
            None => vec![None; f.over.len()],
        };
        if let Some(kernel) = &f.kernel {
            for (a, dim) in axes.iter().enumerate() {
                if let Some(dim) = dim {
                    c.kernel(kernel, a, dim, f.circular[a]);
                }
            }
        }
        for i in &f.inputs {
            c.input(i, &axes, &ir);
        }
    }
    c.euler_elements(dt, ir.dt_at.as_ref());

    // Array sensors and the patterns that enter fields.
    let sensor_grids: Vec<Option<Vec<DimIr>>> =
        ir.sensors.iter().map(|s| c.sensor_grid(&ir, s)).collect();
    let mut patterns = Vec::new();
    let mut patterns_ok = true;
    for (k, (f, dim)) in ir.fields.iter().zip(&field_dims).enumerate() {
        for (j, inp) in f.inputs.iter().enumerate() {
            let InputKind::Pattern { sensor, .. } = &inp.kind else {
                continue;
            };
            let Some(si) = c.pattern_sensor(&ir, sensor) else {
                patterns_ok = false;
                continue;
            };
            let (Some(grid), Some(dim)) = (&sensor_grids[si], dim) else {
                patterns_ok = false;
                continue;
            };
            let src: Vec<&DimIr> = grid.iter().collect();
            let dst: Vec<&DimIr> = dim.iter().map(|d| &ir.dims[d.index()]).collect();
            match c.map_axes(&src, &dst, &sensor.name, &f.name, &inp.at) {
                Some(axes) => patterns.push((FieldId::new(k), j, si, axes)),
                None => patterns_ok = false,
            }
        }
    }

    // Couplings.
    let mut couple_ends = Vec::with_capacity(ir.couples.len());
    let mut projections = Vec::with_capacity(ir.couples.len());
    for cp in &ir.couples {
        let ends = c.ends(cp);
        let map = match ends {
            Some((End::Field(a), End::Field(b))) => c.field_pair(&ir, &field_dims, a, b, cp),
            Some(_) => {
                c.contract_only_between_fields(cp);
                None
            }
            None => None,
        };
        c.sign(cp);
        couple_ends.push(ends);
        projections.push(map);
    }
    c.silencing(&ir, &couple_ends);
    // The bound on each element's input is only meaningful once every coupling
    // and dimension resolved: an unresolved one would make its target look dead.
    // Numeric errors elsewhere do not make the bound wrong, so its warnings are
    // shown beside them.
    let resolved = couple_ends.iter().all(Option::is_some)
        && field_dims.iter().all(|d| {
            d.as_ref()
                .is_some_and(|d| d.iter().all(|d| usable_dim(&ir.dims[d.index()])))
        });
    if complete && resolved {
        c.never_active(&ir, &couple_ends, &field_dims);
        c.cos_without_intention(&ir, &couple_ends, &field_dims, &signals);
    }

    let readout_fields: Vec<Option<FieldId>> = ir.readouts.iter().map(|r| c.readout(r)).collect();
    let readout_axes: Vec<Option<usize>> = ir
        .readouts
        .iter()
        .zip(&readout_fields)
        .map(|(r, f)| c.readout_axis(r, f.map(|f| &ir.fields[f.index()])))
        .collect();
    c.units(
        &ir,
        &units::Resolved {
            signals: &signals,
            field_dims: &field_dims,
            readout_fields: &readout_fields,
            readout_axes: &readout_axes,
        },
    );
    for t in &ir.timings {
        c.timing(t, dt);
    }
    for s in &ir.sensors {
        c.sensor(s);
    }
    c.ports(&ir, &sensor_grids);
    let select_order = c.select_order(&ir, &signals);

    if c.failed() {
        return (None, c.diags);
    }
    // No error, so every lookup above succeeded; were one left unresolved, that
    // is a bug of the checker, reported rather than lowered.
    let all = |what: &str| -> Diagnostic {
        Diagnostic::error(
            Code::Internal,
            format!("internal error: an unresolved {what} passed the checks"),
        )
        .hint("this is a bug in dfc; please report it with the file")
    };
    let resolved = (
        signals.into_iter().collect::<Option<Vec<_>>>(),
        field_dims.into_iter().collect::<Option<Vec<_>>>(),
        couple_ends.into_iter().collect::<Option<Vec<_>>>(),
        readout_fields.into_iter().collect::<Option<Vec<_>>>(),
        readout_axes.into_iter().collect::<Option<Vec<_>>>(),
    );
    if !patterns_ok {
        if complete {
            c.diags.push(all("pattern input"));
        }
        return (None, c.diags);
    }
    let sensor_grids = sensor_grids
        .into_iter()
        .map(Option::unwrap_or_default)
        .collect();
    let (
        Some(signals),
        Some(field_dims),
        Some(couple_ends),
        Some(readout_fields),
        Some(readout_axes),
    ) = resolved
    else {
        // After expansion errors a reference to what failed is left unresolved
        // on purpose (it was reported there).
        if complete {
            c.diags.push(all("reference"));
        }
        return (None, c.diags);
    };
    (
        Some(Checked {
            ir,
            signals,
            field_dims,
            couple_ends,
            readout_fields,
            readout_axes,
            projections,
            select_order,
            sensor_grids,
            patterns,
        }),
        c.diags,
    )
}

/// "coupling 'a' → 'b'", naming the constraint a sugar coupling came from.
fn describe(cp: &CoupleIr) -> String {
    let ends = format!("coupling '{}' → '{}'", cp.from.name, cp.to.name);
    match cp.role {
        Role::Coupling => ends,
        ref r => format!("{ends} of {r}"),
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

    use crate::diag::Code;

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
        assert!(d.items.iter().all(|d| d.code == Code::UnknownElement));
        let guessed = d
            .items
            .iter()
            .filter(|d| {
                d.hint
                    .as_deref()
                    .is_some_and(|h| h.starts_with("did you mean"))
            })
            .count();
        assert_eq!(guessed, super::resolve::MAX_SUGGESTIONS);
    }
}
