//! The integrator: explicit Euler–Maruyama over a whole [`Plan`].
//!
//! One step from time `t = k·dt` to `(k+1)·dt`:
//! 1. **Derived values from the current state**: node outputs `f(u)`, field outputs
//!    and their sums `Σ_x f`, then the selects in plan order (a select reads only
//!    earlier ones), so every [`Signal`] has its value at `t`.
//! 2. **Drifts**, all from those values: node drifts (eq. 2.9), the homogeneous part of
//!    every field's drift and the centres/gains of its Gaussian inputs, the readout
//!    sums and the timing systems' inputs. Node drifts are stored before any update
//!    because inputs may read node activations.
//! 3. **Updates**: `u += dt/τ · drift + √dt/τ · noise · N(0,1)` for nodes and fields
//!    (eqs. 2.6, 2.9), the readouts (eq. 3.10, see below), the timing systems
//!    (`timing::step`). A field's lateral term, couplings and inputs read only the
//!    field outputs of step 1, so its drift is formed and applied sample by sample
//!    in one pass — the same numbers as storing it first.
//! 4. **Motors**: node outputs and selects are re-evaluated from the new state and
//!    every motor's source is read, so a motor command is the state at `t + dt`.
//!
//! Readouts (eq. 3.10, `τ ẋ = −(Σf) x + Σ x_i f_i`, `x_i` the metric positions) are
//! advanced by the exact solution for `f` frozen over the step:
//! `x ← x∞ + (x − x∞)·exp(−dt·Σf/τ)` with `x∞ = Σ x_i f_i / Σf`. This is the limit
//! Euler converges to for small steps, and unlike Euler it never overshoots the
//! peak even when `dt·Σf/τ > 2` (a wide peak of 40 samples at `dt/τ = 0.1` already
//! has `dt·Σf/τ = 4`). When `Σf < 1e-9` the readout holds its value: the exact
//! update moves it by less than `1e-9·dt/τ·|x − x∞|`.
//!
//! Noise: one [`normal::Stream`] (eight xoshiro256++ lanes and a side generator)
//! per node, field and timing system, all keyed by the run's seed, stream number
//! `kind << 32 | index` (kind 1 nodes, 2 fields, 3 timing), kept in the
//! [`Simulation`] so a clone is a snapshot. Draws are taken only for
//! elements with non-zero noise, in sample order. Same binary, plan, seed and sensor
//! values: the same bits.
//!
//! No allocation happens inside [`Simulation::step`]: every buffer (convolution
//! pads and FFT scratch included) is sized in [`Simulation::new`].

use std::fmt;
use std::sync::Arc;

use super::conv::Conv;
use super::math;
use super::normal;
use super::timing::{self, TimingInputs, TimingParams, TimingState};
use crate::plan::{InputPlan, Plan, Sigmoid, Signal, TimingPlan, TimingVar};

/// The kind of element an error names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ElementKind {
    /// A dynamical node.
    Node,
    /// A dynamic neural field.
    Field,
    /// A peak readout.
    Readout,
    /// A timing system.
    Timing,
    /// A sensor port.
    Sensor,
}

impl fmt::Display for ElementKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ElementKind::Node => "node",
            ElementKind::Field => "field",
            ElementKind::Readout => "readout",
            ElementKind::Timing => "timing system",
            ElementKind::Sensor => "sensor",
        })
    }
}

/// A plan the runtime cannot execute (an index out of range, a select reading a
/// later select, a Gaussian input on a node, ...). The compiler never produces one;
/// this guards hand-built plans.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid plan: {0}")]
pub struct PlanError(pub String);

/// Why a step stopped the run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepError {
    /// A state variable became NaN or infinite.
    #[error("{kind} `{name}`{} became non-finite ({value}) at t = {t} s", sample_text(*.sample))]
    NonFinite {
        /// Kind of element.
        kind: ElementKind,
        /// Its name.
        name: String,
        /// Sample index for fields (`None` for scalars).
        sample: Option<usize>,
        /// The value found.
        value: f64,
        /// Simulated time of the new state, s.
        t: f64,
    },
    /// A sensor delivered no value for longer than its policy allows.
    #[error(
        "sensor `{name}` delivered no value for {steps} consecutive steps (policy holds at most {hold}) at t = {t} s"
    )]
    StaleSensor {
        /// Port name.
        name: String,
        /// Consecutive steps without a value.
        steps: u32,
        /// The policy's `hold_steps`.
        hold: u32,
        /// Simulated time, s.
        t: f64,
    },
}

fn sample_text(s: Option<usize>) -> String {
    s.map(|i| format!(" at sample {i}")).unwrap_or_default()
}

/// Lowered node→node couplings: dense when most pairs are coupled.
#[derive(Debug, Clone)]
enum NodeNode {
    /// Row-major `n × n`, row = target.
    Dense(Vec<f64>),
    /// `(to, from, weight)` sorted by target.
    Sparse(Vec<(usize, usize, f64)>),
}

