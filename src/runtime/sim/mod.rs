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
//! Files: `build.rs` (the plan's tables laid out for the hot loops), `step.rs`
//! (the step itself), `isa.rs` (the instruction sets it is compiled for),
//! `carry.rs` (state carried over to the simulation of a re-lowered plan).
//!
//! Noise: one `normal::Stream` (eight xoshiro256++ lanes and a side generator)
//! per node, field and timing system, all keyed by the run's seed, stream number
//! `kind << 32 | index` (kind 1 nodes, 2 fields, 3 timing), kept in the
//! [`Simulation`] so a clone is a snapshot. Draws are taken only for
//! elements with non-zero noise, in sample order. Same binary, plan, seed and sensor
//! values: the same bits.
//!
//! No allocation happens inside [`Simulation::step`]: every buffer (convolution
//! pads and FFT scratch included) is sized in [`Simulation::new`].

mod build;
mod carry;
mod isa;
mod project;
mod step;

use std::sync::Arc;

pub use carry::Carried;
pub use isa::Isa;

use super::conv::{Conv, ConvNd};
use super::normal;
use super::timing::{TimingInputs, TimingState};
use crate::plan::{
    ElementKind, FieldId, InputPlan, NodeId, ReadoutId, SelectPlan, Sigmoid, Signal, TimingId,
    TimingPlan, TimingVar,
};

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
    /// An array sensor delivered a pattern of another length than its grid's.
    #[error(
        "array sensor `{name}` delivered {got} values at step {step} (t = {t} s); its grid has {expected}"
    )]
    PatternLength {
        /// Port name.
        name: String,
        /// Values delivered.
        got: usize,
        /// The grid's sample count.
        expected: usize,
        /// The step about to be taken.
        step: u64,
        /// Simulated time, s.
        t: f64,
    },
    /// An array sensor delivered a value that is NaN or infinite.
    #[error(
        "array sensor `{name}` delivered {value} at sample {sample} at step {step} (t = {t} s); a pattern must be finite everywhere"
    )]
    PatternNonFinite {
        /// Port name.
        name: String,
        /// The first bad sample (row-major).
        sample: usize,
        /// Its value.
        value: f64,
        /// The step about to be taken.
        step: u64,
        /// Simulated time, s.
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
    /// Indices into `Simulation::projs` with this field as target.
    proj_in: Vec<usize>,
    /// Indices into `Simulation::pattern_projs` with this field as target.
    pattern_in: Vec<usize>,
}

/// A field's lateral convolution: 1-D, or separable over several axes.
#[derive(Debug, Clone)]
enum Lateral {
    One(Conv),
    Many(ConvNd),
}

impl Lateral {
    #[inline(always)]
    fn apply(&mut self, f: &[f64]) -> &[f64] {
        match self {
            Lateral::One(c) => c.apply(f),
            Lateral::Many(c) => c.apply(f),
        }
    }
}

#[derive(Debug, Clone)]
struct FieldField {
    from: usize,
    weight: f64,
    /// `None`: same sampling. Otherwise `(i0, i1, w0, w1)` per target sample.
    table: Option<Vec<(usize, usize, f64, f64)>>,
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
    array_names: Vec<String>,
    /// `(weight, gain)` of each pattern input.
    patterns: Vec<(f64, Option<Signal>)>,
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
    /// `(min, step, samples)` of each axis, per field.
    dims: Vec<Vec<(f64, f64, usize)>>,
    field_inputs: Vec<(usize, InputPlan)>,
    field_field: Vec<FieldField>,
    /// `(field, tau, positions)`.
    readouts: Vec<(usize, f64, Vec<f64>)>,
    timings: Vec<TimingPlan>,
    selects: Vec<SelectPlan>,
    sensor_hold: Vec<u32>,
    motors: Vec<Signal>,
}

/// Cached unit profile of one Gaussian field input, recomputed when its centre moves.
#[derive(Debug, Clone)]
struct GaussCache {
    center_bits: u64,
    valid: bool,
    profile: Vec<f64>,
    /// Inputs over several axes: each axis's centre bits and profile (empty for
    /// an axis without a centre).
    axis_bits: [u64; crate::plan::MAX_AXES],
    axis_profiles: Vec<Vec<f64>>,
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
    /// The last pattern of each array sensor (plan order).
    arrays: Vec<Vec<f64>>,
    /// `weight · gain` of each pattern input this step.
    pattern_gain: Vec<f64>,
    pattern_projs: Vec<project::Proj>,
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
    convs: Vec<Option<Lateral>>,
    projs: Vec<project::Proj>,
    readout_target: Vec<(f64, f64)>,
    timing_in: Vec<TimingInputs>,
    motors: Vec<f64>,
}

impl Simulation {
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

    /// Activation of field `id` (row-major over its axes, the last fastest).
    pub fn field(&self, id: FieldId) -> &[f64] {
        let f = &self.st.fields[id.index()];
        &self.u_fields[f.offset..f.offset + f.n]
    }

    /// Activation `u` of node `id`.
    pub fn node(&self, id: NodeId) -> f64 {
        self.u_nodes[id.index()]
    }

    /// Readout `id`'s peak position, metric (NaN while there is no peak).
    pub fn readout(&self, id: ReadoutId) -> f64 {
        self.readouts[id.index()]
    }

    /// Timing system `id`'s state.
    pub fn timing(&self, id: TimingId) -> &TimingState {
        &self.timings[id.index()]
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
            .chain(self.arrays.iter().flatten())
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

    /// The last pattern of array sensor `i` (plan order, row-major over its grid).
    pub fn array(&self, i: crate::plan::ArrayId) -> &[f64] {
        &self.arrays[i.index()]
    }

    /// Feed this step's pattern of array sensor `i` (plan order): copied into
    /// the simulation's own buffer. A pattern of the wrong length or with a
    /// value that is not finite stops the run, naming the port and the step
    /// (a pattern has no "no reading": a camera frame with holes is a fault).
    pub fn set_array(&mut self, i: usize, pattern: &[f64]) -> Result<(), StepError> {
        let buf = &mut self.arrays[i];
        if pattern.len() != buf.len() {
            return Err(StepError::PatternLength {
                name: self.st.array_names[i].clone(),
                got: pattern.len(),
                expected: buf.len(),
                step: self.step,
                t: self.time(),
            });
        }
        if let Some(k) = super::math::first_non_finite(pattern) {
            return Err(StepError::PatternNonFinite {
                name: self.st.array_names[i].clone(),
                sample: k,
                value: pattern[k],
                step: self.step,
                t: self.time(),
            });
        }
        buf.copy_from_slice(pattern);
        Ok(())
    }

    /// Value of variable `v` of timing system `i`.
    #[inline]
    pub fn timing_var(&self, i: TimingId, v: TimingVar) -> f64 {
        let i = i.index();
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
}
