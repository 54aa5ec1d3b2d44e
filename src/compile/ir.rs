//! The flat element list produced by expansion: every module instance inlined,
//! constraint sugar turned into nodes and couplings, defaults applied, parameters
//! bound, numbers checked finite. Names are full (`instance.element`); references
//! are full names not yet looked up.
//!
//! Every signal an element reads is an entry of one arena, [`Ir::signals`],
//! addressed by [`SigId`]: the checker resolves each entry once, and lowering
//! reads the resolved table by index, never by name.

use std::ops::Range;
use std::sync::Arc;

use crate::diag::{Code, Diagnostic, FileId, Label};
use crate::plan::{TimingParams, TimingReads};

/// Where an element or value was written, and the `use` sites that brought it in.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Origin {
    /// File.
    pub file: FileId,
    /// Byte span.
    pub span: Range<usize>,
    /// Expansion frames, innermost first.
    pub trace: Arc<[Label]>,
}

impl Origin {
    /// Start a diagnostic pointing here.
    pub(crate) fn error(
        &self,
        code: Code,
        message: impl Into<String>,
        label: impl Into<String>,
    ) -> Diagnostic {
        Diagnostic::error(code, message)
            .at(self.file, self.span.clone(), label)
            .with_trace(&self.trace)
    }
    /// Start a warning pointing here.
    pub(crate) fn warning(
        &self,
        code: Code,
        message: impl Into<String>,
        label: impl Into<String>,
    ) -> Diagnostic {
        Diagnostic::warning(code, message)
            .at(self.file, self.span.clone(), label)
            .with_trace(&self.trace)
    }
}

/// A reference to a named thing, qualified by the scope it was written in.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Ref {
    /// Full name to look up.
    pub name: String,
    /// Scope prefix it was written in (`""` at top level).
    pub scope: String,
    /// Where.
    pub at: Origin,
    /// The module parameter binding the name came through (`"$dim"` in a module
    /// file: where `dim = "x"` was written), if any.
    pub via: Option<Arc<Via>>,
}

/// Where a name given to a module parameter was written: the diagnostics about
/// that name point there, where it can be fixed.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Via {
    /// The parameter (`dim`).
    pub param: String,
    /// The name as written at the binding (`aperture`).
    pub written: String,
    /// The scope the binding was written in (its names are the ones to suggest).
    pub scope: String,
    /// Where the bound value was written.
    pub at: Origin,
}

/// A signal of [`Ir::signals`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) struct SigId(u32);

impl SigId {
    /// Position in [`Ir::signals`].
    pub(crate) fn index(self) -> usize {
        self.0 as usize
    }
}

/// A dimension of [`Ir::dims`] (dimensions exist only in the compiler: the plan
/// copies each into the fields over it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) struct DimId(u32);

impl DimId {
    /// The id of `Ir::dims[i]`.
    pub(crate) fn new(i: usize) -> Self {
        Self(i as u32)
    }
    /// Position in [`Ir::dims`].
    pub(crate) fn index(self) -> usize {
        self.0 as usize
    }
}

/// A signal before lookup.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum SigIr {
    /// Constant.
    Lit(f64),
    /// Named.
    Ref(Ref),
}

/// Dynamics parameters with defaults applied.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct DynIr {
    /// τ, s.
    pub tau: f64,
    /// Resting level.
    pub h: f64,
    /// Sigmoid β.
    pub beta: f64,
    /// Sigmoid x0.
    pub x0: f64,
    /// Noise s.d.
    pub noise: f64,
}

/// A width given in samples or in the dimension's unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Width {
    /// In samples.
    Samples(f64),
    /// In the dimension's unit.
    Units(f64),
}