#[derive(Debug, Clone)]
struct FieldStatic {
    offset: usize,
    n: usize,
    a: f64,
    b: f64,
    bias: f64,
    sigmoid: Sigmoid,
    global: f64,
    /// Indices into `Static::field_inputs` of inputs to this field.
    inputs: Vec<usize>,
    /// `(from node, weight)`.
    node_in: Vec<(usize, f64)>,
    /// Indices into `Static::field_field` with this field as target.
    field_in: Vec<usize>,
}

#[derive(Debug, Clone)]
struct FieldField {
    from: usize,
    weight: f64,
    /// `None`: same sampling. Otherwise `(i0, i1, w0, w1)` per target sample.
    table: Option<Vec<(usize, usize, f64, f64)>>,
}

/// Instruction sets [`Simulation::step`] is compiled for, narrowest first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Isa {
    /// The target's baseline (SSE2 on x86-64; `mul_add` in software, slow).
    Baseline,
    /// AVX2 + FMA (256-bit vectors).
    Avx2,
    /// AVX-512F + FMA (512-bit vectors).
    Avx512,
}

impl Isa {
    /// The widest set this CPU supports.
    pub fn detect_cpu() -> Isa {
        #[cfg(target_arch = "x86_64")]
        {
            let fma = std::arch::is_x86_feature_detected!("fma");
            let avx2 = fma && std::arch::is_x86_feature_detected!("avx2");
            if avx2 && std::arch::is_x86_feature_detected!("avx512f") {
                return Isa::Avx512;
            }
            if avx2 {
                return Isa::Avx2;
            }
        }
        Isa::Baseline
    }

    /// [`Isa::detect_cpu`], narrowed by the `DFC_ISA` environment variable.
    pub fn detect() -> Isa {
        let cpu = Isa::detect_cpu();
        match std::env::var("DFC_ISA").as_deref() {
            Ok("baseline") => Isa::Baseline,
            Ok("avx2") => cpu.min(Isa::Avx2),
            _ => cpu,
        }
    }
}

#[derive(Debug, Clone)]
struct Static {
    isa: Isa,
    zig: &'static normal::Tables,
    dt: f64,
    node_names: Vec<String>,
    field_names: Vec<String>,
    readout_names: Vec<String>,
    timing_names: Vec<String>,
    sensor_names: Vec<String>,
    // Nodes, structure of arrays.
    node_a: Vec<f64>,
    node_b: Vec<f64>,
    node_bias: Vec<f64>,
    node_beta: Vec<f64>,
    node_x0: Vec<f64>,
    node_node: NodeNode,
    field_node: Vec<(usize, usize, f64)>,
    node_inputs: Vec<(usize, InputPlan)>,
    fields: Vec<FieldStatic>,
    /// `(dim.min, dim.step())` per field.
    dims: Vec<(f64, f64)>,
    field_inputs: Vec<(usize, InputPlan)>,
    field_field: Vec<FieldField>,
    /// `(field, tau, positions)`.
    readouts: Vec<(usize, f64, Vec<f64>)>,
    timings: Vec<TimingPlan>,
    selects: Vec<crate::plan::SelectPlan>,
    sensor_hold: Vec<u32>,
    motors: Vec<Signal>,
}

/// Cached unit profile of one Gaussian field input, recomputed when its centre moves.
#[derive(Debug, Clone)]
struct GaussCache {
    center_bits: u64,
    valid: bool,
    profile: Vec<f64>,
}

/// The running state of a plan: activations, readouts, timing systems, noise
/// generators, sensor hold counters and all scratch buffers. Cloning is a snapshot.
#[derive(Debug, Clone)]
pub struct Simulation {
    st: Arc<Static>,
    step: u64,
    u_nodes: Vec<f64>,
    u_fields: Vec<f64>,
    readouts: Vec<f64>,
    timings: Vec<TimingState>,
    /// `(target, post)` each timing system last read.
    timing_seen: Vec<(f64, f64)>,
    rng_nodes: Vec<normal::Stream>,
    rng_fields: Vec<normal::Stream>,
    rng_timings: Vec<normal::Stream>,
    sensors: Vec<f64>,
    sensor_stale: Vec<u32>,
    // Derived values and scratch.
    f_nodes: Vec<f64>,
    f_fields: Vec<f64>,
    f_sums: Vec<f64>,
    selects: Vec<f64>,
    node_drift: Vec<f64>,
    field_h: Vec<f64>,
    field_acc: Vec<f64>,
    gauss_amp: Vec<f64>,
    gauss: Vec<GaussCache>,
    noise: Vec<f64>,
    noise_bits: Vec<u64>,
    convs: Vec<Option<Conv>>,
    readout_target: Vec<(f64, f64)>,
    timing_in: Vec<TimingInputs>,
    motors: Vec<f64>,
}

