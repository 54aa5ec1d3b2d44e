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
use crate::plan::{FieldId, NodeId, Signal};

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

/// The samples of a field over `dims` (its axes').
fn samples_over(ir: &Ir, dims: &[DimId]) -> f64 {
    dims.iter().map(|d| ir.dims[d.index()].samples).product()
}

/// The largest a field→field coupling's source term can be at one target
/// sample per unit weight: 1 between 1-D fields (resampled outputs), and for a
/// projection the number of source samples a target sample sums — the samples
/// of the source axes that match no target axis (by dimension or unit), the
/// axes it contracts; 1 when it contracts by max.
fn projection_mass(
    ir: &Ir,
    dims: &[Option<Vec<DimId>>],
    s: FieldId,
    t: FieldId,
    cp: &CoupleIr,
) -> f64 {
    if matches!(cp.contract, Some((crate::plan::Contract::Max, _))) {
        return 1.0;
    }
    let (Some(ds), Some(dt)) = (&dims[s.index()], &dims[t.index()]) else {
        return 1.0;
    };
    ds.iter()
        .filter(|d| {
            !dt.iter()
                .any(|e| e == *d || ir.dims[e.index()].unit == ir.dims[d.index()].unit)
        })
        .map(|d| ir.dims[d.index()].samples)
        .product()
}

/// The largest sum of a kernel's excitatory taps and of a negative `c_inh`
/// (excitation by the whole field), as lowering samples the kernel: over
/// several axes the separable product of the per-axis sums.
fn kernel_excitation(k: &KernelIr, ir: &Ir, dims: &[DimId], circular: &[bool]) -> f64 {
    let mut local = k.c_exc;
    for (a, d) in dims.iter().enumerate() {
        let dim = &ir.dims[d.index()];
        let step = (dim.max - dim.min) / (dim.samples - 1.0);
        let sigma = match k.widths[a] {
            Width::Samples(s) => s,
            Width::Units(u) => u / step,
        };
        let n = dim.samples as usize;
        let half = match k.truncate {
            Truncate::Widths(t) => (t * sigma).ceil(),
            Truncate::Samples(h) => h.round(),
        };
        let limit = if circular[a] { (n - 1) / 2 } else { n - 1 } as f64;
        let half = half.clamp(0.0, limit) as usize;
        let sum: f64 = (0..=2 * half)
            .map(|i| {
                let d = i as f64 - half as f64;
                (-d * d / (2.0 * sigma * sigma)).exp()
            })
            .sum();
        if !k.normalize {
            local *= sum;
        }
    }
    local.max(0.0) + (-k.c_inh).max(0.0) * samples_over(ir, dims)
}

impl Checker<'_> {
    /// Warn about nodes and fields that no input can ever bring above threshold.
    pub(super) fn never_active(
        &mut self,
        ir: &Ir,
        ends: &[Option<(End, End)>],
        dims: &[Option<Vec<DimId>>],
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
                (Some(k), Some(d)) => kernel_excitation(k, ir, d, &f.circular),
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
    dims: &[Option<Vec<DimId>>],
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
                // A pattern is the world's: nothing bounds it here.
                InputKind::Gauss { gain: Some(_), .. } | InputKind::Pattern { .. } => f64::INFINITY,
                InputKind::Gauss { amplitude, .. } => amplitude.max(0.0),
                InputKind::Near { weight, .. } | InputKind::Window { weight, .. } => {
                    weight.max(0.0)
                }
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
            End::Field(f) => dims[f.index()]
                .as_ref()
                .map_or(1.0, |d| samples_over(ir, d)),
        };
        let Some((a, b)) = ends[k] else { continue };
        match b {
            // Self-excitation is not an input from outside.
            End::Node(t) if a == End::Node(t) => {}
            End::Node(t) => node_max[t.index()] += cp.weight * mass(a),
            End::Field(t) => {
                field_max[t.index()] += cp.weight
                    * match a {
                        End::Field(s) => projection_mass(ir, dims, s, t, cp),
                        End::Node(_) => mass(a),
                    }
            }
        }
    }
    (node_max, field_max)
}

