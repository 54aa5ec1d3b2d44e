//! Analyses over the whole architecture: elements that no input can ever bring
//! above threshold.

use super::{Checker, End};
use crate::compile::ir::*;
use crate::diag::Code;

impl Checker<'_> {
    /// Warn about nodes and fields that no input can ever bring above threshold.
    pub(super) fn never_active(
        &mut self,
        ir: &Ir,
        ends: &[Option<(End, End)>],
        dims: &[Option<DimId>],
    ) {
        let mut node_max: Vec<f64> = ir.nodes.iter().map(|n| n.dynp.h).collect();
        let mut field_max: Vec<f64> = ir.fields.iter().map(|f| f.dynp.h).collect();
        let input_max = |inputs: &[InputIr]| -> f64 {
            inputs
                .iter()
                .map(|i| match &i.kind {
                    InputKind::Constant(c) => *c,
                    InputKind::Boost {
                        signal,
                        weight,
                        sigmoid: None,
                    } => match ir.signals[signal.index()] {
                        SigIr::Lit(v) => v * weight,
                        SigIr::Ref(_) => f64::INFINITY,
                    },
                    InputKind::Boost {
                        weight,
                        sigmoid: Some(_),
                        ..
                    } => weight.max(0.0),
                    InputKind::Gauss { gain: Some(_), .. } => f64::INFINITY,
                    InputKind::Gauss { amplitude, .. } => amplitude.max(0.0),
                    InputKind::Near { weight, .. } | InputKind::Window { weight, .. } => {
                        weight.max(0.0)
                    }
                })
                .sum()
        };
        for (n, m) in ir.nodes.iter().zip(node_max.iter_mut()) {
            *m += input_max(&n.inputs);
        }
        for (f, m) in ir.fields.iter().zip(field_max.iter_mut()) {
            *m += input_max(&f.inputs);
        }
        for (k, cp) in ir.couples.iter().enumerate() {
            if cp.weight <= 0.0 {
                continue;
            }
            let mass = |e: End| match e {
                End::Node(_) => 1.0,
                End::Field(f) => dims[f.index()].map_or(1.0, |d| ir.dims[d.index()].samples),
            };
            let Some((a, b)) = ends[k] else { continue };
            match b {
                // Self-excitation is not an input from outside.
                End::Node(t) if a == End::Node(t) => {}
                End::Node(t) => node_max[t.index()] += cp.weight * mass(a),
                End::Field(t) => {
                    field_max[t.index()] += cp.weight
                        * match a {
                            End::Field(_) => 1.0,
                            End::Node(_) => mass(a),
                        }
                }
            }
        }
        for (n, m) in ir.nodes.iter().zip(&node_max) {
            if *m <= 0.0 {
                self.diags.push(n.at.warning(Code::NeverActive, format!("node '{}' can never reach threshold: its largest possible input is {m}", n.name), "never turns on")
                    .hint(format!("h = {} and no input or coupling can lift it above 0; add an excitatory coupling or input", n.dynp.h)));
            }
        }
        for (f, m) in ir.fields.iter().zip(&field_max) {
            if *m <= 0.0 {
                self.diags.push(f.at.warning(Code::NeverActive, format!("field '{}' can never reach threshold: its largest possible input is {m}", f.name), "never forms a peak")
                    .hint(format!("h = {} and no input or coupling can lift it above 0", f.dynp.h)));
            }
        }
    }
}