fn check_signal(plan: &Plan, s: Signal, select_limit: usize, what: &str) -> Result<(), PlanError> {
    let bad = |kind: &str, i: u32, len: usize| {
        Err(PlanError(format!(
            "{what} reads {kind} {i} but the plan has {len}"
        )))
    };
    match s {
        Signal::Const(_) => Ok(()),
        Signal::Sensor(i) if (i as usize) >= plan.sensors.len() => {
            bad("sensor", i, plan.sensors.len())
        }
        Signal::NodeOutput(i) | Signal::NodeActivation(i) if (i as usize) >= plan.nodes.len() => {
            bad("node", i, plan.nodes.len())
        }
        Signal::Readout(i) if (i as usize) >= plan.readouts.len() => {
            bad("readout", i, plan.readouts.len())
        }
        Signal::Timing(i, _) if (i as usize) >= plan.timings.len() => {
            bad("timing system", i, plan.timings.len())
        }
        Signal::Select(i) if (i as usize) >= select_limit => Err(PlanError(format!(
            "{what} reads select {i}, which is not evaluated before it (selects available: {select_limit})"
        ))),
        _ => Ok(()),
    }
}

fn input_signals(inp: &InputPlan) -> Vec<Signal> {
    match *inp {
        InputPlan::Boost { signal, .. } => vec![signal],
        InputPlan::Gauss { center, gain, .. } => {
            let mut v = vec![center];
            v.extend(gain);
            v
        }
        InputPlan::Near { a, b, .. } => vec![a, b],
    }
}

fn stream(kind: u64, index: usize) -> u64 {
    (kind << 32) | index as u64
}

impl Simulation {
    /// Build the state of `plan` at `t = 0` with noise keyed by `seed`.
    pub fn new(plan: &Plan, seed: u64) -> Result<Self, PlanError> {
        let dt = plan.dt;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(PlanError(format!("dt must be positive, got {dt}")));
        }
        let nn = plan.nodes.len();
        let nf = plan.fields.len();
        let ns = plan.selects.len();
        // Validate every index the hot loops will use.
        for (i, f) in plan.fields.iter().enumerate() {
            if f.dim.samples < 2 || f.offset + f.dim.samples > plan.field_len {
                return Err(PlanError(format!(
                    "field `{}` spans samples {}..{} of a state of {}",
                    f.name,
                    f.offset,
                    f.offset + f.dim.samples,
                    plan.field_len
                )));
            }
            if let Some(k) = &f.kernel
                && k.taps.len() % 2 != 1
            {
                return Err(PlanError(format!(
                    "field {i} `{}` has an even number of kernel taps",
                    f.name
                )));
            }
        }
        for (name, tau) in plan
            .nodes
            .iter()
            .map(|n| (&n.name, n.dyn_.tau))
            .chain(plan.fields.iter().map(|f| (&f.name, f.dyn_.tau)))
            .chain(plan.readouts.iter().map(|r| (&r.name, r.tau)))
        {
            if !(tau.is_finite() && tau > 0.0) {
                return Err(PlanError(format!("`{name}` has τ = {tau}")));
            }
        }
        let in_range = |what: &str, c: &crate::plan::Coupling, nf_: usize, nt_: usize| {
            if (c.from as usize) < nf_ && (c.to as usize) < nt_ {
                Ok(())
            } else {
                Err(PlanError(format!(
                    "{what} coupling {} → {} out of range",
                    c.from, c.to
                )))
            }
        };
        let cp = &plan.couplings;
        for c in &cp.node_node {
            in_range("node→node", c, nn, nn)?;
        }
        for c in &cp.node_field {
            in_range("node→field", c, nn, nf)?;
        }
        for c in &cp.field_node {
            in_range("field→node", c, nf, nn)?;
        }
        for (what, inputs, len) in [
            ("node input", &plan.node_inputs, nn),
            ("field input", &plan.field_inputs, nf),
        ] {
            for ti in inputs {
                if ti.target as usize >= len {
                    return Err(PlanError(format!("{what} to {} out of range", ti.target)));
                }
                if what == "node input" && matches!(ti.input, InputPlan::Gauss { .. }) {
                    return Err(PlanError(format!(
                        "node `{}` has a Gaussian input (fields only)",
                        plan.nodes[ti.target as usize].name
                    )));
                }
                for s in input_signals(&ti.input) {
                    check_signal(plan, s, ns, what)?;
                }
            }
        }
        for (i, sel) in plan.selects.iter().enumerate() {
            for &(g, v) in &sel.cases {
                check_signal(plan, g, i, &format!("select `{}`", sel.name))?;
                check_signal(plan, v, i, &format!("select `{}`", sel.name))?;
            }
            check_signal(plan, sel.default, i, &format!("select `{}`", sel.name))?;
        }
        for t in &plan.timings {
            for s in [
                t.c_post,
                t.c_hopf,
                t.c_up,
                t.target,
                t.current,
                t.post,
                t.half_cycle,
                t.time_to_impact,
                t.rule_gate,
            ] {
                check_signal(plan, s, ns, &format!("timing system `{}`", t.name))?;
            }
        }
        for m in &plan.motors {
            check_signal(plan, m.source, ns, &format!("motor `{}`", m.name))?;
        }
        for r in &plan.readouts {
            if r.field as usize >= nf {
                return Err(PlanError(format!(
                    "readout `{}` reads field {}",
                    r.name, r.field
                )));
            }
        }