/// Pairs (CoS, intention) analysed at most; past this, and past
/// [`MAX_COS_WORK`], the analysis is skipped (it is a warning, and a generated
/// file this large is not hand-wired EBs).
const MAX_COS_PAIRS: usize = 256;
/// Bound on pairs × (nodes + fields + couplings).
const MAX_COS_WORK: usize = 4_000_000;
/// Passes of the propagation (each only lowers bounds; every pass is sound).
const COS_PASSES: usize = 24;

impl Checker<'_> {
    /// Warn about condition-of-satisfaction nodes and fields that can reach
    /// threshold while their own intention node is off.
    ///
    /// A CoS node is a node that silences (`silences = true`, inhibitory) a node
    /// that excites it back — the intention of its elementary behaviour (Fig. 2.6;
    /// a precondition or an offset node, which the intention does not excite, is
    /// not one). Its CoS fields are the fields that excite it. With the intention's
    /// output held at 0, the bound of [`Checker::never_active`] is propagated: each
    /// element whose bound stalls below threshold outputs at most f(stall), and the
    /// elements it drives are bounded again with that, until nothing changes. As in
    /// the sec. 2.2.2 check, the excitatory couplings into an element count at
    /// their strongest, not summed (they need not be on together: two target
    /// fields of competing behaviours), except those from task nodes (constant
    /// input above |h|), which are always on and add; inputs add.
    /// Boosts from sensors are unbounded (a sensor can read anything): give one a
    /// sigmoid to bound it by its weight.
    pub(super) fn cos_without_intention(
        &mut self,
        ir: &Ir,
        ends: &[Option<(End, End)>],
        dims: &[Option<Vec<DimId>>],
        signals: &[Option<Signal>],
    ) {
        let mut pairs: Vec<(NodeId, NodeId)> = Vec::new();
        for (cp, e) in ir.couples.iter().zip(ends) {
            let Some((End::Node(c), End::Node(i))) = *e else {
                continue;
            };
            if !cp.silences || cp.weight >= 0.0 || c == i || pairs.contains(&(c, i)) {
                continue;
            }
            let excited_back = ir
                .couples
                .iter()
                .zip(ends)
                .any(|(b, e)| b.weight > 0.0 && *e == Some((End::Node(i), End::Node(c))));
            if excited_back {
                pairs.push((c, i));
            }
        }
        let size = ir.nodes.len() + ir.fields.len() + ir.couples.len();
        if pairs.is_empty()
            || pairs.len() > MAX_COS_PAIRS
            || pairs.len().saturating_mul(size) > MAX_COS_WORK
        {
            return;
        }
        let tonic: Vec<bool> = ir
            .nodes
            .iter()
            .map(|n| super::constant_input(n) > n.dynp.h.abs())
            .collect();
        for (c, i) in pairs {
            let b = Bounds::without(ir, ends, dims, signals, &tonic, i);
            let cos = &ir.nodes[c.index()];
            let int = &ir.nodes[i.index()];
            if b.node_on[c.index()] {
                self.diags.push(
                    cos.at
                        .warning(
                            Code::CosWithoutIntention,
                            format!(
                                "CoS node '{}' can reach threshold while its intention '{}' is off: its input without the intention {}",
                                cos.name,
                                int.name,
                                reach(b.node_m[c.index()])
                            ),
                            "can fire on its own",
                        )
                        .hint("a CoS should need its intention's support: bring outside signals in sub-threshold (a boost with a sigmoid and a weight below |h|, or into the CoS field), so they count only together with the intention"),
                );
            }
            for (k, (cp, e)) in ir.couples.iter().zip(ends).enumerate() {
                let Some((End::Field(f), End::Node(t))) = *e else {
                    continue;
                };
                if t != c || cp.weight <= 0.0 || !b.field_on[f.index()] {
                    continue;
                }
                // One warning per field, at its first coupling into the CoS.
                let first = ir
                    .couples
                    .iter()
                    .zip(ends)
                    .position(|(_, e2)| *e2 == Some((End::Field(f), End::Node(c))));
                if first != Some(k) {
                    continue;
                }
                let field = &ir.fields[f.index()];
                self.diags.push(
                    field
                        .at
                        .warning(
                            Code::CosWithoutIntention,
                            format!(
                                "CoS field '{}' of '{}' can form a peak while the intention '{}' is off: its input without the intention {}",
                                field.name,
                                cos.name,
                                int.name,
                                reach(b.field_m[f.index()])
                            ),
                            "can peak on its own",
                        )
                        .hint("a CoS field should peak only where the intention field's preshape meets the perception: keep each outside input below |h| on its own (a sigmoid bounds a boost by its weight)"),
                );
            }
        }
    }
}

