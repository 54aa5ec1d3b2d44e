//! The architecture language: the TOML data model, read with source spans.
//!
//! An architecture file (or a module file) is a TOML document of sections. Each
//! element is read on its own, so one bad element does not hide the problems of the
//! others; the top level is walked as a spanned tree (`toml::de::DeTable`) and each
//! element's table is deserialised into the structs below with
//! `deny_unknown_fields`. The JSON Schema of the format (`dfc schema`) is generated
//! from the same structs, so the two cannot drift.
//!
//! Values a module leaves open are written `"$param"` wherever a number or a name is
//! expected; [`Num`] and [`Sig`] carry them until expansion binds them.

pub(crate) mod read;

pub use read::{Item, ParsedFile, SECTIONS, parse_file};

use std::collections::BTreeMap;

use schemars::JsonSchema;
use serde::Deserialize;
use toml::Spanned;

/// A number, or `"$param"` in a module file.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(untagged)]
pub enum Num {
    /// A literal.
    Lit(f64),
    /// A module parameter, `"$name"`.
    Param(String),
}

/// A signal: a number, or the name of a sensor, node, readout, select or timing
/// variable (`"timing.x"`), or `"$param"`.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(untagged)]
pub enum Sig {
    /// A constant.
    Lit(f64),
    /// A name or `"$param"`.
    Name(String),
}

/// One value for every axis of a field, or one per axis by the axis's name
/// (`sigma = 3.0` or `sigma = { x = 3.0, hue = 2.0 }`).
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(untagged)]
pub enum PerAxis<T> {
    /// The same for every axis.
    All(T),
    /// By axis name (a dimension named in the field's `over`).
    Each(BTreeMap<String, T>),
}

/// The dimensions a field spans: one name, or a list of one to three.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(untagged)]
pub enum Over {
    /// One dimension.
    One(String),
    /// Several, in order (the last varies fastest in the field's layout).
    Many(Vec<String>),
}

/// `[architecture]`: the entry file's header.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ArchitectureSpec {
    /// Architecture name.
    #[schemars(with = "String")]
    pub name: Spanned<String>,
    /// Integration step, s.
    #[schemars(with = "f64")]
    pub dt: Spanned<f64>,
    /// What it is.
    #[serde(default)]
    pub doc: Option<String>,
}

/// `[module]`: marks a module file and declares its parameters.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ModuleSpec {
    /// Module name.
    #[schemars(with = "String")]
    pub name: Spanned<String>,
    /// What it is.
    #[serde(default)]
    pub doc: Option<String>,
    /// Parameters the `use` site binds, by name.
    #[serde(default)]
    #[schemars(with = "BTreeMap<String, ParamSpec>")]
    pub params: BTreeMap<String, Spanned<ParamSpec>>,
}

/// What kind of value a module parameter takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum ParamKind {
    /// A number.
    Number,
    /// A signal: a number or the name of something readable.
    Signal,
    /// The name of a node or field (coupling end).
    Element,
    /// The name of a dimension.
    Dimension,
}

impl ParamKind {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            ParamKind::Number => "number",
            ParamKind::Signal => "signal",
            ParamKind::Element => "element",
            ParamKind::Dimension => "dimension",
        }
    }
}

/// One declared module parameter.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ParamSpec {
    /// Kind of value.
    #[schemars(with = "ParamKind")]
    pub kind: Spanned<ParamKind>,
    /// Value when the use site does not bind it.
    #[serde(default)]
    #[schemars(with = "Option<Sig>")]
    pub default: Option<Spanned<Sig>>,
    /// What it is for.
    #[serde(default)]
    pub doc: Option<String>,
}