/// An input.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum InputKind {
    /// Constant.
    Constant(f64),
    /// Homogeneous boost.
    Boost {
        /// Signal.
        signal: SigId,
        /// Weight.
        weight: f64,
        /// Optional sigmoid (β, x0).
        sigmoid: Option<(f64, f64)>,
    },
    /// Gaussian (fields): per field axis a centre, or none (a ridge along it).
    Gauss {
        /// Centre per axis, in the field's axis order.
        centers: Vec<Option<SigId>>,
        /// Amplitude.
        amplitude: f64,
        /// Width per axis (meaningful where there is a centre).
        widths: Vec<Width>,
        /// Optional gain.
        gain: Option<SigId>,
    },
    /// Boost while two signals are close.
    Near {
        /// First signal.
        a: SigId,
        /// Second signal.
        b: SigId,
        /// Distance.
        within: f64,
        /// Weight.
        weight: f64,
    },
    /// Boost while a signal lies between two others.
    Window {
        /// The signal compared.
        signal: SigId,
        /// Lower bound (exclusive).
        above: SigId,
        /// Upper bound (exclusive).
        below: SigId,
        /// Weight.
        weight: f64,
    },
    /// An array sensor's pattern, `weight · gain ·` the pattern resampled onto
    /// the field's axes (a projection with the pattern as its source).
    Pattern {
        /// The array sensor.
        sensor: Ref,
        /// Gain.
        weight: f64,
        /// A signal multiplying the gain.
        gain: Option<SigId>,
        /// How the sensor axes the field lacks are reduced (default sum).
        contract: Option<crate::plan::Contract>,
    },
}

/// An input and where it was written.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct InputIr {
    /// The input.
    pub kind: InputKind,
    /// Where.
    pub at: Origin,
}

/// A node.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct NodeIr {
    /// Full name.
    pub name: String,
    /// Where its name was written.
    pub at: Origin,
    /// Dynamics.
    pub dynp: DynIr,
    /// Self-excitation.
    pub self_exc: f64,
    /// Inputs (constant input included).
    pub inputs: Vec<InputIr>,
    /// Initial activation.
    pub init: Option<f64>,
}

/// Kernel truncation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Truncate {
    /// At this many widths.
    Widths(f64),
    /// At this many samples each side.
    Samples(f64),
}

/// A lateral kernel.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct KernelIr {
    /// c_exc.
    pub c_exc: f64,
    /// c_inh.
    pub c_inh: f64,
    /// Width per field axis (separable kernel).
    pub widths: Vec<Width>,
    /// Truncation.
    pub truncate: Truncate,
    /// Normalise the local part.
    pub normalize: bool,
    /// Where.
    pub at: Origin,
}

/// A field.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct FieldIr {
    /// Full name.
    pub name: String,
    /// Where its name was written.
    pub at: Origin,
    /// Dimensions, one per axis (1 to `plan::MAX_AXES`).
    pub over: Vec<Ref>,
    /// The axes as written in `over` (the keys of per-axis tables).
    pub axis_names: Vec<String>,
    /// Dynamics.
    pub dynp: DynIr,
    /// Kernel.
    pub kernel: Option<KernelIr>,
    /// Circular boundary, per axis.
    pub circular: Vec<bool>,
    /// Inputs.
    pub inputs: Vec<InputIr>,
    /// Initial activation.
    pub init: Option<f64>,
}

/// A dimension.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct DimIr {
    /// Full name.
    pub name: String,
    /// Where.
    pub at: Origin,
    /// Range.
    pub min: f64,
    /// Range.
    pub max: f64,
    /// Where the range was written.
    pub range_at: Origin,
    /// Samples as written (checked to be a whole number ≥ 2 later).
    pub samples: f64,
    /// Where the sample count was written.
    pub samples_at: Origin,
    /// Unit.
    pub unit: String,
    /// Where the unit was written; `None` when it was not (then it is `"1"` for
    /// field→field couplings, and unchecked against signals).
    pub unit_at: Option<Origin>,
}

/// Declared role of a coupling.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Sign {
    /// ≥ 0.
    Excitatory,
    /// ≤ 0.
    Inhibitory,
}

/// Where a coupling came from: written as `[[couple]]`, or made by a constraint
/// (named by its full name).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Role {
    /// A `[[couple]]` the file writes.
    Coupling,
    /// A coupling of `[precondition.NAME]` (sec. 2.2.3).
    Precondition(String),
    /// A coupling of `[suppression.NAME]`.
    Suppression(String),
    /// A coupling of `[competition.NAME]`.
    Competition(String),
}

impl std::fmt::Display for Role {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Role::Coupling => f.write_str("coupling"),
            Role::Precondition(n) => write!(f, "precondition '{n}'"),
            Role::Suppression(n) => write!(f, "suppression '{n}'"),
            Role::Competition(n) => write!(f, "competition '{n}'"),
        }
    }
}

/// A coupling.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct CoupleIr {
    /// Source.
    pub from: Ref,
    /// Target.
    pub to: Ref,
    /// Weight.
    pub weight: f64,
    /// Where the weight was written.
    pub weight_at: Origin,
    /// Declared role.
    pub sign: Option<Sign>,
    /// Must switch the target off (sec. 2.2.2 inequality).
    pub silences: bool,
    /// What it is, for messages ("precondition 'up.prec'").
    pub role: Role,
    /// How a projection reduces the source axes its target lacks, and where
    /// it was written.
    pub contract: Option<(crate::plan::Contract, Origin)>,
}

