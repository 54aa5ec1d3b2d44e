//! Couplings: field→field couplings along shared dimensions, declared signs, and
//! the inequality of sec. 2.2.2 for couplings that must silence their target.

use super::{Checker, End, constant_input, describe};
use crate::compile::ir::*;
use crate::diag::{Code, show};
use crate::plan::FieldId;

impl Checker<'_> {
    /// Two fields coupled along their dimensions: the units must agree (then the
    /// coupling resamples), and the ranges should overlap.
    pub(super) fn field_pair(
        &mut self,
        ir: &Ir,
        dims: &[Option<DimId>],
        a: FieldId,
        b: FieldId,
        cp: &CoupleIr,
    ) {
        let (Some(da), Some(db)) = (dims[a.index()], dims[b.index()]) else {
            return;
        };
        if da == db {
            return;
        }
        let (x, y) = (&ir.dims[da.index()], &ir.dims[db.index()]);
        if x.unit != y.unit {
            self.diags.push(
                cp.to.at.error(Code::DimensionMismatch, format!("'{}' spans '{}' ({}) but '{}' spans '{}' ({})", cp.from.name, x.name, x.unit, cp.to.name, y.name, y.unit), "different dimensions")
                    .hint("field→field couplings follow a shared dimension; give both dimensions the same unit to resample, or couple through a node"),
            );
        } else if x.max < y.min || y.max < x.min {
            self.diags.push(
                cp.to
                    .at
                    .warning(
                        Code::DimensionMismatch,
                        format!(
                            "'{}' and '{}' do not overlap: [{}, {}] vs [{}, {}]",
                            x.name,
                            y.name,
                            show(x.min),
                            show(x.max),
                            show(y.min),
                            show(y.max)
                        ),
                        "no overlap",
                    )
                    .hint("the coupling would carry nothing"),
            );
        }
    }

    /// A declared sign against the weight.
    pub(super) fn sign(&mut self, cp: &CoupleIr) {
        let bad = match cp.sign {
            Some(Sign::Excitatory) => cp.weight < 0.0,
            Some(Sign::Inhibitory) => cp.weight > 0.0,
            None => false,
        };
        if bad {
            let (role, need) = match cp.sign {
                Some(Sign::Excitatory) => ("excitatory", "≥ 0"),
                _ => ("inhibitory", "≤ 0"),
            };
            self.diags.push(
                cp.weight_at
                    .error(
                        Code::SignMismatch,
                        format!(
                            "{} is {role} but its weight is {}",
                            describe(cp),
                            show(cp.weight)
                        ),
                        format!("needs {need}"),
                    )
                    .hint(format!(
                        "an {role} coupling needs a weight {need}; write {}",
                        -cp.weight
                    )),
            );
        }
    }

    /// The inequality of sec. 2.2.2, `|c_CoS,i| > c_t,i − |h| + c_exc,i`, for every
    /// coupling that must silence its target: the inhibition must pull the target
    /// below threshold against its self-excitation, its constant inputs and its
    /// strongest other excitatory coupling.
    pub(super) fn silencing(&mut self, ir: &Ir, ends: &[Option<(End, End)>]) {
        // The strongest excitatory coupling into each node from another node,
        // computed once (per silencing coupling it made the check quadratic). The
        // silencing coupling itself is never among them: its weight is ≤ 0.
        // Nodes whose constant input alone exceeds |h| (task nodes) are on all the
        // time: their excitation adds to the strongest of the others, which may or
        // may not be on together and so count once.
        let tonic: Vec<bool> = ir
            .nodes
            .iter()
            .map(|n| constant_input(n) > n.dynp.h.abs())
            .collect();
        let mut strongest_in = vec![0.0f64; ir.nodes.len()];
        let mut tonic_in = vec![0.0f64; ir.nodes.len()];
        for (c, &e) in ir.couples.iter().zip(ends) {
            if let Some((End::Node(s), End::Node(t))) = e
                && c.weight > 0.0
                && s != t
            {
                if tonic[s.index()] {
                    tonic_in[t.index()] += c.weight;
                } else {
                    let m = &mut strongest_in[t.index()];
                    *m = m.max(c.weight);
                }
            }
        }
        for (k, cp) in ir.couples.iter().enumerate() {
            let Some((End::Node(_), End::Node(t))) = ends[k] else {
                continue;
            };
            if !cp.silences || cp.weight > 0.0 {
                continue;
            }
            let node = &ir.nodes[t.index()];
            let constant = constant_input(node);
            let strongest = strongest_in[t.index()];
            let tonic = tonic_in[t.index()];
            let bound = node.self_exc + constant + strongest + tonic - node.dynp.h.abs();
            if cp.weight.abs() <= bound {
                self.diags.push(
                    cp.weight_at
                        .error(Code::WeakInhibition, format!("{} cannot switch '{}' off", describe(cp), node.name), "too weak")
                        .hint(format!(
                            "sec. 2.2.2 needs |c| > c_exc + c_in + c_task + I − |h|: {} > {} + {} + {} + {} − {} = {} fails; make the weight below {}",
                            show(cp.weight.abs()), show(node.self_exc), show(strongest), show(tonic), show(constant), show(node.dynp.h.abs()), show(bound), show(-bound)
                        )),
                );
            }
        }
    }
}