/// `[defaults]`: values for every element of this file (and the modules it uses)
/// that does not set its own. Built-in defaults are Table A.3's.
#[derive(Debug, Clone, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DefaultsSpec {
    /// Relaxation time τ, s.
    #[schemars(with = "Option<Num>")]
    pub tau: Option<Spanned<Num>>,
    /// Resting level h.
    #[schemars(with = "Option<Num>")]
    pub h: Option<Spanned<Num>>,
    /// Sigmoid steepness β.
    #[schemars(with = "Option<Num>")]
    pub beta: Option<Spanned<Num>>,
    /// Sigmoid inflection point x0.
    #[schemars(with = "Option<Num>")]
    pub x0: Option<Spanned<Num>>,
    /// Noise standard deviation.
    #[schemars(with = "Option<Num>")]
    pub noise: Option<Spanned<Num>>,
    /// Node self-excitation c_exc.
    #[serde(rename = "self")]
    #[schemars(rename = "self", with = "Option<Num>")]
    pub self_exc: Option<Spanned<Num>>,
    /// Steps a sensor may go without a reading before the run stops.
    #[schemars(with = "Option<Num>")]
    pub sensor_hold: Option<Spanned<Num>>,
}

/// `[dimension.NAME]`: a sampled metric dimension.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DimensionSpec {
    /// `[min, max]` in `unit`.
    #[schemars(with = "[Num; 2]")]
    pub range: Spanned<Vec<Spanned<Num>>>,
    /// Number of samples (≥ 2).
    #[schemars(with = "Num")]
    pub samples: Spanned<Num>,
    /// Unit of the metric values (default `"1"`).
    #[serde(default)]
    #[schemars(with = "Option<String>")]
    pub unit: Option<Spanned<String>>,
    /// What it spans.
    #[serde(default)]
    pub doc: Option<String>,
}

/// An input to a node or field. Exactly one of `constant`, `gauss`, `boost`, `near`,
/// `window`, `pattern`.
#[derive(Debug, Clone, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct InputSpec {
    /// A constant input.
    #[schemars(with = "Option<Num>")]
    pub constant: Option<Spanned<Num>>,
    /// (fields) A Gaussian centred at this signal's value (eqs. 3.7, 3.9); over
    /// several axes one centre per axis by name (`{ x = "obj.x", hue = 0.1 }`),
    /// an axis left out making the input a ridge along it.
    #[schemars(with = "Option<PerAxis<Sig>>")]
    pub gauss: Option<Spanned<PerAxis<Sig>>>,
    /// A homogeneous boost from this signal.
    #[schemars(with = "Option<Sig>")]
    pub boost: Option<Spanned<Sig>>,
    /// A boost while this signal is within `within` of `to` (offset suppression).
    #[schemars(with = "Option<Sig>")]
    pub near: Option<Spanned<Sig>>,
    /// The second signal of `near`.
    #[schemars(with = "Option<Sig>")]
    pub to: Option<Spanned<Sig>>,
    /// Distance under which `near` is on, in the signals' unit.
    #[schemars(with = "Option<Num>")]
    pub within: Option<Spanned<Num>>,
    /// A boost of `weight` while this signal lies strictly between `above` and
    /// `below` (sec. 4.2.3's `0 < b_tim < t_thr`), 0 otherwise and when NaN.
    #[schemars(with = "Option<Sig>")]
    pub window: Option<Spanned<Sig>>,
    /// Lower bound of `window` (a signal or a number).
    #[schemars(with = "Option<Sig>")]
    pub above: Option<Spanned<Sig>>,
    /// Upper bound of `window` (a signal or a number).
    #[schemars(with = "Option<Sig>")]
    pub below: Option<Spanned<Sig>>,
    /// Gaussian amplitude.
    #[schemars(with = "Option<Num>")]
    pub amplitude: Option<Spanned<Num>>,
    /// Gaussian width in samples (give `sigma` or `width`), per axis by name
    /// over several axes.
    #[schemars(with = "Option<PerAxis<Num>>")]
    pub sigma: Option<Spanned<PerAxis<Num>>>,
    /// Gaussian width in the dimension's unit, per axis by name over several.
    #[schemars(with = "Option<PerAxis<Num>>")]
    pub width: Option<Spanned<PerAxis<Num>>>,
    /// Gaussian amplitude multiplied by this signal.
    #[schemars(with = "Option<Sig>")]
    pub gain: Option<Spanned<Sig>>,
    /// Boost weight; for `pattern`, the gain the pattern is multiplied by
    /// (default 1).
    #[schemars(with = "Option<Num>")]
    pub weight: Option<Spanned<Num>>,
    /// (fields) An array sensor's pattern (`[sensor."NAME"] over = [...]`),
    /// resampled onto the field's axes as a projection is: the sensor's axes the
    /// field lacks are contracted, the field's axes the sensor lacks get a ridge.
    #[schemars(with = "Option<String>")]
    pub pattern: Option<Spanned<String>>,
    /// (pattern) How the sensor's axes the field lacks are reduced: `sum`
    /// (default) or `max`.
    #[schemars(with = "Option<ContractSpec>")]
    pub contract: Option<Spanned<ContractSpec>>,
    /// Pass the boost signal through a sigmoid first.
    #[serde(default)]
    pub sigmoid: Option<SigmoidSpec>,
}