/// "can reach 2.4", or why it is unbounded.
fn reach(m: f64) -> String {
    if m.is_finite() {
        format!("can reach {}", show(m))
    } else {
        "is unbounded (a boost from a signal without bounds, such as a sensor)".to_string()
    }
}

/// Upper bounds on every element with one node held silent.
struct Bounds {
    /// Whether each node's bound reaches threshold.
    node_on: Vec<bool>,
    /// Whether each field's bound reaches threshold.
    field_on: Vec<bool>,
    /// Each node's largest input from outside (last pass).
    node_m: Vec<f64>,
    /// Each field's largest input from outside (last pass).
    field_m: Vec<f64>,
}

impl Bounds {
    fn without(
        ir: &Ir,
        ends: &[Option<(End, End)>],
        dims: &[Option<Vec<DimId>>],
        signals: &[Option<Signal>],
        tonic: &[bool],
        silent: NodeId,
    ) -> Bounds {
        let mut node_out = vec![1.0f64; ir.nodes.len()];
        let mut field_out = vec![1.0f64; ir.fields.len()];
        node_out[silent.index()] = 0.0;
        let mut node_m = vec![0.0; ir.nodes.len()];
        let mut field_m = vec![0.0; ir.fields.len()];
        let samples = |f: FieldId| {
            dims[f.index()]
                .as_ref()
                .map_or(1.0, |d| samples_over(ir, d))
        };
        let node_self: Vec<f64> = ir
            .nodes
            .iter()
            .enumerate()
            .map(|(k, n)| {
                n.self_exc.max(0.0)
                    + ir.couples
                        .iter()
                        .zip(ends)
                        .filter(|(cp, e)| {
                            cp.weight > 0.0
                                && **e
                                    == Some((End::Node(NodeId::new(k)), End::Node(NodeId::new(k))))
                        })
                        .map(|(cp, _)| cp.weight)
                        .sum::<f64>()
            })
            .collect();
        let field_self: Vec<f64> = ir
            .fields
            .iter()
            .zip(dims)
            .map(|(f, d)| match (&f.kernel, d) {
                (Some(k), Some(d)) => kernel_excitation(k, ir, d, &f.circular),
                _ => 0.0,
            })
            .collect();
        for _ in 0..COS_PASSES {
            let inputs = |list: &[InputIr], node_out: &[f64]| -> f64 {
                list.iter()
                    .map(|i| match &i.kind {
                        InputKind::Constant(c) => *c,
                        InputKind::Boost {
                            signal,
                            weight,
                            sigmoid: None,
                        } => match (signals[signal.index()], &ir.signals[signal.index()]) {
                            (_, SigIr::Lit(v)) => v * weight,
                            (Some(Signal::NodeOutput(n)), _) => {
                                weight.max(0.0) * node_out[n.index()]
                            }
                            _ => f64::INFINITY,
                        },
                        InputKind::Boost {
                            weight,
                            sigmoid: Some(_),
                            ..
                        } => weight.max(0.0),
                        InputKind::Gauss { gain: Some(_), .. } | InputKind::Pattern { .. } => {
                            f64::INFINITY
                        }
                        InputKind::Gauss { amplitude, .. } => amplitude.max(0.0),
                        InputKind::Near { weight, .. } | InputKind::Window { weight, .. } => {
                            weight.max(0.0)
                        }
                    })
                    .fold(0.0, |a, b| a + b)
            };
            let mut nm: Vec<f64> = ir
                .nodes
                .iter()
                .map(|n| n.dynp.h + inputs(&n.inputs, &node_out))
                .collect();
            let mut fm: Vec<f64> = ir
                .fields
                .iter()
                .map(|f| f.dynp.h + inputs(&f.inputs, &node_out))
                .collect();
            // Per target: couplings from task nodes add, the others count at
            // their strongest.
            let mut node_in = vec![(0.0f64, 0.0f64); ir.nodes.len()];
            let mut field_in = vec![(0.0f64, 0.0f64); ir.fields.len()];
            for (cp, e) in ir.couples.iter().zip(ends) {
                let Some((a, b)) = *e else { continue };
                if cp.weight <= 0.0 || a == b {
                    continue;
                }
                let (v, always) = match a {
                    End::Node(s) => (cp.weight * node_out[s.index()], tonic[s.index()]),
                    End::Field(s) => {
                        let mass = match b {
                            End::Node(_) => samples(s),
                            End::Field(t) => projection_mass(ir, dims, s, t, cp),
                        };
                        (cp.weight * mass * field_out[s.index()], false)
                    }
                };
                let slot = match b {
                    End::Node(t) => &mut node_in[t.index()],
                    End::Field(t) => &mut field_in[t.index()],
                };
                if always {
                    slot.0 += v;
                } else {
                    slot.1 = slot.1.max(v);
                }
            }
            for (m, (t, p)) in nm.iter_mut().zip(&node_in) {
                *m += t + p;
            }
            for (m, (t, p)) in fm.iter_mut().zip(&field_in) {
                *m += t + p;
            }
            let mut changed = false;
            for (k, n) in ir.nodes.iter().enumerate() {
                if k == silent.index() {
                    continue;
                }
                let init = n.init.unwrap_or(n.dynp.h);
                let out = match stall_point(&n.dynp, nm[k], node_self[k], init) {
                    Some(s) => sigmoid(&n.dynp, s),
                    None => 1.0,
                };
                if out < node_out[k] {
                    node_out[k] = out;
                    changed = true;
                }
            }
            for (k, f) in ir.fields.iter().enumerate() {
                let init = f.init.unwrap_or(f.dynp.h);
                let out = match stall_point(&f.dynp, fm[k], field_self[k], init) {
                    Some(s) => sigmoid(&f.dynp, s),
                    None => 1.0,
                };
                if out < field_out[k] {
                    field_out[k] = out;
                    changed = true;
                }
            }
            node_m = nm;
            field_m = fm;
            if !changed {
                break;
            }
        }
        let on = |m: &[f64], s: &[f64], d: &[&DynIr], init: &[f64]| -> Vec<bool> {
            (0..m.len())
                .map(|k| stall_point(d[k], m[k], s[k], init[k]).is_none())
                .collect()
        };
        let nd: Vec<&DynIr> = ir.nodes.iter().map(|n| &n.dynp).collect();
        let ni: Vec<f64> = ir
            .nodes
            .iter()
            .map(|n| n.init.unwrap_or(n.dynp.h))
            .collect();
        let fd: Vec<&DynIr> = ir.fields.iter().map(|f| &f.dynp).collect();
        let fi: Vec<f64> = ir
            .fields
            .iter()
            .map(|f| f.init.unwrap_or(f.dynp.h))
            .collect();
        let mut node_on = on(&node_m, &node_self, &nd, &ni);
        node_on[silent.index()] = false;
        Bounds {
            field_on: on(&field_m, &field_self, &fd, &fi),
            node_on,
            node_m,
            field_m,
        }
    }
}