        // Nodes.
        let sq = dt.sqrt();
        let node_a = plan.nodes.iter().map(|n| dt / n.dyn_.tau).collect();
        let node_b = plan
            .nodes
            .iter()
            .map(|n| sq / n.dyn_.tau * n.dyn_.noise)
            .collect();
        let node_bias = plan.nodes.iter().map(|n| n.dyn_.bias).collect();
        let node_beta = plan.nodes.iter().map(|n| n.dyn_.sigmoid.beta).collect();
        let node_x0 = plan.nodes.iter().map(|n| n.dyn_.sigmoid.x0).collect();
        let node_node = if nn >= 8 && 4 * cp.node_node.len() >= nn * nn {
            let mut w = vec![0.0; nn * nn];
            for c in &cp.node_node {
                w[c.to as usize * nn + c.from as usize] += c.weight;
            }
            NodeNode::Dense(w)
        } else {
            let mut v: Vec<_> = cp
                .node_node
                .iter()
                .map(|c| (c.to as usize, c.from as usize, c.weight))
                .collect();
            v.sort_by_key(|&(t, f, _)| (t, f));
            NodeNode::Sparse(v)
        };

        // Fields.
        let mut fields: Vec<FieldStatic> = plan
            .fields
            .iter()
            .map(|f| FieldStatic {
                offset: f.offset,
                n: f.dim.samples,
                a: dt / f.dyn_.tau,
                b: sq / f.dyn_.tau * f.dyn_.noise,
                bias: f.dyn_.bias,
                sigmoid: f.dyn_.sigmoid,
                global: f.kernel.as_ref().map_or(0.0, |k| k.global),
                inputs: Vec::new(),
                node_in: Vec::new(),
                field_in: Vec::new(),
            })
            .collect();
        let field_inputs: Vec<(usize, InputPlan)> = plan
            .field_inputs
            .iter()
            .map(|ti| (ti.target as usize, ti.input))
            .collect();
        for (k, (t, _)) in field_inputs.iter().enumerate() {
            fields[*t].inputs.push(k);
        }
        for c in &cp.node_field {
            fields[c.to as usize]
                .node_in
                .push((c.from as usize, c.weight));
        }
        let mut field_field = Vec::new();
        for (k, c) in cp.field_field.iter().enumerate() {
            let (from, to) = (c.from as usize, c.to as usize);
            if from >= nf || to >= nf {
                return Err(PlanError(format!(
                    "field→field coupling {from} → {to} out of range"
                )));
            }
            let (n_src, n_dst) = (fields[from].n, fields[to].n);
            let table = match &c.resample {
                None if n_src != n_dst => {
                    return Err(PlanError(format!(
                        "field→field coupling `{}` → `{}` has no resampling but {n_src} ≠ {n_dst} samples",
                        plan.fields[from].name, plan.fields[to].name
                    )));
                }
                None => None,
                Some(tab) => {
                    if tab.len() != n_dst {
                        return Err(PlanError(format!(
                            "field→field coupling {k}: resample table has {} entries for {n_dst} samples",
                            tab.len()
                        )));
                    }
                    let mut out = Vec::with_capacity(n_dst);
                    for &(i0, frac) in tab {
                        if i0 == usize::MAX {
                            out.push((0, 0, 0.0, 0.0));
                        } else if i0 < n_src && (i0 + 1 < n_src || frac == 0.0) {
                            out.push((i0, (i0 + 1).min(n_src - 1), 1.0 - frac, frac));
                        } else {
                            return Err(PlanError(format!(
                                "field→field coupling {k}: resample index {i0} (frac {frac}) outside {n_src} samples"
                            )));
                        }
                    }
                    Some(out)
                }
            };
            fields[to].field_in.push(field_field.len());
            field_field.push(FieldField {
                from,
                weight: c.weight,
                table,
            });
        }

        let st = Static {
            isa: Isa::detect(),
            zig: normal::tables(),
            dt,
            node_names: plan.nodes.iter().map(|n| n.name.clone()).collect(),
            field_names: plan.fields.iter().map(|f| f.name.clone()).collect(),
            readout_names: plan.readouts.iter().map(|r| r.name.clone()).collect(),
            timing_names: plan.timings.iter().map(|t| t.name.clone()).collect(),
            sensor_names: plan.sensors.iter().map(|s| s.name.clone()).collect(),
            node_a,
            node_b,
            node_bias,
            node_beta,
            node_x0,
            node_node,
            field_node: cp
                .field_node
                .iter()
                .map(|c| (c.to as usize, c.from as usize, c.weight))
                .collect(),
            node_inputs: plan
                .node_inputs
                .iter()
                .map(|ti| (ti.target as usize, ti.input))
                .collect(),
            fields,
            dims: plan
                .fields
                .iter()
                .map(|f| (f.dim.min, f.dim.step()))
                .collect(),
            field_inputs,
            field_field,
            readouts: plan
                .readouts
                .iter()
                .map(|r| {
                    let d = &plan.fields[r.field as usize].dim;
                    (
                        r.field as usize,
                        r.tau,
                        (0..d.samples).map(|i| d.position(i)).collect(),
                    )
                })
                .collect(),
            timings: plan.timings.clone(),
            selects: plan.selects.clone(),
            sensor_hold: plan.sensors.iter().map(|s| s.stale.hold_steps).collect(),
            motors: plan.motors.iter().map(|m| m.source).collect(),
        };