/// Sigmoid parameters (eq. 2.7).
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SigmoidSpec {
    /// Steepness β.
    #[schemars(with = "Num")]
    pub beta: Spanned<Num>,
    /// Inflection point x0 (default 0).
    #[serde(default)]
    #[schemars(with = "Option<Num>")]
    pub x0: Option<Spanned<Num>>,
}

/// `[node.NAME]`: a dynamical node (eq. 2.9).
#[derive(Debug, Clone, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct NodeSpec {
    /// Relaxation time τ, s.
    #[schemars(with = "Option<Num>")]
    pub tau: Option<Spanned<Num>>,
    /// Resting level h.
    #[schemars(with = "Option<Num>")]
    pub h: Option<Spanned<Num>>,
    /// Sigmoid steepness β.
    #[schemars(with = "Option<Num>")]
    pub beta: Option<Spanned<Num>>,
    /// Sigmoid inflection point x0.
    #[schemars(with = "Option<Num>")]
    pub x0: Option<Spanned<Num>>,
    /// Noise standard deviation.
    #[schemars(with = "Option<Num>")]
    pub noise: Option<Spanned<Num>>,
    /// Self-excitation c_exc.
    #[serde(rename = "self")]
    #[schemars(rename = "self", with = "Option<Num>")]
    pub self_exc: Option<Spanned<Num>>,
    /// Constant external input I (eq. 2.11).
    #[schemars(with = "Option<Num>")]
    pub input: Option<Spanned<Num>>,
    /// Further inputs.
    #[serde(default)]
    #[schemars(with = "Vec<InputSpec>")]
    pub inputs: Vec<Spanned<InputSpec>>,
    /// Initial activation (default: the resting level).
    #[schemars(with = "Option<Num>")]
    pub init: Option<Spanned<Num>>,
    /// What it is.
    #[serde(default)]
    pub doc: Option<String>,
}

/// End handling of a field's convolution and circular inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum BoundarySpec {
    /// Zero outside the field (default).
    Zero,
    /// The field wraps round.
    Circular,
}

/// A lateral interaction kernel `c_exc exp(−d²/2σ²) − c_inh` (eq. 2.8).
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct KernelSpec {
    /// Local excitation c_exc.
    #[schemars(with = "Num")]
    pub c_exc: Spanned<Num>,
    /// Global inhibition c_inh (default 0).
    #[schemars(with = "Option<Num>")]
    pub c_inh: Option<Spanned<Num>>,
    /// Width in samples (give `sigma` or `width`), per axis by name over
    /// several axes (the kernel is separable: `Π_a exp(−d_a²/2σ_a²)`).
    #[schemars(with = "Option<PerAxis<Num>>")]
    pub sigma: Option<Spanned<PerAxis<Num>>>,
    /// Width in the dimension's unit, per axis by name over several.
    #[schemars(with = "Option<PerAxis<Num>>")]
    pub width: Option<Spanned<PerAxis<Num>>>,
    /// Truncate at this many widths (default 5).
    #[schemars(with = "Option<Num>")]
    pub truncate: Option<Spanned<Num>>,
    /// Truncate at this many samples each side (instead of `truncate`).
    #[schemars(with = "Option<Num>")]
    pub half_width: Option<Spanned<Num>>,
    /// Scale the local part to sum to 1 before multiplying by c_exc (default
    /// true, as in the cosivina and cedar frameworks the thesis's values come from:
    /// unnormalised, `c_exc = 5, σ = 5` would excite a peak by Σ taps ≈ 63).
    #[serde(default = "yes")]
    pub normalize: bool,
}

