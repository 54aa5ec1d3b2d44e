//! The lowered plan: everything the runtime needs, flat and index-based.
//!
//! The compiler produces a [`Plan`] only from a validated architecture; nothing
//! downstream reads TOML again. Elements live in per-kind tables addressed by
//! typed ids ([`NodeId`], [`FieldId`], ...); names are kept beside them for traces
//! and errors. [`Plan::validate`] checks every id and table a hand-built plan
//! could get wrong; the runtime relies on it.
//!
//! Conventions:
//! - Integrals over a field (lateral kernel, field→node, readouts) are sums over
//!   samples (spacing 1 sample), the convention of kernels whose width is given in
//!   samples.
//! - Every scalar an element reads from outside the DFT core is a [`Signal`].

mod builder;
mod ids;
mod kind;
pub mod noise;
mod ports;
mod timing;
mod validate;

pub use builder::PlanBuilder;
pub use ids::{ArrayId, FieldId, MotorId, NodeId, ReadoutId, SelectId, SensorId, TimingId};
pub use kind::ElementKind;
pub use ports::{ArrayPortDecl, PortDecl, PortMatch, grid_text, match_port};
pub use timing::{TimeRule, TimingParams, TimingPlan, TimingReads, TimingVar};
pub use validate::{PlanError, PlanErrorKind};

/// Sigmoid `f(u) = 1 / (1 + exp(−β (u − x0)))`, eq. 2.7.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sigmoid {
    /// Steepness β.
    pub beta: f64,
    /// Inflection point x0.
    pub x0: f64,
}

impl Sigmoid {
    /// Evaluate eq. 2.7 (exponent clamped to ±700 so it never overflows).
    #[inline]
    pub fn eval(&self, u: f64) -> f64 {
        let e = (-self.beta * (u - self.x0)).clamp(-700.0, 700.0);
        1.0 / (1.0 + e.exp())
    }
}

/// A scalar the architecture reads: a port, a derived value or a constant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Signal {
    /// A literal.
    Const(f64),
    /// A sensor port.
    Sensor(SensorId),
    /// Output `f(u)` of a node.
    NodeOutput(NodeId),
    /// Activation `u` of a node.
    NodeActivation(NodeId),
    /// A peak-position readout (eq. 3.10).
    Readout(ReadoutId),
    /// A variable of a timing system.
    Timing(TimingId, TimingVar),
    /// A select (a gated choice among signals).
    Select(SelectId),
}

/// Per-element dynamics shared by nodes and fields (eqs. 2.6, 2.9).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dynamics {
    /// Relaxation time τ, s.
    pub tau: f64,
    /// Resting level `h` plus all constant inputs.
    pub bias: f64,
    /// Output sigmoid.
    pub sigmoid: Sigmoid,
    /// Noise standard deviation (Euler–Maruyama: `√dt/τ · noise · N(0,1)`).
    pub noise: f64,
}

/// A dynamical node (eq. 2.9). Self-excitation is a node→node coupling onto itself.
#[derive(Debug, Clone, PartialEq)]
pub struct NodePlan {
    /// Full name, e.g. `mtc.int`.
    pub name: String,
    /// Dynamics.
    pub dyn_: Dynamics,
    /// Initial activation (defaults to the resting level).
    pub u0: f64,
}

/// How a convolution treats the field's ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Boundary {
    /// Outside the field the output is zero (the default).
    Zero,
    /// The field wraps round.
    Circular,
}

/// How a lateral convolution is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConvMethod {
    /// Direct sum over the truncated kernel.
    Direct,
    /// Via FFT (the runtime's choice above its benchmarked crossover).
    Fft,
}

/// The most axes a field may have.
pub const MAX_AXES: usize = 3;

/// The most axes an array sensor may have: a line or an image (a camera's
/// colour histogram over space); a third axis would be a volume no sensor of
/// the thesis's robots delivers (choice).
pub const MAX_SENSOR_AXES: usize = 2;

/// The local part of a kernel along one axis, sampled at `d = −half..=half`
/// samples (`taps.len() == 2 half + 1`).
#[derive(Debug, Clone, PartialEq)]
pub struct AxisKernel {
    /// The taps.
    pub taps: Vec<f64>,
    /// End handling along this axis.
    pub boundary: Boundary,
}