        // Issue 15: `normal::Stream` (xoshiro256++ lanes) replaces ChaCha8; same
        // stream numbering.
        let rng = |kind: u64, i: usize| normal::Stream::new(seed, stream(kind, i));
        let mut u_fields = vec![0.0; plan.field_len];
        for f in &plan.fields {
            u_fields[f.offset..f.offset + f.dim.samples].fill(f.u0);
        }
        let max_n = plan.fields.iter().map(|f| f.dim.samples).max().unwrap_or(0);
        let gauss = plan
            .field_inputs
            .iter()
            .map(|ti| GaussCache {
                center_bits: 0,
                valid: false,
                profile: match ti.input {
                    InputPlan::Gauss { .. } => {
                        vec![0.0; plan.fields[ti.target as usize].dim.samples]
                    }
                    InputPlan::Boost { .. } | InputPlan::Near { .. } => Vec::new(),
                },
            })
            .collect();
        let convs = plan
            .fields
            .iter()
            .map(|f| {
                f.kernel
                    .as_ref()
                    .map(|k| Conv::new(&k.taps, f.dim.samples, k.boundary, k.method))
            })
            .collect();
        let timing_zero = TimingInputs {
            c_post: 0.0,
            c_hopf: 0.0,
            c_up: 0.0,
            target: 0.0,
            current: 0.0,
            post: 0.0,
            half_cycle: 0.0,
            time_to_impact: 0.0,
            rule_gate: 0.0,
        };
        let mut sim = Self {
            st: Arc::new(st),
            step: 0,
            u_nodes: plan.nodes.iter().map(|n| n.u0).collect(),
            u_fields,
            readouts: plan.readouts.iter().map(|r| r.init).collect(),
            timings: plan
                .timings
                .iter()
                .map(|t| TimingState::at_rest(t.x0))
                .collect(),
            timing_seen: vec![(f64::NAN, f64::NAN); plan.timings.len()],
            rng_nodes: (0..nn).map(|i| rng(1, i)).collect(),
            rng_fields: (0..nf).map(|i| rng(2, i)).collect(),
            rng_timings: (0..plan.timings.len()).map(|i| rng(3, i)).collect(),
            sensors: plan.sensors.iter().map(|s| s.init).collect(),
            sensor_stale: vec![0; plan.sensors.len()],
            f_nodes: vec![0.0; nn],
            f_fields: vec![0.0; plan.field_len],
            f_sums: vec![0.0; nf],
            selects: vec![0.0; ns],
            node_drift: vec![0.0; nn],
            field_h: vec![0.0; nf],
            field_acc: vec![0.0; max_n],
            gauss_amp: vec![0.0; plan.field_inputs.len()],
            gauss,
            noise: vec![0.0; max_n],
            noise_bits: vec![0; max_n],
            convs,
            readout_target: vec![(0.0, 0.0); plan.readouts.len()],
            timing_in: vec![timing_zero; plan.timings.len()],
            motors: vec![0.0; plan.motors.len()],
        };
        sim.node_outputs_and_selects();
        sim.eval_motors();
        Ok(sim)
    }

    /// Simulated time of the current state, s (`steps · dt`).
    pub fn time(&self) -> f64 {
        self.step as f64 * self.st.dt
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// Integration step, s.
    pub fn dt(&self) -> f64 {
        self.st.dt
    }

    /// Node activations `u`, in plan order.
    pub fn node_activations(&self) -> &[f64] {
        &self.u_nodes
    }

    /// Node outputs `f(u)` of the current state.
    pub fn node_outputs(&self) -> &[f64] {
        &self.f_nodes
    }

    /// All field samples, laid out as the plan's `FieldPlan::offset`s say.
    pub fn field_activations(&self) -> &[f64] {
        &self.u_fields
    }

    /// Activation of field `i`.
    pub fn field(&self, i: usize) -> &[f64] {
        let f = &self.st.fields[i];
        &self.u_fields[f.offset..f.offset + f.n]
    }

    /// Peak readouts, metric.
    pub fn readouts(&self) -> &[f64] {
        &self.readouts
    }

    /// Timing systems' states.
    pub fn timings(&self) -> &[TimingState] {
        &self.timings
    }

    /// Sensor values in plan order, after the stale policy.
    pub fn sensors(&self) -> &[f64] {
        &self.sensors
    }

    /// Select values of the current state.
    pub fn selects(&self) -> &[f64] {
        &self.selects
    }

    /// Motor commands of the current state, in plan order.
    pub fn motors(&self) -> &[f64] {
        &self.motors
    }

    /// Every state bit that determines the future (activations, readouts, timing
    /// variables, sensor values and hold counters), for determinism checks.
    pub fn state_bits(&self) -> Vec<u64> {
        let mut v: Vec<u64> = self
            .u_nodes
            .iter()
            .chain(&self.u_fields)
            .chain(&self.readouts)
            .chain(&self.sensors)
            .map(|x| x.to_bits())
            .collect();
        for t in &self.timings {
            v.extend([t.x, t.y, t.x_init, t.omega, t.half_cycle, t.phase].map(f64::to_bits));
            v.push(u64::from(t.oscillating) | (u64::from(t.arrived) << 1));
        }
        v.extend(self.sensor_stale.iter().map(|&s| u64::from(s)));
        v.push(self.step);
        v
    }

    /// Feed this step's raw sensor readings (plan order; `NaN` = no reading).
    ///
    /// A non-finite reading holds the last good value (initially `SensorPlan::init`)
    /// for at most `stale.hold_steps` consecutive steps; one more and the run stops
    /// with [`StepError::StaleSensor`].
    pub fn set_sensors(&mut self, raw: &[f64]) -> Result<(), StepError> {
        for (i, &v) in raw.iter().enumerate().take(self.sensors.len()) {
            if v.is_finite() {
                self.sensors[i] = v;
                self.sensor_stale[i] = 0;
            } else {
                self.sensor_stale[i] += 1;
                let hold = self.st.sensor_hold[i];
                if self.sensor_stale[i] > hold {
                    return Err(StepError::StaleSensor {
                        name: self.st.sensor_names[i].clone(),
                        steps: self.sensor_stale[i],
                        hold,
                        t: self.time(),
                    });
                }
            }
        }
        Ok(())
    }

    /// Value of variable `v` of timing system `i`.
    #[inline]
    pub fn timing_var(&self, i: usize, v: TimingVar) -> f64 {
        let s = &self.timings[i];
        match v {
            TimingVar::X => s.x,
            TimingVar::Y => s.y,
            TimingVar::XInit => s.x_init,
            TimingVar::XTarget => self.timing_seen[i].0,
            TimingVar::XPost => self.timing_seen[i].1,
            TimingVar::HalfCycle => s.half_cycle,
        }
    }

    /// Value of a signal from the derived values of the current state.
    #[inline]
    fn sig(&self, s: Signal) -> f64 {
        match s {
            Signal::Const(c) => c,
            Signal::Sensor(i) => self.sensors[i as usize],
            Signal::NodeOutput(i) => self.f_nodes[i as usize],
            Signal::NodeActivation(i) => self.u_nodes[i as usize],
            Signal::Readout(i) => self.readouts[i as usize],
            Signal::Timing(i, v) => self.timing_var(i as usize, v),
            Signal::Select(i) => self.selects[i as usize],
        }
    }

    /// Node outputs and selects from the current state.
    #[inline(always)]
    fn node_outputs_and_selects(&mut self) {
        let st = &*self.st;
        for (((f, &u), &b), &x0) in self
            .f_nodes
            .iter_mut()
            .zip(&self.u_nodes)
            .zip(&st.node_beta)
            .zip(&st.node_x0)
        {
            *f = 1.0 / (1.0 + math::exp(-b * (u - x0)));
        }
        for i in 0..st.selects.len() {
            let sel = &st.selects[i];
            let (mut num, mut den) = (0.0, 0.0);
            for &(g, v) in &sel.cases {
                let g = self.sig(g);
                num += g * self.sig(v);
                den += g;
            }
            // Gated choice: (Σ g_i v_i + w0·default) / (Σ g_i + w0), w0 = max(0, 1 − Σ g_i).
            let w0 = (1.0 - den).max(0.0);
            num += w0 * self.sig(sel.default);
            den += w0;
            self.selects[i] = num / den;
        }
    }

    fn eval_motors(&mut self) {
        for i in 0..self.motors.len() {
            self.motors[i] = self.sig(self.st.motors[i]);
        }
    }

    /// Value of a homogeneous input: a boost `weight · g(signal)` or a `Near`
    /// input (`InputPlan::near_value`); 0 for a Gaussian (never passed here).
    #[inline(always)]
    fn homogeneous(&self, inp: InputPlan) -> f64 {
        match inp {
            InputPlan::Boost {
                signal,
                weight,
                sigmoid,
            } => {
                let v = self.sig(signal);
                weight * sigmoid.map_or(v, |s| math::sigmoid(s, v))
            }
            InputPlan::Near {
                a,
                b,
                within,
                weight,
            } => InputPlan::near_value(self.sig(a), self.sig(b), within, weight),
            InputPlan::Gauss { .. } => 0.0,
        }
    }

    /// Advance the state by one step of `dt` (see the module doc for the order).
    ///
    /// The step is compiled three times — baseline x86-64, AVX2 and AVX-512 — and
    /// the widest one the CPU supports runs (detected once in [`Simulation::new`];
    /// `DFC_ISA=baseline|avx2|avx512` narrows it, for benchmarks). The arithmetic is
    /// the same in all three (no reassociation; fused multiply-adds only where the
    /// source says `mul_add`, which is correctly rounded in software too), so the
    /// results are bit-identical whichever runs (tested).
    pub fn step(&mut self) -> Result<(), StepError> {
        #[cfg(target_arch = "x86_64")]
        match self.st.isa {
            // SAFETY: `Isa::detect` selected these only if the CPU has the features.
            Isa::Avx512 => return unsafe { self.step_avx512() },
            Isa::Avx2 => return unsafe { self.step_avx2() },
            Isa::Baseline => {}
        }
        self.step_impl()
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma,avx512f")]
    unsafe fn step_avx512(&mut self) -> Result<(), StepError> {
        self.step_impl()
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn step_avx2(&mut self) -> Result<(), StepError> {
        self.step_impl()
    }

    /// Select the instruction set for [`Simulation::step`] (see there); for tests and
    /// benchmarks. A set the CPU lacks falls back to the widest it has.
    pub fn set_isa(&mut self, isa: Isa) {
        let st = Arc::make_mut(&mut self.st);
        st.isa = isa.min(Isa::detect_cpu());
    }

    /// The instruction set in use.
    pub fn isa(&self) -> Isa {
        self.st.isa
    }

    #[inline(always)]
    fn step_impl(&mut self) -> Result<(), StepError> {
        let st = Arc::clone(&self.st);
        let st = &*st;
        let t_new = (self.step + 1) as f64 * st.dt;

        // 1. Derived values. Node outputs and selects were computed at the end of the
        //    last step; sensors may have changed since, so selects are re-evaluated.
        self.node_outputs_and_selects();
        for (k, fs) in st.fields.iter().enumerate() {
            let r = fs.offset..fs.offset + fs.n;
            math::sigmoid_into(
                fs.sigmoid,
                &self.u_fields[r.clone()],
                &mut self.f_fields[r.clone()],
            );
            self.f_sums[k] = math::sum(&self.f_fields[r]);
        }

        // 2. Drifts from the current state.
        let nn = self.u_nodes.len();
        for i in 0..nn {
            self.node_drift[i] = st.node_bias[i] - self.u_nodes[i];
        }
        match &st.node_node {
            NodeNode::Dense(w) => {
                for (i, row) in w.chunks_exact(nn).enumerate() {
                    self.node_drift[i] += math::dot(row, &self.f_nodes);
                }
            }
            NodeNode::Sparse(v) => {
                for &(to, from, w) in v {
                    self.node_drift[to] += w * self.f_nodes[from];
                }
            }
        }
        for &(to, from, w) in &st.field_node {
            self.node_drift[to] += w * self.f_sums[from];
        }
        for &(to, inp) in &st.node_inputs {
            self.node_drift[to] += self.homogeneous(inp);
        }
        for (k, fs) in st.fields.iter().enumerate() {
            let mut h = fs.bias - fs.global * self.f_sums[k];
            for &(from, w) in &fs.node_in {
                h += w * self.f_nodes[from];
            }
            self.field_h[k] = h;
        }
        for (j, &(target, inp)) in st.field_inputs.iter().enumerate() {
            match inp {
                InputPlan::Boost { .. } | InputPlan::Near { .. } => {
                    self.field_h[target] += self.homogeneous(inp);
                }
                InputPlan::Gauss {
                    center,
                    amplitude,
                    sigma,
                    circular,
                    gain,
                } => {
                    self.gauss_amp[j] = amplitude * gain.map_or(1.0, |g| self.sig(g));
                    let c = self.sig(center);
                    let cache = &mut self.gauss[j];
                    if !cache.valid || cache.center_bits != c.to_bits() {
                        let dim = &st.fields[target];
                        // Centre in samples; σ in samples.
                        let (min, step) = st.dims[target];
                        let cs = (c - min) / step;
                        gauss_profile(&mut cache.profile, cs, sigma, circular, dim.n);
                        cache.center_bits = c.to_bits();
                        cache.valid = true;
                    }
                }
            }
        }
        for (r, (field, _, pos)) in st.readouts.iter().enumerate() {
            let fs = &st.fields[*field];
            let f = &self.f_fields[fs.offset..fs.offset + fs.n];
            self.readout_target[r] = (self.f_sums[*field], math::dot(pos, f));
        }
        for (i, tp) in st.timings.iter().enumerate() {
            self.timing_in[i] = TimingInputs {
                c_post: self.sig(tp.c_post),
                c_hopf: self.sig(tp.c_hopf),
                c_up: self.sig(tp.c_up),
                target: self.sig(tp.target),
                current: self.sig(tp.current),
                post: self.sig(tp.post),
                half_cycle: self.sig(tp.half_cycle),
                time_to_impact: self.sig(tp.time_to_impact),
                rule_gate: self.sig(tp.rule_gate),
            };
        }

        // 3. Updates.
        for i in 0..nn {
            let z = if st.node_b[i] != 0.0 {
                normal::one(st.zig, &mut self.rng_nodes[i])
            } else {
                0.0
            };
            self.u_nodes[i] += st.node_a[i] * self.node_drift[i] + st.node_b[i] * z;
        }
        if let Some(i) = math::first_non_finite(&self.u_nodes) {
            return Err(StepError::NonFinite {
                kind: ElementKind::Node,
                name: st.node_names[i].clone(),
                sample: None,
                value: self.u_nodes[i],
                t: t_new,
            });
        }
        for (k, fs) in st.fields.iter().enumerate() {
            self.update_field(st, k, fs);
            let u = &self.u_fields[fs.offset..fs.offset + fs.n];
            if let Some(i) = math::first_non_finite(u) {
                return Err(StepError::NonFinite {
                    kind: ElementKind::Field,
                    name: st.field_names[k].clone(),
                    sample: Some(i),
                    value: u[i],
                    t: t_new,
                });
            }
        }
        for (r, &(_, tau, _)) in st.readouts.iter().enumerate() {
            let (sf, sxf) = self.readout_target[r];
            self.readouts[r] = readout_step(self.readouts[r], sf, sxf, st.dt / tau);
            if !self.readouts[r].is_finite() {
                return Err(StepError::NonFinite {
                    kind: ElementKind::Readout,
                    name: st.readout_names[r].clone(),
                    sample: None,
                    value: self.readouts[r],
                    t: t_new,
                });
            }
        }
        for (i, tp) in st.timings.iter().enumerate() {
            let p: &TimingParams = &tp.params;
            let z = if p.noise != 0.0 {
                let r = &mut self.rng_timings[i];
                [normal::one(st.zig, r), normal::one(st.zig, r)]
            } else {
                [0.0; 2]
            };
            let inp = self.timing_in[i];
            self.timing_seen[i] = (inp.target, inp.post);
            timing::step(p, &mut self.timings[i], &inp, st.dt, z);
            let s = &self.timings[i];
            if let Some((var, v)) = [("x", s.x), ("y", s.y), ("x_init", s.x_init)]
                .into_iter()
                .find(|(_, v)| !v.is_finite())
            {
                return Err(StepError::NonFinite {
                    kind: ElementKind::Timing,
                    name: format!("{}.{var}", st.timing_names[i]),
                    sample: None,
                    value: v,
                    t: t_new,
                });
            }
        }
        self.step += 1;

        // 4. Motors from the new state.
        self.node_outputs_and_selects();
        self.eval_motors();
        Ok(())
    }

    /// Form field `k`'s drift from the outputs of step 1 and apply it.
    #[inline(always)]
    fn update_field(&mut self, st: &Static, k: usize, fs: &FieldStatic) {
        let n = fs.n;
        let r = fs.offset..fs.offset + n;
        let acc = &mut self.field_acc[..n];
        match &mut self.convs[k] {
            Some(c) => acc.copy_from_slice(c.apply(&self.f_fields[r.clone()])),
            None => acc.fill(0.0),
        }
        for &j in &fs.inputs {
            if let InputPlan::Gauss { .. } = st.field_inputs[j].1 {
                let amp = self.gauss_amp[j];
                for (a, &p) in acc.iter_mut().zip(&self.gauss[j].profile) {
                    *a += amp * p;
                }
            }
        }
        for &j in &fs.field_in {
            let ff = &st.field_field[j];
            let src = &st.fields[ff.from];
            let f = &self.f_fields[src.offset..src.offset + src.n];
            let w = ff.weight;
            match &ff.table {
                None => {
                    for (a, &v) in acc.iter_mut().zip(f) {
                        *a += w * v;
                    }
                }
                Some(tab) => {
                    for (a, &(i0, i1, w0, w1)) in acc.iter_mut().zip(tab) {
                        *a += w * (w0 * f[i0] + w1 * f[i1]);
                    }
                }
            }
        }
        let (a, b, h) = (fs.a, fs.b, self.field_h[k]);
        let u = &mut self.u_fields[r];
        if b != 0.0 {
            let z = &mut self.noise[..n];
            normal::fill(st.zig, &mut self.rng_fields[k], &mut self.noise_bits, z);
            for ((u, &d), &z) in u.iter_mut().zip(acc.iter()).zip(z.iter()) {
                *u += a * (h - *u + d) + b * z;
            }
        } else {
            for (u, &d) in u.iter_mut().zip(acc.iter()) {
                *u += a * (h - *u + d);
            }
        }
    }
}

/// One step of eq. 3.10 by its exact solution for frozen `f` (see the module doc):
/// `rate = dt/τ`, `sf = Σ f`, `sxf = Σ x_i f_i`.
pub fn readout_step(x: f64, sf: f64, sxf: f64, rate: f64) -> f64 {
    if sf < 1e-9 {
        return x;
    }
    let x_inf = sxf / sf;
    x_inf + (x - x_inf) * (-rate * sf).exp()
}

/// Unit Gaussian `exp(−d²/2σ²)` over `n` samples around `c` (samples); circular
/// fields use the distance round the ring, `min(|i − c| mod n, n − …)`. The fast
/// [`math::exp`] clamps at −700, so far tails are `e^−700 ≈ 1e−304` instead of 0.
#[inline(always)]
fn gauss_profile(out: &mut [f64], c: f64, sigma: f64, circular: bool, n: usize) {
    let k = -0.5 / (sigma * sigma);
    let nf = n as f64;
    for (i, o) in out.iter_mut().enumerate().take(n) {
        let mut d = (i as f64 - c).abs();
        if circular {
            d = d.rem_euclid(nf);
            d = d.min(nf - d);
        }
        *o = math::exp(k * d * d);
    }
}
