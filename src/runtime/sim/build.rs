//! Building a simulation: the plan's tables laid out for the hot loops (structure
//! of arrays, dense or sparse node couplings, per-field input lists, resampling
//! tables), the state at `t = 0`, one noise stream per element and every scratch
//! buffer, so that a step never allocates.

use std::sync::Arc;

use super::project::Proj;
use super::{FieldField, FieldStatic, GaussCache, Isa, Lateral, NodeNode, Simulation, Static};
use crate::plan::{InputPlan, MAX_AXES, Plan, PlanError};
use crate::runtime::conv::{self, Conv, ConvNd};
use crate::runtime::normal;
use crate::runtime::timing::TimingState;

/// Noise stream of element `index` of `kind` (1 nodes, 2 fields, 3 timing).
fn stream(kind: u64, index: usize) -> u64 {
    (kind << 32) | index as u64
}

impl Simulation {
    /// Build the state of `plan` at `t = 0` with noise keyed by `seed`.
    pub fn new(plan: &Plan, seed: u64) -> Result<Self, PlanError> {
        plan.validate()?;
        let dt = plan.dt;
        let nn = plan.nodes.len();
        let nf = plan.fields.len();
        let ns = plan.selects.len();
        let cp = &plan.couplings;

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
                w[c.to.index() * nn + c.from.index()] += c.weight;
            }
            NodeNode::Dense(w)
        } else {
            let mut v: Vec<_> = cp
                .node_node
                .iter()
                .map(|c| (c.to.index(), c.from.index(), c.weight))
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
                n: f.len(),
                a: dt / f.dyn_.tau,
                b: sq / f.dyn_.tau * f.dyn_.noise,
                bias: f.dyn_.bias,
                sigmoid: f.dyn_.sigmoid,
                global: f.kernel.as_ref().map_or(0.0, |k| k.global),
                inputs: Vec::new(),
                node_in: Vec::new(),
                field_in: Vec::new(),
                proj_in: Vec::new(),
                pattern_in: Vec::new(),
            })
            .collect();
        let field_inputs: Vec<(usize, InputPlan)> = plan
            .field_inputs
            .iter()
            .map(|ti| (ti.target.index(), ti.input))
            .collect();
        for (k, (t, _)) in field_inputs.iter().enumerate() {
            fields[*t].inputs.push(k);
        }
        for c in &cp.node_field {
            fields[c.to.index()]
                .node_in
                .push((c.from.index(), c.weight));
        }
        let mut field_field = Vec::new();
        for c in &cp.field_field {
            // Validated: indices in range, tables of the target's length.
            let (from, to) = (c.from.index(), c.to.index());
            let n_src = plan.fields[from].axes[0].samples;
            let table = c.resample.as_ref().map(|tab| {
                tab.iter()
                    .map(|e| match *e {
                        None => (0, 0, 0.0, 0.0),
                        Some((i0, frac)) => (i0, (i0 + 1).min(n_src - 1), 1.0 - frac, frac),
                    })
                    .collect()
            });
            fields[to].field_in.push(field_field.len());
            field_field.push(FieldField {
                from,
                weight: c.weight,
                table,
            });
        }
        let mut projs = Vec::new();
        for p in &cp.projections {
            let (src, dst) = (&plan.fields[p.from.index()], &plan.fields[p.to.index()]);
            fields[p.to.index()].proj_in.push(projs.len());
            projs.push(Proj::new(
                p.from.index(),
                p.weight,
                p.contract,
                &p.axes,
                &src.shape(),
                &dst.shape(),
            ));
        }
        // Array sensors' patterns: projections whose source is the pattern.
        let mut pattern_projs = Vec::new();
        let mut patterns = Vec::new();
        for p in &plan.pattern_inputs {
            let (src, dst) = (&plan.arrays[p.sensor.index()], &plan.fields[p.to.index()]);
            fields[p.to.index()].pattern_in.push(pattern_projs.len());
            pattern_projs.push(Proj::new(
                p.sensor.index(),
                1.0,
                p.contract,
                &p.axes,
                &src.shape(),
                &dst.shape(),
            ));
            patterns.push((p.weight, p.gain));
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
            array_names: plan.arrays.iter().map(|a| a.name.clone()).collect(),
            patterns,
            node_a,
            node_b,
            node_bias,
            node_beta,
            node_x0,
            node_node,
            field_node: cp
                .field_node
                .iter()
                .map(|c| (c.to.index(), c.from.index(), c.weight))
                .collect(),
            node_inputs: plan
                .node_inputs
                .iter()
                .map(|ti| (ti.target.index(), ti.input))
                .collect(),
            fields,
            dims: plan
                .fields
                .iter()
                .map(|f| {
                    f.axes
                        .iter()
                        .map(|d| (d.min, d.step(), d.samples))
                        .collect()
                })
                .collect(),
            field_inputs,
            field_field,
            readouts: plan
                .readouts
                .iter()
                .map(|r| {
                    // Position along the read axis of every sample (row-major).
                    let f = &plan.fields[r.field.index()];
                    let d = &f.axes[r.axis];
                    let inner: usize = f.axes[r.axis + 1..].iter().map(|d| d.samples).product();
                    (
                        r.field.index(),
                        r.tau,
                        (0..f.len())
                            .map(|s| d.position((s / inner) % d.samples))
                            .collect(),
                    )
                })
                .collect(),
            timings: plan.timings.clone(),
            selects: plan.selects.clone(),
            sensor_hold: plan.sensors.iter().map(|s| s.stale.hold_steps).collect(),
            motors: plan.motors.iter().map(|m| m.source).collect(),
        };

        let rng = |kind: u64, i: usize| normal::Stream::new(seed, stream(kind, i));
        let mut u_fields = vec![0.0; plan.field_len];
        for f in &plan.fields {
            u_fields[f.offset..f.offset + f.len()].fill(f.u0);
        }
        let max_n = plan.fields.iter().map(|f| f.len()).max().unwrap_or(0);
        let gauss = plan
            .field_inputs
            .iter()
            .map(|ti| {
                let f = &plan.fields[ti.target.index()];
                let (profile, axis_profiles) = match ti.input {
                    InputPlan::Gauss { .. } => (vec![0.0; f.len()], Vec::new()),
                    InputPlan::GaussAxes { axes, .. } => (
                        vec![0.0; f.len()],
                        f.axes
                            .iter()
                            .zip(axes)
                            .map(|(d, a)| a.map_or(Vec::new(), |_| vec![0.0; d.samples]))
                            .collect(),
                    ),
                    InputPlan::Boost { .. } | InputPlan::Near { .. } | InputPlan::Window { .. } => {
                        (Vec::new(), Vec::new())
                    }
                };
                GaussCache {
                    center_bits: 0,
                    valid: false,
                    profile,
                    axis_bits: [0; MAX_AXES],
                    axis_profiles,
                }
            })
            .collect();
        let convs = plan
            .fields
            .iter()
            .map(|f| {
                f.kernel.as_ref().map(|k| match k.axes.as_slice() {
                    [a] => {
                        let n = f.axes[0].samples;
                        let method = k
                            .method
                            .unwrap_or_else(|| conv::choose_method(n, a.taps.len()));
                        Lateral::One(Conv::new(&a.taps, n, a.boundary, method))
                    }
                    axes => {
                        let ks: Vec<_> = axes
                            .iter()
                            .map(|a| (a.taps.as_slice(), a.boundary))
                            .collect();
                        Lateral::Many(ConvNd::new(&f.shape(), &ks, k.method))
                    }
                })
            })
            .collect();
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
            arrays: plan.arrays.iter().map(|a| vec![0.0; a.len()]).collect(),
            pattern_gain: vec![0.0; plan.pattern_inputs.len()],
            pattern_projs,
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
            projs,
            readout_target: vec![(0.0, 0.0); plan.readouts.len()],
            timing_in: plan.timings.iter().map(|t| t.reads.map(|_| 0.0)).collect(),
            motors: vec![0.0; plan.motors.len()],
        };
        sim.node_outputs_and_selects();
        sim.eval_motors();
        Ok(sim)
    }
}