fn yes() -> bool {
    true
}

/// `[field.NAME]`: a dynamic neural field (eq. 2.6).
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FieldSpec {
    /// Dimension it spans, or a list of one to three (`["x", "hue"]`).
    #[schemars(with = "Over")]
    pub over: Spanned<Over>,
    /// Relaxation time τ, s.
    #[schemars(with = "Option<Num>")]
    pub tau: Option<Spanned<Num>>,
    /// Resting level h.
    #[schemars(with = "Option<Num>")]
    pub h: Option<Spanned<Num>>,
    /// Sigmoid steepness β.
    #[schemars(with = "Option<Num>")]
    pub beta: Option<Spanned<Num>>,
    /// Sigmoid inflection point x0.
    #[schemars(with = "Option<Num>")]
    pub x0: Option<Spanned<Num>>,
    /// Noise standard deviation.
    #[schemars(with = "Option<Num>")]
    pub noise: Option<Spanned<Num>>,
    /// Lateral interaction.
    #[serde(default)]
    #[schemars(with = "Option<KernelSpec>")]
    pub kernel: Option<Spanned<KernelSpec>>,
    /// End handling (default `zero`), per axis by name over several axes.
    #[serde(default)]
    #[schemars(with = "Option<PerAxis<BoundarySpec>>")]
    pub boundary: Option<Spanned<PerAxis<BoundarySpec>>>,
    /// Inputs.
    #[serde(default)]
    #[schemars(with = "Vec<InputSpec>")]
    pub inputs: Vec<Spanned<InputSpec>>,
    /// Initial activation (default: the resting level).
    #[schemars(with = "Option<Num>")]
    pub init: Option<Spanned<Num>>,
    /// What it represents.
    #[serde(default)]
    pub doc: Option<String>,
}

/// `[[couple]]`: `to += weight · output(from)`; the kind follows from the ends.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CoupleSpec {
    /// Source node or field.
    #[schemars(with = "String")]
    pub from: Spanned<String>,
    /// Target node or field.
    #[schemars(with = "String")]
    pub to: Spanned<String>,
    /// Weight.
    #[schemars(with = "Num")]
    pub weight: Spanned<Num>,
    /// Declared role, checked against the weight's sign.
    #[serde(default)]
    #[schemars(with = "Option<SignSpec>")]
    pub sign: Option<Spanned<SignSpec>>,
    /// The coupling must be able to switch `to` off against its strongest
    /// excitatory input (the inequality of sec. 2.2.2).
    #[serde(default)]
    pub silences: bool,
    /// (field→field of different axes) How the source axes the target lacks
    /// are reduced: `sum` (default) or `max`.
    #[serde(default)]
    #[schemars(with = "Option<ContractSpec>")]
    pub contract: Option<Spanned<ContractSpec>>,
    /// Why it is there.
    #[serde(default)]
    pub doc: Option<String>,
}

/// How a projection reduces the axes its target lacks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum ContractSpec {
    /// Sum over them.
    Sum,
    /// Maximum over them.
    Max,
}

/// The role of a coupling.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum SignSpec {
    /// Weight ≥ 0.
    Excitatory,
    /// Weight ≤ 0.
    Inhibitory,
}

/// `[readout.NAME]`: a field's peak position as an attractor (eq. 3.10).
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ReadoutSpec {
    /// Field read.
    #[schemars(with = "String")]
    pub field: Spanned<String>,
    /// The axis whose peak position is read (a dimension of the field; needed
    /// when it has several).
    #[serde(default)]
    #[schemars(with = "Option<String>")]
    pub axis: Option<Spanned<String>>,
    /// Time scale, s (default 1).
    #[schemars(with = "Option<Num>")]
    pub tau: Option<Spanned<Num>>,
    /// Initial value (default: the dimension's centre).
    #[schemars(with = "Option<Num>")]
    pub init: Option<Spanned<Num>>,
    /// What it reads.
    #[serde(default)]
    pub doc: Option<String>,
}

