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
/// later select, a Gaussian input on a node, ...): what kind of fault, and the
/// sentence that names the element.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid plan: {message}")]
pub struct PlanError {
    /// What kind of fault.
    pub kind: PlanErrorKind,
    /// What is wrong, naming the element.
    pub message: String,
}

/// What kind of fault a [`PlanError`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum PlanErrorKind {
    /// A number out of its range (`dt`, a time constant).
    Parameter,
    /// Axes, samples or kernel taps that do not fit together.
    Shape,
    /// Fields that do not lie back to back in the state, or a state length that
    /// is not theirs.
    Layout,
    /// An id beyond its table.
    Index,
    /// A select that reads one evaluated after it.
    Order,
    /// An input the element cannot take (a Gaussian on a node, a centre on an axis
    /// the field lacks).
    Input,
    /// A coupling or projection whose ends do not fit.
    Coupling,
}

fn err<T>(kind: PlanErrorKind, message: String) -> Result<T, PlanError> {
    Err(PlanError { kind, message })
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
            arrays,
            pattern_inputs,
            motors,
            sources: _,
        } = self;
        if !(dt.is_finite() && *dt > 0.0) {
            return err(
                PlanErrorKind::Parameter,
                format!("dt must be positive, got {dt}"),
            );
        }
        // Fields are laid out back to back in order: each starts where the one
        // before it ends, and the last ends at `field_len`.
        let mut end = 0;
        for (i, f) in fields.iter().enumerate() {
            let FieldPlan {
                name,
                offset,
                axes,
                dyn_: _,
                kernel,
                u0: _,
            } = f;
            if axes.is_empty() || axes.len() > MAX_AXES {
                return err(
                    PlanErrorKind::Shape,
                    format!("field `{name}` has {} axes (1 to {MAX_AXES})", axes.len()),
                );
            }
            if let Some(d) = axes.iter().find(|d| d.samples < 2) {
                return err(
                    PlanErrorKind::Shape,
                    format!(
                        "field `{name}`: axis `{}` has {} samples (at least 2)",
                        d.name, d.samples
                    ),
                );
            }
            let len = f.len();
            if *offset != end || offset + len > *field_len {
                return err(
                    PlanErrorKind::Layout,
                    format!(
                        "field `{name}` spans samples {offset}..{} of a state of {field_len}; fields lie back to back, so it must start at {end}",
                        offset + len
                    ),
                );
            }
            end = offset + len;
            if let Some(k) = kernel {
                if k.axes.len() != axes.len() {
                    return err(
                        PlanErrorKind::Shape,
                        format!(
                            "field {i} `{name}` has {} axes but its kernel {}",
                            axes.len(),
                            k.axes.len()
                        ),
                    );
                }
                if k.axes.iter().any(|a| a.taps.len() % 2 != 1) {
                    return err(
                        PlanErrorKind::Shape,
                        format!("field {i} `{name}` has an even number of kernel taps"),
                    );
                }
            }
        }
        if end != *field_len {
            return err(
                PlanErrorKind::Layout,
                format!("the fields span {end} samples but field_len is {field_len}"),
            );
        }
        let taus = nodes
            .iter()
            .map(|n| (&n.name, n.dyn_.tau))
            .chain(fields.iter().map(|f| (&f.name, f.dyn_.tau)))
            .chain(readouts.iter().map(|r| (&r.name, r.tau)));
        for (name, tau) in taus {
            if !(tau.is_finite() && tau > 0.0) {
                return err(PlanErrorKind::Parameter, format!("`{name}` has τ = {tau}"));
            }
        }
        let Couplings {
            node_node,
            node_field,
            field_node,
            field_field,
            projections,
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
        for (k, p) in projections.iter().enumerate() {
            self.check_projection(k, p)?;
        }
        let limit = selects.len();
        for ti in node_inputs {
            node(ti.target, "node input")?;
            if let InputPlan::Gauss { .. } | InputPlan::GaussAxes { .. } = ti.input {
                return err(
                    PlanErrorKind::Input,
                    format!(
                        "node `{}` has a Gaussian input (fields only)",
                        nodes[ti.target.index()].name
                    ),
                );
            }
            for s in ti.input.signals() {
                self.check_signal(s, limit, "node input")?;
            }
        }
        for ti in field_inputs {
            field(ti.target, "field input")?;
            let f = &fields[ti.target.index()];
            match ti.input {
                InputPlan::Gauss { .. } if f.axes.len() != 1 => {
                    return err(
                        PlanErrorKind::Input,
                        format!(
                            "field `{}` has {} axes; a one-axis Gaussian input needs one (use GaussAxes)",
                            f.name,
                            f.axes.len()
                        ),
                    );
                }
                InputPlan::GaussAxes { axes, .. }
                    if axes.iter().skip(f.axes.len()).any(Option::is_some) =>
                {
                    return err(
                        PlanErrorKind::Input,
                        format!(
                            "a Gaussian input to `{}` has a centre on an axis beyond its {}",
                            f.name,
                            f.axes.len()
                        ),
                    );
                }
                _ => {}
            }
            for s in ti.input.signals() {
                self.check_signal(s, limit, "field input")?;
            }
        }
        for (k, p) in pattern_inputs.iter().enumerate() {
            self.check_pattern(k, p, limit)?;
        }
        for a in arrays {
            for d in &a.axes {
                if d.samples < 2 || d.min.partial_cmp(&d.max) != Some(std::cmp::Ordering::Less) {
                    return err(
                        PlanErrorKind::Shape,
                        format!(
                            "array sensor `{}`: axis `{}` has {} samples over [{}, {}] (needs ≥ 2 over a non-empty range)",
                            a.name, d.name, d.samples, d.min, d.max
                        ),
                    );
                }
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
            let f = &fields[r.field.index()];
            if r.axis >= f.axes.len() {
                return err(
                    PlanErrorKind::Shape,
                    format!(
                        "readout `{}` reads axis {} of `{}`, which has {}",
                        r.name,
                        r.axis,
                        f.name,
                        f.axes.len()
                    ),
                );
            }
        }
        Ok(())
    }

    fn check_node(&self, i: NodeId, what: &str) -> Result<(), PlanError> {
        if i.index() < self.nodes.len() {
            Ok(())
        } else {
            err(
                PlanErrorKind::Index,
                format!(
                    "{what} names {i}, but the plan has {} nodes",
                    self.nodes.len()
                ),
            )
        }
    }

    fn check_field(&self, i: FieldId, what: &str) -> Result<(), PlanError> {
        if i.index() < self.fields.len() {
            Ok(())
        } else {
            err(
                PlanErrorKind::Index,
                format!(
                    "{what} names {i}, but the plan has {} fields",
                    self.fields.len()
                ),
            )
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
                return err(
                    PlanErrorKind::Order,
                    format!(
                        "{what} reads {i}, which is not evaluated before it (selects available: {selects})"
                    ),
                );
            }
            Signal::Select(_) => return Ok(()),
        };
        if index < len {
            Ok(())
        } else {
            err(
                PlanErrorKind::Index,
                format!("{what} reads {kind} {index} but the plan has {len}"),
            )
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
        if src.axes.len() != 1 || dst.axes.len() != 1 {
            return err(
                PlanErrorKind::Coupling,
                format!(
                    "field→field coupling `{}` → `{}` joins fields of {} and {} axes (a projection)",
                    src.name,
                    dst.name,
                    src.axes.len(),
                    dst.axes.len()
                ),
            );
        }
        let (n_src, n_dst) = (src.axes[0].samples, dst.axes[0].samples);
        check_table(k, resample.as_ref(), n_src, n_dst, &src.name, &dst.name)
    }

    fn check_projection(&self, k: usize, p: &Projection) -> Result<(), PlanError> {
        let Projection {
            from,
            to,
            weight: _,
            axes,
            contract: _,
        } = p;
        self.check_field(*from, "projection")?;
        self.check_field(*to, "projection")?;
        let (src, dst) = (&self.fields[from.index()], &self.fields[to.index()]);
        check_axis_maps(k, axes, &src.axes, &src.name, dst)
    }

    fn check_pattern(&self, k: usize, p: &PatternInput, selects: usize) -> Result<(), PlanError> {
        let PatternInput {
            sensor,
            to,
            weight: _,
            gain,
            axes,
            contract: _,
        } = p;
        self.check_field(*to, "pattern input")?;
        let Some(src) = self.arrays.get(sensor.index()) else {
            return err(
                PlanErrorKind::Index,
                format!(
                    "pattern input {k} names {sensor}, but the plan has {} array sensors",
                    self.arrays.len()
                ),
            );
        };
        if src.axes.is_empty() || src.axes.len() > MAX_SENSOR_AXES {
            return err(
                PlanErrorKind::Shape,
                format!(
                    "array sensor `{}` has {} axes (1 to {MAX_SENSOR_AXES})",
                    src.name,
                    src.axes.len()
                ),
            );
        }
        if let Some(g) = gain {
            self.check_signal(*g, selects, "pattern input")?;
        }
        check_axis_maps(k, axes, &src.axes, &src.name, &self.fields[to.index()])
    }
}