/// A precomputed lateral kernel, eq. 2.8 made separable over the field's axes:
/// `w(d_1, …, d_k) = Π_a w_a(d_a) − c_inh`, with the first axis's taps carrying
/// `c_exc` (`c_exc exp(−d²/2σ²)`, normalised or not) and every further axis's a
/// unit Gaussian `exp(−d_a²/2σ_a²)` (normalised to sum 1 when the first is).
#[derive(Debug, Clone, PartialEq)]
pub struct KernelPlan {
    /// One local kernel per field axis, in the field's axis order.
    pub axes: Vec<AxisKernel>,
    /// Global inhibition `c_inh`, applied as `−c_inh Σ f` over the whole field.
    pub global: f64,
    /// Direct or FFT, when the plan insists; `None` (what the compiler writes)
    /// lets the runtime choose per axis by its measured crossover when it builds
    /// the simulation.
    pub method: Option<ConvMethod>,
}

impl KernelPlan {
    /// A 1-D kernel.
    pub fn one(
        taps: Vec<f64>,
        global: f64,
        boundary: Boundary,
        method: Option<ConvMethod>,
    ) -> Self {
        Self {
            axes: vec![AxisKernel { taps, boundary }],
            global,
            method,
        }
    }
    /// Sum of the local part over every offset (`Π_a Σ_d w_a(d)`).
    pub fn local_sum(&self) -> f64 {
        self.axes
            .iter()
            .map(|a| a.taps.iter().sum::<f64>())
            .product()
    }
    /// Sum of the squared local part (`Π_a Σ_d w_a(d)²`).
    pub fn local_sq_sum(&self) -> f64 {
        self.axes
            .iter()
            .map(|a| a.taps.iter().map(|t| t * t).sum::<f64>())
            .product()
    }
}

/// One dynamic neural field over one to [`MAX_AXES`] sampled metric dimensions
/// (eq. 2.6). Its samples are laid out row-major: the last axis varies fastest,
/// sample `(i_1, …, i_k)` at `offset + ((i_1 n_2 + i_2) n_3 + i_3)…`.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldPlan {
    /// Full name.
    pub name: String,
    /// Offset of sample 0 in the runtime's field state vector.
    pub offset: usize,
    /// The dimensions it spans, in order.
    pub axes: Vec<DimPlan>,
    /// Dynamics.
    pub dyn_: Dynamics,
    /// Lateral interaction, if any.
    pub kernel: Option<KernelPlan>,
    /// Initial activation (defaults to the resting level).
    pub u0: f64,
}

impl FieldPlan {
    /// Number of samples: the product of the axes' sample counts.
    pub fn len(&self) -> usize {
        self.axes.iter().map(|d| d.samples).product()
    }
    /// Whether the field has no samples (never, in a valid plan).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The sample counts of the axes.
    pub fn shape(&self) -> Vec<usize> {
        self.axes.iter().map(|d| d.samples).collect()
    }
}

/// A sampled metric dimension.
#[derive(Debug, Clone, PartialEq)]
pub struct DimPlan {
    /// Dimension name.
    pub name: String,
    /// Metric value at sample 0.
    pub min: f64,
    /// Metric value at the last sample.
    pub max: f64,
    /// Number of samples (≥ 2).
    pub samples: usize,
    /// Unit of the metric values.
    pub unit: String,
}

impl DimPlan {
    /// Metric distance between neighbouring samples.
    pub fn step(&self) -> f64 {
        (self.max - self.min) / (self.samples - 1) as f64
    }
    /// Metric value of sample `i`.
    pub fn position(&self, i: usize) -> f64 {
        self.min + self.step() * i as f64
    }
}

/// The centre and width of a Gaussian input along one axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaussAxis {
    /// Centre, metric (the axis's unit).
    pub center: Signal,
    /// Width in samples of the axis.
    pub sigma: f64,
    /// Wrap round the axis's ends.
    pub circular: bool,
}