/// Movement-time rule of a timing system.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum RuleSpec {
    /// Fixed half-cycle time.
    Fixed,
    /// Frequency update, eq. 3.3.
    Frequency,
    /// Coupling to the analytic solution, eqs. 3.4–3.6.
    Coupling,
    /// Eq. 4.21 kept to its aim: the movement passes `rule_target` as
    /// `time_to_impact` runs out, at the speed of its sinusoid.
    Passing,
}

impl RuleSpec {
    /// The rules' names as written in a file.
    pub const NAMES: [&'static str; 4] = ["fixed", "frequency", "coupling", "passing"];

    /// The rule a word names, or serde's own error ("unknown variant …, expected
    /// one of …").
    pub fn parse(word: &str) -> Result<RuleSpec, String> {
        use serde::de::IntoDeserializer;
        let d: serde::de::value::StrDeserializer<'_, serde::de::value::Error> =
            word.into_deserializer();
        RuleSpec::deserialize(d).map_err(|e| e.to_string())
    }
}

/// A timing rule, or `"$param"` in a module file.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(untagged)]
pub enum Rule {
    /// One of the rules.
    Lit(RuleSpec),
    /// A module parameter, `"$name"` (or a word that names no rule, reported by
    /// the expander with the rules that exist).
    Param(String),
}

/// `[timing.NAME]`: the timing dynamics of sec. 3.1–3.2.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TimingSpec {
    /// Time scale τ, s (Table A.2: 1).
    #[schemars(with = "Option<Num>")]
    pub tau: Option<Spanned<Num>>,
    /// Fixation strength a (Table A.2: 3).
    #[schemars(with = "Option<Num>")]
    pub a: Option<Spanned<Num>>,
    /// Rate of the initial-state update, eq. 3.8, /s (default: a).
    #[schemars(with = "Option<Num>")]
    pub update_rate: Option<Spanned<Num>>,
    /// Noise standard deviation (Table A.2: 0).
    #[schemars(with = "Option<Num>")]
    pub noise: Option<Spanned<Num>>,
    /// Movement-time rule (default `frequency`).
    #[schemars(with = "Option<Rule>")]
    pub rule: Option<Spanned<Rule>>,
    /// Coupling strength c_w of eq. 3.6.
    #[schemars(with = "Option<Num>")]
    pub coupling: Option<Spanned<Num>>,
    /// Distance to the target under which the oscillation stops (with `arrival_guard`).
    #[schemars(with = "Option<Num>")]
    pub arrive: Option<Spanned<Num>>,
    /// Whether the timing system stops the oscillation at the target itself
    /// (default true); false leaves ending a movement to the 'move' CoS.
    #[schemars(with = "Option<bool>")]
    pub arrival_guard: Option<Spanned<bool>>,
    /// Lower bound on the half-cycle time, s.
    #[schemars(with = "Option<Num>")]
    pub min_half_cycle: Option<Spanned<Num>>,
    /// Euler sub-steps per plan step.
    #[schemars(with = "Option<Num>")]
    pub substeps: Option<Spanned<Num>>,
    /// Length unit in which eq. 3.2's `λ = r²` is evaluated (default 1).
    #[schemars(with = "Option<Num>")]
    pub length_scale: Option<Spanned<Num>>,
    /// Postural gate c_post (usually the 'fix' intention node).
    #[schemars(with = "Sig")]
    pub c_post: Spanned<Sig>,
    /// Oscillatory gate c_hopf (usually the 'move' intention node).
    #[schemars(with = "Sig")]
    pub c_hopf: Spanned<Sig>,
    /// Update gate c_up of eq. 3.8 (usually the 'update' intention node).
    #[schemars(with = "Option<Sig>")]
    pub c_up: Option<Spanned<Sig>>,
    /// Movement target x_target.
    #[schemars(with = "Sig")]
    pub target: Spanned<Sig>,
    /// Current effector state x_cur (eq. 3.8).
    #[schemars(with = "Sig")]
    pub current: Spanned<Sig>,
    /// Postural fixed point x_post.
    #[schemars(with = "Sig")]
    pub post: Spanned<Sig>,
    /// Half-cycle time when no rule is in force, s.
    #[schemars(with = "Sig")]
    pub half_cycle: Spanned<Sig>,
    /// Time-to-impact b_tim for eq. 3.3, s.
    #[schemars(with = "Option<Sig>")]
    pub time_to_impact: Option<Spanned<Sig>>,
    /// How much the rule is in force, in [0, 1] (default 1).
    #[schemars(with = "Option<Sig>")]
    pub rule_gate: Option<Spanned<Sig>>,
    /// What the rule's distance d(t) is measured to (default: `target`; eq. 4.21:
    /// the desired orientation φ_des the swing passes at the hit).
    #[schemars(with = "Option<Sig>")]
    pub rule_target: Option<Spanned<Sig>>,
    /// Initial x and x_init.
    #[schemars(with = "Option<Num>")]
    pub init: Option<Spanned<Num>>,
    /// What it moves.
    #[serde(default)]
    pub doc: Option<String>,
}

