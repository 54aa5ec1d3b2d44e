//! Analyses over the whole architecture: elements that no input can ever bring
//! above threshold.
//!
//! Each node and field gets an upper bound `m` on everything that enters it from
//! outside (its resting level, inputs and excitatory couplings at their
//! largest) and a bound `c` on its self-excitation (a node's `self` and
//! self-couplings; a field's excitatory kernel taps, and global "inhibition" of the
//! wrong sign). Its activation then never exceeds the solution of
//! `du/dt = −u + m + c·f(u)` from its initial value: a one-dimensional flow,
//! which crosses the threshold u = 0 exactly when it starts above it or when
//! `−u + m + c·f(u) > 0` on the whole way from the initial value up to 0. Only
//! a point of that interval where the bound's drift is ≤ 0 — a point the bound
//! cannot pass — makes the element "never active", so the warning is never wrong
//! (the sampled search may miss a narrow barrier, and then says nothing).

use super::{Checker, End};
use crate::compile::ir::*;
use crate::diag::{Code, show};

/// Points sampled on the way from the initial value to the threshold.
const SAMPLES: usize = 256;

/// The output sigmoid of eq. 2.7.
fn sigmoid(d: &DynIr, u: f64) -> f64 {
    1.0 / (1.0 + (-d.beta * (u - d.x0)).exp())
}

/// Where the bound `du/dt = −u + m + c·f(u)` started at `init` stalls below the
/// threshold, if it does: the first sampled `u` in `[init, 0]` whose drift is
/// ≤ 0. `None`: the bound crosses 0 (or starts above it).
pub(super) fn stall_point(d: &DynIr, m: f64, c: f64, init: f64) -> Option<f64> {
    if init > 0.0 || m.is_nan() || m == f64::INFINITY {
        return None;
    }
    let drift = |u: f64| -u + m + c * sigmoid(d, u);
    (0..=SAMPLES)
        .map(|k| init + (0.0 - init) * (k as f64 / SAMPLES as f64))
        .find(|&u| !(drift(u) > 0.0))
}

/// Whether the bound, once above threshold, stays there: some `u` in
/// `(0, m + c]` where its drift is ≥ 0 (a fixed point above 0).
fn sustains(d: &DynIr, m: f64, c: f64) -> bool {
    let top = m + c;
    top > 0.0
        && (1..=SAMPLES).any(|k| {
            let u = top * (k as f64 / SAMPLES as f64);
            -u + m + c * sigmoid(d, u) >= 0.0
        })
}

/// A sampled point for a message, to two decimals (it is a sample, not an exact
/// value).
fn show_near(u: f64) -> String {
    show((u * 100.0).round() / 100.0)
}

/// The largest sum of a kernel's excitatory taps and of a negative `c_inh`
/// (excitation by the whole field), as lowering samples the kernel.
fn kernel_excitation(k: &KernelIr, dim: &DimIr, circular: bool) -> f64 {
    let step = (dim.max - dim.min) / (dim.samples - 1.0);
    let sigma = match k.width {
        Width::Samples(s) => s,
        Width::Units(u) => u / step,
    };
    let n = dim.samples as usize;
    let half = match k.truncate {
        Truncate::Widths(t) => (t * sigma).ceil(),
        Truncate::Samples(h) => h.round(),
    };
    let limit = if circular { (n - 1) / 2 } else { n - 1 } as f64;
    let half = half.clamp(0.0, limit) as usize;
    let sum: f64 = (0..=2 * half)
        .map(|i| {
            let d = i as f64 - half as f64;
            (-d * d / (2.0 * sigma * sigma)).exp()
        })
        .sum();
    let local = if k.normalize { k.c_exc } else { k.c_exc * sum };
    local.max(0.0) + (-k.c_inh).max(0.0) * dim.samples
}

impl Checker<'_> {
    /// Warn about nodes and fields that no input can ever bring above threshold.
    pub(super) fn never_active(
        &mut self,
        ir: &Ir,
        ends: &[Option<(End, End)>],
        dims: &[Option<DimId>],
    ) {
        let (node_max, field_max) = input_bounds(ir, ends, dims);
        let mut node_self: Vec<f64> = ir.nodes.iter().map(|n| n.self_exc.max(0.0)).collect();
        for (k, cp) in ir.couples.iter().enumerate() {
            if let Some((End::Node(a), End::Node(b))) = ends[k]
                && a == b
                && cp.weight > 0.0
            {
                node_self[a.index()] += cp.weight;
            }
        }
        for ((n, &m), &c) in ir.nodes.iter().zip(&node_max).zip(&node_self) {
            let init = n.init.unwrap_or(n.dynp.h);
            let Some(stall) = stall_point(&n.dynp, m, c, init) else {
                continue;
            };
            let (message, hint) = if c > 0.0 {
                let hint = if sustains(&n.dynp, m, c) {
                    format!(
                        "h = {}; started above threshold (init > 0) it would sustain itself; or raise an input or coupling",
                        show(n.dynp.h)
                    )
                } else {
                    format!(
                        "h = {}; raise an input or coupling (self-excitation alone cannot hold it on either)",
                        show(n.dynp.h)
                    )
                };
                (
                    format!(
                        "node '{}' can never reach threshold: its largest possible input is {}, and with its self-excitation of {} it stalls near {} (starting from {})",
                        n.name,
                        show(m),
                        show(c),
                        show_near(stall),
                        show(init)
                    ),
                    hint,
                )
            } else {
                (
                    format!(
                        "node '{}' can never reach threshold: its largest possible input is {}",
                        n.name,
                        show(m)
                    ),
                    format!(
                        "h = {} and no input or coupling can lift it above 0; add an excitatory coupling or input",
                        show(n.dynp.h)
                    ),
                )
            };
            self.diags.push(
                n.at.warning(Code::NeverActive, message, "never turns on")
                    .hint(hint),
            );
        }
        for ((f, &m), dim) in ir.fields.iter().zip(&field_max).zip(dims) {
            let c = match (&f.kernel, dim) {
                (Some(k), Some(d)) => kernel_excitation(k, &ir.dims[d.index()], f.circular),
                _ => 0.0,
            };
            let init = f.init.unwrap_or(f.dynp.h);
            let Some(stall) = stall_point(&f.dynp, m, c, init) else {
                continue;
            };
            let message = if c > 0.0 {
                format!(
                    "field '{}' can never reach threshold: its largest possible input is {}, and with its lateral excitation of {} it stalls near {} (starting from {})",
                    f.name,
                    show(m),
                    show(c),
                    show_near(stall),
                    show(init)
                )
            } else {
                format!(
                    "field '{}' can never reach threshold: its largest possible input is {}",
                    f.name,
                    show(m)
                )
            };
            self.diags.push(
                f.at.warning(Code::NeverActive, message, "never forms a peak")
                    .hint(format!(
                        "h = {} and no input or coupling can lift it above 0",
                        show(f.dynp.h)
                    )),
            );
        }
    }
}

/// The largest input from outside of each node and field: resting level plus
/// inputs and excitatory couplings at their largest (self-couplings excluded).
pub(super) fn input_bounds(
    ir: &Ir,
    ends: &[Option<(End, End)>],
    dims: &[Option<DimId>],
) -> (Vec<f64>, Vec<f64>) {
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
                InputKind::Near { weight, .. } => weight.max(0.0),
            })
            .fold(0.0, |a, b| a + b)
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
    (node_max, field_max)
}