/// Projection `k`'s axis maps from a source over `src_axes` onto `dst`: one
/// per target axis, each source axis read at most once, every table the size
/// of its axes.
fn check_axis_maps(
    k: usize,
    axes: &[Option<ProjectedAxis>],
    src_axes: &[DimPlan],
    src_name: &str,
    dst: &FieldPlan,
) -> Result<(), PlanError> {
    struct Src<'a> {
        axes: &'a [DimPlan],
        name: &'a str,
    }
    let src = Src {
        axes: src_axes,
        name: src_name,
    };
    {
        if axes.len() != dst.axes.len() {
            return err(
                PlanErrorKind::Coupling,
                format!(
                    "projection {k}: {} axis maps for `{}`'s {} axes",
                    axes.len(),
                    dst.name,
                    dst.axes.len()
                ),
            );
        }
        let mut seen = [false; MAX_AXES];
        for (t, a) in axes.iter().enumerate() {
            let Some(a) = a else { continue };
            if a.source >= src.axes.len() || seen[a.source] {
                return err(
                    PlanErrorKind::Coupling,
                    format!(
                        "projection {k}: target axis {t} reads source axis {} of `{}` ({} axes, each read once)",
                        a.source,
                        src.name,
                        src.axes.len()
                    ),
                );
            }
            seen[a.source] = true;
            let (n_src, n_dst) = (src.axes[a.source].samples, dst.axes[t].samples);
            check_table(k, a.resample.as_ref(), n_src, n_dst, src.name, &dst.name)?;
        }
        Ok(())
    }
}