/// One case of a select.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CaseSpec {
    /// Gate in [0, 1] (a node's output, usually).
    #[schemars(with = "Sig")]
    pub when: Spanned<Sig>,
    /// Value while the gate is on.
    #[schemars(with = "Sig")]
    pub value: Spanned<Sig>,
}

/// `[select.NAME]`: a gated choice among signals.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SelectSpec {
    /// Cases.
    pub cases: Vec<CaseSpec>,
    /// Value when no gate is on.
    #[schemars(with = "Sig")]
    pub default: Spanned<Sig>,
    /// What it chooses.
    #[serde(default)]
    pub doc: Option<String>,
}

/// `[sensor."NAME"]`: a port the world provides: one value, or with `over` a
/// pattern over one or two of the architecture's dimensions (an array sensor).
#[derive(Debug, Clone, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// (array sensors) The dimensions the pattern spans, one or two
    /// (`["x", "hue"]`, row-major: the last varies fastest).
    #[serde(default)]
    #[schemars(with = "Option<Over>")]
    pub over: Option<Spanned<Over>>,
    /// (array sensors) Samples per axis when the sensor's grid is not its
    /// dimension's (default: the dimension's `samples`).
    #[serde(default)]
    #[schemars(with = "Option<PerAxis<Num>>")]
    pub samples: Option<Spanned<PerAxis<Num>>>,
    /// (array sensors) `[min, max]` per axis when the sensor's grid is not its
    /// dimension's (default: the dimension's `range`).
    #[serde(default)]
    #[schemars(with = "Option<PerAxis<[Num; 2]>>")]
    pub range: Option<Spanned<PerAxis<Vec<Num>>>>,
    /// Unit (default `"1"`).
    #[schemars(with = "Option<String>")]
    pub unit: Option<Spanned<String>>,
    /// (scalar sensors) Steps to hold the last value when readings stop
    /// (default: `[defaults] sensor_hold`, else 5).
    #[schemars(with = "Option<Num>")]
    pub hold: Option<Spanned<Num>>,
    /// (scalar sensors) Value before the first reading (default 0).
    #[schemars(with = "Option<Num>")]
    pub init: Option<Spanned<Num>>,
    /// What it measures.
    #[serde(default)]
    pub doc: Option<String>,
}

/// `[motor."NAME"]`: a port the world accepts.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MotorSpec {
    /// The signal sent.
    #[schemars(with = "Sig")]
    pub from: Spanned<Sig>,
    /// Unit (default `"1"`).
    #[schemars(with = "Option<String>")]
    pub unit: Option<Spanned<String>>,
    /// What it drives.
    #[serde(default)]
    pub doc: Option<String>,
}