/// An input whose value comes from a signal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InputPlan {
    /// Homogeneous `weight · g(signal)`, `g` the identity or a sigmoid.
    Boost {
        /// The signal.
        signal: Signal,
        /// Weight.
        weight: f64,
        /// Optional sigmoid applied to the signal first.
        sigmoid: Option<Sigmoid>,
    },
    /// (fields only) `amplitude · exp(−(x_i − c)²/2σ²)` with `c = signal` in the
    /// dimension's unit and σ in samples (eqs. 3.7, 3.9).
    Gauss {
        /// Centre, metric.
        center: Signal,
        /// Amplitude.
        amplitude: f64,
        /// Width in samples.
        sigma: f64,
        /// Wrap round the ends (circular fields).
        circular: bool,
        /// Amplitude multiplier from a signal (1 when absent).
        gain: Option<Signal>,
    },
    /// (fields over several axes) `amplitude · Π_a exp(−(x_a − c_a)²/2σ_a²)`
    /// over the axes that have a centre (eqs. 3.7, 3.9 per axis); an axis
    /// without one is constant along it, so the input is a ridge.
    GaussAxes {
        /// Per field axis, in the field's axis order: the centre, or `None`.
        axes: [Option<GaussAxis>; MAX_AXES],
        /// Amplitude.
        amplitude: f64,
        /// Amplitude multiplier from a signal (1 when absent).
        gain: Option<Signal>,
    },
    /// Homogeneous `weight · f(1 − |a − b| / within)` with `f` the logistic of
    /// steepness 10: on (≈1) when the two signals coincide, ½ at distance `within`,
    /// off (≈0) beyond `2 within` — the "target approached within an offset" input
    /// of the offset-suppression nodes (sec. 3.3.2).
    Near {
        /// First signal.
        a: Signal,
        /// Second signal.
        b: Signal,
        /// Distance at which the input is half on.
        within: f64,
        /// Weight.
        weight: f64,
    },
    /// Homogeneous `weight` while `above < signal < below`, else 0 (and 0 when any
    /// of them is NaN): a perceptual condition such as sec. 4.2.3's
    /// `0 < b_tim < t_thr`, crisp as the thesis states it.
    Window {
        /// The signal compared.
        signal: Signal,
        /// Lower bound (exclusive).
        above: Signal,
        /// Upper bound (exclusive).
        below: Signal,
        /// Weight.
        weight: f64,
    },
}

impl InputPlan {
    /// Every signal the input reads.
    pub fn signals(&self) -> impl Iterator<Item = Signal> {
        let mut more = [None; MAX_AXES];
        let (a, b, c) = match *self {
            InputPlan::Boost { signal, .. } => (signal, None, None),
            InputPlan::Gauss { center, gain, .. } => (center, gain, None),
            InputPlan::GaussAxes { axes, gain, .. } => {
                for (m, a) in more.iter_mut().zip(axes) {
                    *m = a.map(|a| a.center);
                }
                (Signal::Const(0.0), gain, None)
            }
            InputPlan::Near { a, b, .. } => (a, Some(b), None),
            InputPlan::Window {
                signal,
                above,
                below,
                ..
            } => (signal, Some(above), Some(below)),
        };
        let first = match self {
            InputPlan::GaussAxes { .. } => None,
            _ => Some(a),
        };
        first
            .into_iter()
            .chain(more.into_iter().flatten())
            .chain(b)
            .chain(c)
    }

    /// Value of a `Window` input for the signal and its bounds.
    #[inline]
    pub fn window_value(v: f64, above: f64, below: f64, weight: f64) -> f64 {
        if above < v && v < below { weight } else { 0.0 }
    }

    /// Steepness of the logistic of [`InputPlan::Near`].
    pub const NEAR_STEEPNESS: f64 = 10.0;

    /// Value of a `Near` input for two signal values.
    #[inline]
    pub fn near_value(a: f64, b: f64, within: f64, weight: f64) -> f64 {
        let s = Sigmoid {
            beta: Self::NEAR_STEEPNESS,
            x0: 0.0,
        };
        weight * s.eval(1.0 - (a - b).abs() / within)
    }
}

/// An input to a node (`T = NodeId`) or a field (`T = FieldId`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetedInput<T> {
    /// The node or field receiving it.
    pub target: T,
    /// The input.
    pub input: InputPlan,
}

/// A weighted coupling between two elements: `to += weight · (source term)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coupling<F, T> {
    /// Source.
    pub from: F,
    /// Target.
    pub to: T,
    /// Weight.
    pub weight: f64,
}