/// A readout.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ReadoutIr {
    /// Full name.
    pub name: String,
    /// Where.
    pub at: Origin,
    /// Field read.
    pub field: Ref,
    /// The axis read, as written.
    pub axis: Option<(String, Origin)>,
    /// τ.
    pub tau: f64,
    /// Initial value.
    pub init: Option<f64>,
}

/// A timing system.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct TimingIr {
    /// Full name.
    pub name: String,
    /// Where.
    pub at: Origin,
    /// Parameters.
    pub params: TimingParams,
    /// Its inputs.
    pub reads: TimingReads<SigId>,
    /// Initial x.
    pub init: f64,
}

/// A select.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SelectIr {
    /// Full name.
    pub name: String,
    /// Where.
    pub at: Origin,
    /// `(gate, value)`.
    pub cases: Vec<(SigId, SigId)>,
    /// Default.
    pub default: SigId,
}

/// An array sensor's own samples and `(min, max)` along one axis, where given.
pub(crate) type AxisGrid = (Option<f64>, Option<(f64, f64)>);

/// A sensor port.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SensorIr {
    /// Port name.
    pub name: String,
    /// Where.
    pub at: Origin,
    /// Unit.
    pub unit: String,
    /// Where the unit was written (`None`: not written, not checked).
    pub unit_at: Option<Origin>,
    /// Hold steps.
    pub hold: f64,
    /// Initial value.
    pub init: f64,
    /// (array sensors) The dimensions of its axes; empty for a scalar port.
    pub over: Vec<Ref>,
    /// (array sensors) Per axis, the samples and range when not the
    /// dimension's.
    pub grid: Vec<AxisGrid>,
    /// Where `samples` or `range` is written (else the name).
    pub grid_at: Origin,
}

/// A motor port.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct MotorIr {
    /// Port name.
    pub name: String,
    /// Where.
    pub at: Origin,
    /// Source.
    pub from: SigId,
    /// Unit.
    pub unit: String,
    /// Where the unit was written (`None`: not written, not checked).
    pub unit_at: Option<Origin>,
}

/// The expanded architecture.
#[derive(Debug, Clone, Default)]
pub(crate) struct Ir {
    /// Name.
    pub name: String,
    /// dt, s.
    pub dt: f64,
    /// Where dt was written.
    pub dt_at: Option<Origin>,
    /// Dimensions.
    pub dims: Vec<DimIr>,
    /// Nodes.
    pub nodes: Vec<NodeIr>,
    /// Fields.
    pub fields: Vec<FieldIr>,
    /// Couplings.
    pub couples: Vec<CoupleIr>,
    /// Readouts.
    pub readouts: Vec<ReadoutIr>,
    /// Timing systems.
    pub timings: Vec<TimingIr>,
    /// Selects.
    pub selects: Vec<SelectIr>,
    /// Sensors.
    pub sensors: Vec<SensorIr>,
    /// Motors.
    pub motors: Vec<MotorIr>,
    /// Every signal read by the elements above.
    pub signals: Vec<SigIr>,
    /// Full names of elements (and instances) that could not be read or
    /// expanded, already reported: a reference to one of them, or to a name
    /// under one (`inst.x` when `inst` failed), is not reported again.
    pub dropped: std::collections::HashSet<String>,
    /// Full names of the module instances expanded (`mm`, `mm.up`).
    pub instances: std::collections::HashSet<String>,
    /// The instance each element was written in (`""` at top level), by full
    /// name: `grasp.prec` written beside an instance `grasp` is not in it.
    pub scopes: std::collections::HashMap<String, String>,
}

impl Ir {
    /// Whether `name` is, or lies under, an element that already failed.
    pub(crate) fn is_dropped(&self, name: &str) -> bool {
        !self.dropped.is_empty()
            && (self.dropped.contains(name)
                || name
                    .match_indices('.')
                    .any(|(i, _)| self.dropped.contains(&name[..i])))
    }
}

impl Ir {
    /// Add a signal to the arena.
    pub(crate) fn signal(&mut self, s: SigIr) -> SigId {
        self.signals.push(s);
        SigId(self.signals.len() as u32 - 1)
    }
}