/// `[use.INSTANCE]`: an instance of a module file.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct UseSpec {
    /// Path of the module file, relative to this file.
    #[schemars(with = "String")]
    pub module: Spanned<String>,
    /// Parameter values.
    #[serde(default)]
    #[schemars(with = "BTreeMap<String, Sig>")]
    pub bind: BTreeMap<String, Spanned<Sig>>,
    /// Inputs added from outside to the instance's nodes and fields, by their
    /// name inside the module (`inputs = { cos = [{ boost = "hand.touch",
    /// weight = 3.0 }] }`); the signals are named as in this file.
    #[serde(default)]
    #[schemars(with = "BTreeMap<String, Vec<InputSpec>>")]
    pub inputs: BTreeMap<String, Spanned<Vec<Spanned<InputSpec>>>>,
    /// Why it is used.
    #[serde(default)]
    pub doc: Option<String>,
}

/// `[precondition.NAME]` (Fig. 2.7): a node, on while `activated_by` is on, that
/// inhibits `inhibits` until `released_by` switches it off.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PreconditionSpec {
    /// What switches the constraint on (task node or higher-level intention);
    /// optional when the activation comes from outside a module.
    #[serde(default)]
    #[schemars(with = "Option<String>")]
    pub activated_by: Option<Spanned<String>>,
    /// Sub-threshold boost that keeps an initially active precondition on.
    #[serde(default)]
    #[schemars(with = "Option<String>")]
    pub boosted_by: Option<Spanned<String>>,
    /// Weight from `boosted_by` (default 3).
    #[schemars(with = "Option<Num>")]
    pub boost: Option<Spanned<Num>>,
    /// What releases it (the first EB's CoS node, or a perceptual field).
    #[schemars(with = "String")]
    pub released_by: Spanned<String>,
    /// The intention node held off.
    #[schemars(with = "String")]
    pub inhibits: Spanned<String>,
    /// Weight from `activated_by` (Table A.6 c_i,p: 6).
    #[schemars(with = "Option<Num>")]
    pub activation: Option<Spanned<Num>>,
    /// Weight from `released_by` (Table A.5 c_CoS,p: −6).
    #[schemars(with = "Option<Num>")]
    pub release: Option<Spanned<Num>>,
    /// Weight onto `inhibits` (Table A.5 c_p,i: −6).
    #[schemars(with = "Option<Num>")]
    pub inhibition: Option<Spanned<Num>>,
    /// Self-excitation (Table A.5: 4).
    #[serde(rename = "self")]
    #[schemars(rename = "self", with = "Option<Num>")]
    pub self_exc: Option<Spanned<Num>>,
    /// Initial activation.
    #[schemars(with = "Option<Num>")]
    pub init: Option<Spanned<Num>>,
    /// Why.
    #[serde(default)]
    pub doc: Option<String>,
}

/// `[suppression.NAME]` (Fig. 2.8): a node switched on by `by` (with the boost of
/// `boosted_by`) that inhibits `inhibits` while on.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SuppressionSpec {
    /// The first EB's intention node.
    #[schemars(with = "String")]
    pub by: Spanned<String>,
    /// Sub-threshold boost (task node or higher-level intention), optional.
    #[schemars(with = "Option<String>")]
    pub boosted_by: Option<Spanned<String>>,
    /// The intention node suppressed.
    #[schemars(with = "String")]
    pub inhibits: Spanned<String>,
    /// Weight from `by` (Table A.5 c_i,s: 3).
    #[schemars(with = "Option<Num>")]
    pub activation: Option<Spanned<Num>>,
    /// Weight from `boosted_by` (Table A.6 c_i,s: 3).
    #[schemars(with = "Option<Num>")]
    pub boost: Option<Spanned<Num>>,
    /// Weight onto `inhibits` (Table A.5 c_s,i: −6).
    #[schemars(with = "Option<Num>")]
    pub inhibition: Option<Spanned<Num>>,
    /// Self-excitation (Table A.5: 4).
    #[serde(rename = "self")]
    #[schemars(rename = "self", with = "Option<Num>")]
    pub self_exc: Option<Spanned<Num>>,
    /// Initial activation.
    #[schemars(with = "Option<Num>")]
    pub init: Option<Spanned<Num>>,
    /// Why.
    #[serde(default)]
    pub doc: Option<String>,
}