/// A resampling table of `n_dst` entries reading `n_src` samples.
fn check_table(
    k: usize,
    resample: Option<&Vec<Option<(usize, f64)>>>,
    n_src: usize,
    n_dst: usize,
    src: &str,
    dst: &str,
) -> Result<(), PlanError> {
    match resample {
        None if n_src != n_dst => err(
            PlanErrorKind::Coupling,
            format!(
                "field→field coupling `{src}` → `{dst}` has no resampling but {n_src} ≠ {n_dst} samples"
            ),
        ),
        None => Ok(()),
        Some(tab) if tab.len() != n_dst => err(
            PlanErrorKind::Coupling,
            format!(
                "field→field coupling {k}: resample table has {} entries for {n_dst} samples",
                tab.len()
            ),
        ),
        Some(tab) => {
            for &(i0, frac) in tab.iter().flatten() {
                if !(i0 < n_src && (i0 + 1 < n_src || frac == 0.0)) {
                    return err(
                        PlanErrorKind::Coupling,
                        format!(
                            "field→field coupling {k}: resample index {i0} (frac {frac}) outside {n_src} samples"
                        ),
                    );
                }
            }
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plan_error_says_its_kind() {
        let mut b = Plan::builder("p", 0.01);
        b.node("n", Dynamics::new(0.1, -1.0, 4.0, 0.0));
        let mut plan = b.finish();
        assert!(plan.validate().is_ok());
        plan.dt = 0.0;
        let e = plan.validate().unwrap_err();
        assert_eq!(e.kind, PlanErrorKind::Parameter, "{e}");
        assert!(
            e.to_string()
                .starts_with("invalid plan: dt must be positive")
        );
        plan.dt = 0.01;
        plan.nodes[0].dyn_.tau = -1.0;
        assert_eq!(plan.validate().unwrap_err().kind, PlanErrorKind::Parameter);
        plan.nodes[0].dyn_.tau = 0.1;
        plan.field_len = 3;
        assert_eq!(plan.validate().unwrap_err().kind, PlanErrorKind::Layout);
    }
}
