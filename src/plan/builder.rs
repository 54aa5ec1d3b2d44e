//! [`PlanBuilder`]: plans built by hand (tests, benchmarks, other tools) without
//! writing every table out: ids come back from each call, field offsets and the
//! field state length are computed, initial activations default to the resting
//! level.

use super::*;

/// Builds a [`Plan`] element by element. [`PlanBuilder::finish`] does not
/// validate (so a test can build a broken plan on purpose); the runtime
/// validates every plan it is given ([`Plan::validate`]).
#[derive(Debug, Clone, Default)]
pub struct PlanBuilder {
    plan: Plan,
}

impl Plan {
    /// Start a plan named `name` with step `dt` (s).
    pub fn builder(name: &str, dt: f64) -> PlanBuilder {
        PlanBuilder {
            plan: Plan {
                name: name.to_owned(),
                dt,
                ..Plan::default()
            },
        }
    }
}

impl Dynamics {
    /// Dynamics with relaxation time `tau`, resting level `h` (the bias), sigmoid
    /// steepness `beta` at 0 and noise `noise`.
    pub fn new(tau: f64, h: f64, beta: f64, noise: f64) -> Self {
        Self {
            tau,
            bias: h,
            sigmoid: Sigmoid { beta, x0: 0.0 },
            noise,
        }
    }
}

impl DimPlan {
    /// A dimension `name` of `samples` samples from `min` to `max` in `unit`.
    pub fn new(name: &str, min: f64, max: f64, samples: usize, unit: &str) -> Self {
        Self {
            name: name.to_owned(),
            min,
            max,
            samples,
            unit: unit.to_owned(),
        }
    }
}

impl PlanBuilder {
    /// A node starting at its resting level.
    pub fn node(&mut self, name: &str, dyn_: Dynamics) -> NodeId {
        self.plan.nodes.push(NodePlan {
            name: name.to_owned(),
            dyn_,
            u0: dyn_.bias,
        });
        NodeId::new(self.plan.nodes.len() - 1)
    }

    /// A field over `dim`, laid out after the fields before it, starting at its
    /// resting level.
    pub fn field(
        &mut self,
        name: &str,
        dim: DimPlan,
        dyn_: Dynamics,
        kernel: Option<KernelPlan>,
    ) -> FieldId {
        self.field_over(name, vec![dim], dyn_, kernel)
    }

    /// A field over `axes` (row-major, the last axis fastest), laid out after the
    /// fields before it, starting at its resting level.
    pub fn field_over(
        &mut self,
        name: &str,
        axes: Vec<DimPlan>,
        dyn_: Dynamics,
        kernel: Option<KernelPlan>,
    ) -> FieldId {
        let offset = self.plan.field_len;
        self.plan.field_len += axes.iter().map(|d| d.samples).product::<usize>();
        self.plan.fields.push(FieldPlan {
            name: name.to_owned(),
            offset,
            axes,
            dyn_,
            kernel,
            u0: dyn_.bias,
        });
        FieldId::new(self.plan.fields.len() - 1)
    }

    /// A sensor port with its value before the first reading and its hold policy.
    pub fn sensor(&mut self, name: &str, unit: &str, init: f64, hold_steps: u32) -> SensorId {
        self.plan.sensors.push(SensorPlan {
            name: name.to_owned(),
            unit: unit.to_owned(),
            stale: StalePolicy { hold_steps },
            init,
        });
        SensorId::new(self.plan.sensors.len() - 1)
    }

    /// A motor port driven by `source`.
    pub fn motor(&mut self, name: &str, unit: &str, source: Signal) -> MotorId {
        self.plan.motors.push(MotorPlan {
            name: name.to_owned(),
            unit: unit.to_owned(),
            source,
        });
        MotorId::new(self.plan.motors.len() - 1)
    }

    /// A peak readout of `field` (eq. 3.10).
    pub fn readout(&mut self, name: &str, field: FieldId, tau: f64, init: f64) -> ReadoutId {
        self.readout_along(name, field, 0, tau, init)
    }

    /// A peak readout of `field` along its axis `axis` (eq. 3.10 per axis).
    pub fn readout_along(
        &mut self,
        name: &str,
        field: FieldId,
        axis: usize,
        tau: f64,
        init: f64,
    ) -> ReadoutId {
        self.plan.readouts.push(ReadoutPlan {
            name: name.to_owned(),
            field,
            axis,
            tau,
            init,
        });
        ReadoutId::new(self.plan.readouts.len() - 1)
    }

    /// A timing system.
    pub fn timing(&mut self, t: TimingPlan) -> TimingId {
        self.plan.timings.push(t);
        TimingId::new(self.plan.timings.len() - 1)
    }

    /// A select, evaluated after those added before it.
    pub fn select(
        &mut self,
        name: &str,
        cases: Vec<(Signal, Signal)>,
        default: Signal,
    ) -> SelectId {
        self.plan.selects.push(SelectPlan {
            name: name.to_owned(),
            cases,
            default,
        });
        SelectId::new(self.plan.selects.len() - 1)
    }

    /// An input to a node.
    pub fn node_input(&mut self, target: NodeId, input: InputPlan) -> &mut Self {
        self.plan.node_inputs.push(TargetedInput { target, input });
        self
    }

    /// An input to a field.
    pub fn field_input(&mut self, target: FieldId, input: InputPlan) -> &mut Self {
        self.plan.field_inputs.push(TargetedInput { target, input });
        self
    }

    /// A node→node coupling (`from == to`: self-excitation).
    pub fn node_node(&mut self, from: NodeId, to: NodeId, weight: f64) -> &mut Self {
        let c = Coupling { from, to, weight };
        self.plan.couplings.node_node.push(c);
        self
    }

    /// A node→field coupling (a homogeneous boost).
    pub fn node_field(&mut self, from: NodeId, to: FieldId, weight: f64) -> &mut Self {
        let c = Coupling { from, to, weight };
        self.plan.couplings.node_field.push(c);
        self
    }

    /// A field→node coupling (a peak detector).
    pub fn field_node(&mut self, from: FieldId, to: NodeId, weight: f64) -> &mut Self {
        let c = Coupling { from, to, weight };
        self.plan.couplings.field_node.push(c);
        self
    }

    /// A field→field coupling; `resample` as in [`FieldCoupling::resample`].
    pub fn field_field(
        &mut self,
        from: FieldId,
        to: FieldId,
        weight: f64,
        resample: Option<Vec<Option<(usize, f64)>>>,
    ) -> &mut Self {
        self.plan.couplings.field_field.push(FieldCoupling {
            from,
            to,
            weight,
            resample,
        });
        self
    }

    /// A projection between fields of different axes (see [`Projection`]).
    pub fn projection(
        &mut self,
        from: FieldId,
        to: FieldId,
        weight: f64,
        axes: Vec<Option<ProjectedAxis>>,
        contract: Contract,
    ) -> &mut Self {
        self.plan.couplings.projections.push(Projection {
            from,
            to,
            weight,
            axes,
            contract,
        });
        self
    }

    /// The plan so far, to adjust by hand.
    pub fn plan_mut(&mut self) -> &mut Plan {
        &mut self.plan
    }

    /// The plan (not validated: see [`PlanBuilder`]).
    pub fn finish(self) -> Plan {
        self.plan
    }
}