/// `[competition.NAME]` (Fig. 2.9): mutual suppression between two intention nodes.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CompetitionSpec {
    /// The two intention nodes.
    #[schemars(with = "[String; 2]")]
    pub between: Spanned<Vec<Spanned<String>>>,
    /// Sub-threshold boost of both suppression nodes, optional.
    #[schemars(with = "Option<String>")]
    pub boosted_by: Option<Spanned<String>>,
    /// Weight from each intention node onto its suppression node (default 3).
    #[schemars(with = "Option<Num>")]
    pub activation: Option<Spanned<Num>>,
    /// Weight from `boosted_by` (default 3).
    #[schemars(with = "Option<Num>")]
    pub boost: Option<Spanned<Num>>,
    /// Weight of each suppression node onto the other intention node (default −6).
    #[schemars(with = "Option<Num>")]
    pub inhibition: Option<Spanned<Num>>,
    /// Self-excitation (default 4).
    #[serde(rename = "self")]
    #[schemars(rename = "self", with = "Option<Num>")]
    pub self_exc: Option<Spanned<Num>>,
    /// Why.
    #[serde(default)]
    pub doc: Option<String>,
}

/// The whole file format, for the JSON Schema only (files are read section by
/// section, see [`parse_file`]).
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(
    title = "dfc architecture",
    description = "A Dynamic Field Theory architecture or module file for dfc."
)]
pub struct FileSchema {
    /// Header of an architecture (entry) file.
    pub architecture: Option<ArchitectureSpec>,
    /// Header of a module file.
    pub module: Option<ModuleSpec>,
    /// Defaults for every element.
    pub defaults: Option<DefaultsSpec>,
    /// Dimensions.
    #[serde(default)]
    pub dimension: BTreeMap<String, DimensionSpec>,
    /// Dynamical nodes.
    #[serde(default)]
    pub node: BTreeMap<String, NodeSpec>,
    /// Dynamic neural fields.
    #[serde(default)]
    pub field: BTreeMap<String, FieldSpec>,
    /// Couplings.
    #[serde(default)]
    pub couple: Vec<CoupleSpec>,
    /// Peak readouts.
    #[serde(default)]
    pub readout: BTreeMap<String, ReadoutSpec>,
    /// Timing systems.
    #[serde(default)]
    pub timing: BTreeMap<String, TimingSpec>,
    /// Selects.
    #[serde(default)]
    pub select: BTreeMap<String, SelectSpec>,
    /// Sensor ports.
    #[serde(default)]
    pub sensor: BTreeMap<String, SensorSpec>,
    /// Motor ports.
    #[serde(default)]
    pub motor: BTreeMap<String, MotorSpec>,
    /// Module instances.
    #[serde(default, rename = "use")]
    #[schemars(rename = "use")]
    pub uses: BTreeMap<String, UseSpec>,
    /// Precondition constraints.
    #[serde(default)]
    pub precondition: BTreeMap<String, PreconditionSpec>,
    /// Suppression constraints.
    #[serde(default)]
    pub suppression: BTreeMap<String, SuppressionSpec>,
    /// Competition constraints.
    #[serde(default)]
    pub competition: BTreeMap<String, CompetitionSpec>,
}

/// The JSON Schema of the file format, pretty-printed.
pub fn json_schema() -> String {
    let schema = schemars::schema_for!(FileSchema);
    let mut s = serde_json::to_string_pretty(&schema).unwrap_or_default();
    s.push('\n');
    s
}

#[cfg(test)]
mod tests {
    use super::RuleSpec;

    #[test]
    fn every_rule_name_parses_and_a_wrong_one_lists_them() {
        for n in RuleSpec::NAMES {
            assert!(RuleSpec::parse(n).is_ok(), "{n}");
        }
        let e = RuleSpec::parse("pasing").unwrap_err();
        for n in RuleSpec::NAMES {
            assert!(e.contains(&format!("`{n}`")), "{e}");
        }
    }
}