/// Field→field coupling; `resample` maps target samples onto source positions.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldCoupling {
    /// Source field.
    pub from: FieldId,
    /// Target field.
    pub to: FieldId,
    /// Weight.
    pub weight: f64,
    /// `None` when both fields share sampling; otherwise for each target sample
    /// `Some((i0, frac))`: value = (1−frac)·f[i0] + frac·f[i0+1], or `None` where
    /// the target sample lies outside the source range (zero).
    pub resample: Option<Vec<Option<(usize, f64)>>>,
}

/// How a projection reduces the source axes the target lacks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Contract {
    /// `Σ` over the contracted axes (the default).
    #[default]
    Sum,
    /// `max` over the contracted axes.
    Max,
}

/// One target axis of a projection: the source axis it reads.
#[derive(Debug, Clone, PartialEq)]
pub struct ProjectedAxis {
    /// The source field's axis (position in its `axes`).
    pub source: usize,
    /// `None` when both axes share sampling; otherwise per target sample as in
    /// [`FieldCoupling::resample`].
    pub resample: Option<Vec<Option<(usize, f64)>>>,
}

/// A coupling between fields of different axes (a projection):
/// `to(y) += weight · (E ∘ R ∘ C) f(from)`, where `C` contracts (sum or max) the
/// source axes no target axis reads, `R` resamples the shared axes (linear
/// interpolation, separably per axis) and `E` expands along the target axes the
/// source lacks (constant along them: a ridge).
#[derive(Debug, Clone, PartialEq)]
pub struct Projection {
    /// Source field.
    pub from: FieldId,
    /// Target field.
    pub to: FieldId,
    /// Weight.
    pub weight: f64,
    /// Per target axis, in its order: the source axis read, or `None` (expanded).
    pub axes: Vec<Option<ProjectedAxis>>,
    /// How the unread source axes are reduced.
    pub contract: Contract,
}

/// All couplings, one table per pair of end types.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Couplings {
    /// node → node: `weight · f(u_from)` (self-excitation included).
    pub node_node: Vec<Coupling<NodeId, NodeId>>,
    /// node → field: homogeneous `weight · f(u_from)`.
    pub node_field: Vec<Coupling<NodeId, FieldId>>,
    /// field → node: `weight · Σ_x f(u_from(x))` (peak detector).
    pub field_node: Vec<Coupling<FieldId, NodeId>>,
    /// field → field along a shared dimension (1-D fields).
    pub field_field: Vec<FieldCoupling>,
    /// field → field between fields of several or different axes.
    pub projections: Vec<Projection>,
}

/// Peak-position readout of a field as an attractor (eq. 3.10):
/// `τ ẋ = −(Σ f) x + Σ x_i f_i`, with `x_i` the position of sample `i` along the
/// chosen axis and both sums over every sample of the field.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadoutPlan {
    /// Full name.
    pub name: String,
    /// Field read.
    pub field: FieldId,
    /// The axis whose position is read (position in the field's `axes`).
    pub axis: usize,
    /// Time scale, s (1 s in the thesis, where eq. 3.10 has none).
    pub tau: f64,
    /// Initial value, metric.
    pub init: f64,
}

/// A gated choice among signals, computed (not integrated) each step:
/// `(Σ g_i v_i + w0 · default) / (Σ g_i + w0)`, `w0 = max(0, 1 − Σ g_i)`.
#[derive(Debug, Clone, PartialEq)]
pub struct SelectPlan {
    /// Full name.
    pub name: String,
    /// `(gate, value)` pairs.
    pub cases: Vec<(Signal, Signal)>,
    /// Value when no gate is on.
    pub default: Signal,
}

/// What to do when a sensor stops delivering.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StalePolicy {
    /// Hold the last good value for at most this many steps, then stop with an error.
    pub hold_steps: u32,
}

/// A sensor port the architecture reads.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorPlan {
    /// Port name.
    pub name: String,
    /// Declared unit.
    pub unit: String,
    /// Stale-sensor policy.
    pub stale: StalePolicy,
    /// Value before the first reading.
    pub init: f64,
}

/// An array sensor port: a pattern over one or two dimensions, sampled on
/// `axes` (row-major, the last axis fastest), delivered whole every step.
#[derive(Debug, Clone, PartialEq)]
pub struct ArraySensorPlan {
    /// Port name.
    pub name: String,
    /// Unit of the pattern's values.
    pub unit: String,
    /// The grid it is sampled on: per axis the dimension's name and unit, and
    /// the sensor's own range and samples.
    pub axes: Vec<DimPlan>,
}

