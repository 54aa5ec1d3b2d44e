//! Couplings: field→field couplings along shared dimensions, declared signs, and
//! the inequality of sec. 2.2.2 for couplings that must silence their target.

use super::{Checker, End, constant_input, describe};
use crate::compile::ir::*;
use crate::diag::{Code, show};
use crate::plan::FieldId;

/// How a field→field coupling maps its ends' axes.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct AxisMap {
    /// Per target axis: the source axis it reads, or `None` (expanded: a ridge).
    pub(crate) axes: Vec<Option<usize>>,
}

impl Checker<'_> {
    /// Two fields coupled along their dimensions. Between 1-D fields the units
    /// must agree (then the coupling resamples), and the ranges should overlap.
    /// Between fields of several axes (a projection) each target axis reads the
    /// source axis of the same dimension, else the one source axis of its unit,
    /// else none (the input is expanded along it); the source axes no target
    /// axis reads are contracted. They must share at least one axis.
    pub(super) fn field_pair(
        &mut self,
        ir: &Ir,
        dims: &[Option<Vec<DimId>>],
        a: FieldId,
        b: FieldId,
        cp: &CoupleIr,
    ) -> Option<AxisMap> {
        let (Some(da), Some(db)) = (&dims[a.index()], &dims[b.index()]) else {
            return None;
        };
        if let ([da], [db]) = (da.as_slice(), db.as_slice()) {
            let (x, y) = (&ir.dims[da.index()], &ir.dims[db.index()]);
            if da == db {
                return Some(AxisMap {
                    axes: vec![Some(0)],
                });
            }
            if x.unit != y.unit {
                self.diags.push(
                    cp.to.at.error(Code::DimensionMismatch, format!("'{}' spans '{}' ({}) but '{}' spans '{}' ({})", cp.from.name, x.name, x.unit, cp.to.name, y.name, y.unit), "different dimensions")
                        .hint("field→field couplings follow a shared dimension; give both dimensions the same unit to resample, or couple through a node"),
                );
                return None;
            }
            self.overlap(x, y, &cp.to.at);
            return Some(AxisMap {
                axes: vec![Some(0)],
            });
        }
        let src: Vec<&DimIr> = da.iter().map(|d| &ir.dims[d.index()]).collect();
        let dst: Vec<&DimIr> = db.iter().map(|d| &ir.dims[d.index()]).collect();
        let axes = self.map_axes(&src, &dst, &cp.from.name, &cp.to.name, &cp.to.at)?;
        Some(AxisMap { axes })
    }

    /// The projection rule, for a source over `src` axes (a field's, or an
    /// array sensor's grid) onto a target over `dst`: each target axis reads the
    /// source axis of the same dimension (by name), else the one source axis of
    /// its unit, else none (a ridge); they must share at least one. Problems are
    /// reported at `at`.
    pub(super) fn map_axes(
        &mut self,
        src: &[&DimIr],
        dst: &[&DimIr],
        from: &str,
        to: &str,
        at: &Origin,
    ) -> Option<Vec<Option<usize>>> {
        let mut axes: Vec<Option<usize>> = dst
            .iter()
            .map(|t| src.iter().position(|s| s.name == t.name))
            .collect();
        for (t, &s) in axes.iter().enumerate() {
            if let Some(s) = s
                && (src[s].min, src[s].max, src[s].samples)
                    != (dst[t].min, dst[t].max, dst[t].samples)
            {
                self.overlap(src[s], dst[t], at);
            }
        }
        for (t, dt) in dst.iter().enumerate() {
            if axes[t].is_some() {
                continue;
            }
            let unit = &dt.unit;
            let free: Vec<usize> = (0..src.len())
                .filter(|s| !axes.contains(&Some(*s)) && &src[*s].unit == unit)
                .collect();
            match free.as_slice() {
                [] => {}
                [s] => {
                    self.overlap(src[*s], dt, at);
                    axes[t] = Some(*s);
                }
                many => {
                    let names: Vec<&str> = many.iter().map(|&s| src[s].name.as_str()).collect();
                    self.diags.push(
                        at
                            .error(
                                Code::DimensionMismatch,
                                format!(
                                    "the axis '{}' ({unit}) of '{to}' could read any of the axes {} of '{from}'",
                                    dt.name,
                                    names.join(", "),
                                ),
                                "ambiguous axis",
                            )
                            .hint("a projection reads the axis of the same dimension; span the same dimension in both fields"),
                    );
                    return None;
                }
            }
        }
        if axes.iter().all(Option::is_none) {
            let names = |d: &[&DimIr]| {
                d.iter()
                    .map(|d| d.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            self.diags.push(
                at
                    .error(
                        Code::DimensionMismatch,
                        format!(
                            "'{from}' spans {} and '{to}' spans {}: no axis in common",
                            names(src),
                            names(dst)
                        ),
                        "no shared axis",
                    )
                    .hint("a projection follows at least one shared dimension (or one of the same unit); couple through a node for a homogeneous input"),
            );
            return None;
        }
        Some(axes)
    }

    /// A warning when two dimensions a coupling resamples between do not overlap.
    fn overlap(&mut self, x: &DimIr, y: &DimIr, at: &Origin) {
        if x.max < y.min || y.max < x.min {
            self.diags.push(
                at.warning(
                    Code::DimensionMismatch,
                    format!(
                        "{} do not overlap: [{}, {}] vs [{}, {}]",
                        if x.name == y.name {
                            format!("the two grids over '{}'", x.name)
                        } else {
                            format!("'{}' and '{}'", x.name, y.name)
                        },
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

    /// `contract` on a coupling that is not between two fields.
    pub(super) fn contract_only_between_fields(&mut self, cp: &CoupleIr) {
        if let Some((_, at)) = &cp.contract {
            self.diags.push(
                at.error(
                    Code::BadAxis,
                    format!("{} is not between two fields: 'contract' has nothing to reduce", describe(cp)),
                    "contract",
                )
                .hint("'contract' says how a field→field projection reduces the source axes its target lacks; a field→node coupling always sums over every sample"),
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
