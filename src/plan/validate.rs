//! [`Plan::validate`]: every index and table size a hand-built plan could get
//! wrong, checked once so that the runtime's hot loops index without checks.
//!
//! The compiler never produces an invalid plan (its checker proves what lowering
//! needs); this guards plans built by hand, in tests or by other tools. Every
//! table is destructured field by field and every [`Signal`] matched without a
//! wildcard, so a new field or signal kind does not compile until it is checked
//! here.

use super::*;

/// A plan the runtime cannot execute (an index out of range, a select reading a
/// later select, a Gaussian input on a node, ...).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid plan: {0}")]
pub struct PlanError(pub String);

fn err<T>(msg: String) -> Result<T, PlanError> {
    Err(PlanError(msg))
}

impl Plan {
    /// Check every id against its table, every table against the state layout,
    /// and the order of selects (each reads only earlier ones).
    pub fn validate(&self) -> Result<(), PlanError> {
        let Plan {
            name: _,
            dt,
            nodes,
            fields,
            field_len,
            node_inputs,
            field_inputs,
            couplings,
            readouts,
            timings,
            selects,
            sensors: _,
            motors,
            sources: _,
        } = self;
        if !(dt.is_finite() && *dt > 0.0) {
            return err(format!("dt must be positive, got {dt}"));
        }
        for (i, f) in fields.iter().enumerate() {
            let FieldPlan {
                name,
                offset,
                dim,
                dyn_: _,
                kernel,
                u0: _,
            } = f;
            if dim.samples < 2 || offset + dim.samples > *field_len {
                return err(format!(
                    "field `{name}` spans samples {offset}..{} of a state of {field_len}",
                    offset + dim.samples
                ));
            }
            if let Some(k) = kernel
                && k.taps.len() % 2 != 1
            {
                return err(format!(
                    "field {i} `{name}` has an even number of kernel taps"
                ));
            }
        }
        let taus = nodes
            .iter()
            .map(|n| (&n.name, n.dyn_.tau))
            .chain(fields.iter().map(|f| (&f.name, f.dyn_.tau)))
            .chain(readouts.iter().map(|r| (&r.name, r.tau)));
        for (name, tau) in taus {
            if !(tau.is_finite() && tau > 0.0) {
                return err(format!("`{name}` has τ = {tau}"));
            }
        }
        let Couplings {
            node_node,
            node_field,
            field_node,
            field_field,
        } = couplings;
        let node = |i: NodeId, what: &str| self.check_node(i, what);
        let field = |i: FieldId, what: &str| self.check_field(i, what);
        for c in node_node {
            node(c.from, "node→node coupling")?;
            node(c.to, "node→node coupling")?;
        }
        for c in node_field {
            node(c.from, "node→field coupling")?;
            field(c.to, "node→field coupling")?;
        }
        for c in field_node {
            field(c.from, "field→node coupling")?;
            node(c.to, "field→node coupling")?;
        }
        for (k, c) in field_field.iter().enumerate() {
            self.check_field_coupling(k, c)?;
        }
        let limit = selects.len();
        for ti in node_inputs {
            node(ti.target, "node input")?;
            if let InputPlan::Gauss { .. } = ti.input {
                return err(format!(
                    "node `{}` has a Gaussian input (fields only)",
                    nodes[ti.target.index()].name
                ));
            }
            for s in ti.input.signals() {
                self.check_signal(s, limit, "node input")?;
            }
        }
        for ti in field_inputs {
            field(ti.target, "field input")?;
            for s in ti.input.signals() {
                self.check_signal(s, limit, "field input")?;
            }
        }
        for (i, sel) in selects.iter().enumerate() {
            let what = format!("select `{}`", sel.name);
            for &(g, v) in &sel.cases {
                self.check_signal(g, i, &what)?;
                self.check_signal(v, i, &what)?;
            }
            self.check_signal(sel.default, i, &what)?;
        }
        for t in timings {
            let what = format!("timing system `{}`", t.name);
            for &s in t.reads.each() {
                self.check_signal(s, limit, &what)?;
            }
        }
        for m in motors {
            self.check_signal(m.source, limit, &format!("motor `{}`", m.name))?;
        }
        for r in readouts {
            field(r.field, &format!("readout `{}`", r.name))?;
        }
        Ok(())
    }

    fn check_node(&self, i: NodeId, what: &str) -> Result<(), PlanError> {
        if i.index() < self.nodes.len() {
            Ok(())
        } else {
            err(format!(
                "{what} names {i}, but the plan has {} nodes",
                self.nodes.len()
            ))
        }
    }

    fn check_field(&self, i: FieldId, what: &str) -> Result<(), PlanError> {
        if i.index() < self.fields.len() {
            Ok(())
        } else {
            err(format!(
                "{what} names {i}, but the plan has {} fields",
                self.fields.len()
            ))
        }
    }

    /// A signal read by an element that is evaluated when selects `0..selects`
    /// already have their values.
    fn check_signal(&self, s: Signal, selects: usize, what: &str) -> Result<(), PlanError> {
        let (kind, index, len) = match s {
            Signal::Const(_) => return Ok(()),
            Signal::Sensor(i) => ("sensor", i.index(), self.sensors.len()),
            Signal::NodeOutput(i) | Signal::NodeActivation(i) => {
                ("node", i.index(), self.nodes.len())
            }
            Signal::Readout(i) => ("readout", i.index(), self.readouts.len()),
            Signal::Timing(i, _) => ("timing system", i.index(), self.timings.len()),
            Signal::Select(i) if i.index() >= selects => {
                return err(format!(
                    "{what} reads {i}, which is not evaluated before it (selects available: {selects})"
                ));
            }
            Signal::Select(_) => return Ok(()),
        };
        if index < len {
            Ok(())
        } else {
            err(format!(
                "{what} reads {kind} {index} but the plan has {len}"
            ))
        }
    }

    fn check_field_coupling(&self, k: usize, c: &FieldCoupling) -> Result<(), PlanError> {
        let FieldCoupling {
            from,
            to,
            weight: _,
            resample,
        } = c;
        self.check_field(*from, "field→field coupling")?;
        self.check_field(*to, "field→field coupling")?;
        let (src, dst) = (&self.fields[from.index()], &self.fields[to.index()]);
        let (n_src, n_dst) = (src.dim.samples, dst.dim.samples);
        match resample {
            None if n_src != n_dst => err(format!(
                "field→field coupling `{}` → `{}` has no resampling but {n_src} ≠ {n_dst} samples",
                src.name, dst.name
            )),
            None => Ok(()),
            Some(tab) if tab.len() != n_dst => err(format!(
                "field→field coupling {k}: resample table has {} entries for {n_dst} samples",
                tab.len()
            )),
            Some(tab) => {
                for &(i0, frac) in tab.iter().flatten() {
                    if !(i0 < n_src && (i0 + 1 < n_src || frac == 0.0)) {
                        return err(format!(
                            "field→field coupling {k}: resample index {i0} (frac {frac}) outside {n_src} samples"
                        ));
                    }
                }
                Ok(())
            }
        }
    }
}