impl ArraySensorPlan {
    /// Number of values per reading.
    pub fn len(&self) -> usize {
        self.axes.iter().map(|d| d.samples).product()
    }
    /// Whether a reading is empty (never, in a valid plan).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The sample counts of the axes.
    pub fn shape(&self) -> Vec<usize> {
        self.axes.iter().map(|d| d.samples).collect()
    }
}

/// An array sensor's pattern entering a field:
/// `to(y) += weight · gain · (E ∘ R ∘ C) pattern(sensor)`, the projection of
/// [`Projection`] with the pattern as its source (the sensor's axes the field
/// lacks contracted, the shared ones resampled, the field's others a ridge).
#[derive(Debug, Clone, PartialEq)]
pub struct PatternInput {
    /// The sensor.
    pub sensor: ArrayId,
    /// The field.
    pub to: FieldId,
    /// Gain.
    pub weight: f64,
    /// A signal the gain is multiplied by (1 when absent).
    pub gain: Option<Signal>,
    /// Per field axis, in its order: the sensor axis read, or `None` (a ridge).
    pub axes: Vec<Option<ProjectedAxis>>,
    /// How the sensor axes the field lacks are reduced.
    pub contract: Contract,
}

/// A motor port the architecture drives.
#[derive(Debug, Clone, PartialEq)]
pub struct MotorPlan {
    /// Port name.
    pub name: String,
    /// Declared unit.
    pub unit: String,
    /// What it sends.
    pub source: Signal,
}

/// One source file the plan was compiled from (kept so traces can say how to
/// reproduce themselves).
#[derive(Debug, Clone, PartialEq)]
pub struct SourceFile {
    /// Path as given (relative to the working directory or the including file).
    pub path: String,
    /// Full text.
    pub text: String,
}

/// The compiled architecture (`Default`: an empty plan, for opening a world only to
/// read its ports).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Plan {
    /// Architecture name.
    pub name: String,
    /// Integration step, s.
    pub dt: f64,
    /// Dynamical nodes.
    pub nodes: Vec<NodePlan>,
    /// Dynamic neural fields; their samples are laid out back to back.
    pub fields: Vec<FieldPlan>,
    /// Total number of field samples.
    pub field_len: usize,
    /// Inputs to nodes.
    pub node_inputs: Vec<TargetedInput<NodeId>>,
    /// Inputs to fields.
    pub field_inputs: Vec<TargetedInput<FieldId>>,
    /// Couplings.
    pub couplings: Couplings,
    /// Peak readouts (eq. 3.10).
    pub readouts: Vec<ReadoutPlan>,
    /// Timing systems.
    pub timings: Vec<TimingPlan>,
    /// Selects, in evaluation order (a select reads only earlier ones).
    pub selects: Vec<SelectPlan>,
    /// Sensor ports.
    pub sensors: Vec<SensorPlan>,
    /// Array sensor ports.
    pub arrays: Vec<ArraySensorPlan>,
    /// Array sensors' patterns entering fields.
    pub pattern_inputs: Vec<PatternInput>,
    /// Motor ports.
    pub motors: Vec<MotorPlan>,
    /// The files compiled, entry file first.
    pub sources: Vec<SourceFile>,
}

impl Plan {
    /// Number of integrated state variables (nodes, field samples, readouts, and
    /// `x`, `y`, `x_init` per timing system).
    pub fn state_len(&self) -> usize {
        self.nodes.len() + self.field_len + self.readouts.len() + 3 * self.timings.len()
    }

    /// Number of couplings of all kinds.
    pub fn coupling_count(&self) -> usize {
        let c = &self.couplings;
        c.node_node.len()
            + c.node_field.len()
            + c.field_node.len()
            + c.field_field.len()
            + c.projections.len()
    }

    /// A stable 64-bit FNV-1a hash of all source texts (modules included).
    pub fn source_hash(&self) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for s in &self.sources {
            for b in s
                .path
                .bytes()
                .chain([0u8])
                .chain(s.text.bytes())
                .chain([0u8])
            {
                h ^= u64::from(b);
                h = h.wrapping_mul(0x0100_0000_01b3);
            }
        }
        h
    }
}
