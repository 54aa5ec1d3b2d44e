//! Lowering: a checked architecture becomes a flat, index-based [`Plan`].
//!
//! Conversions happen here, once: kernel and Gaussian widths to samples, kernels
//! sampled and truncated, constant inputs folded into the bias, self-excitation
//! turned into a node→node self-coupling, field→field resampling tables computed.

use super::check::{Checked, End};
use super::ir::*;
use crate::plan::*;

/// Lower a checked architecture. `sources` are the files it came from.
pub(crate) fn lower(c: &Checked, sources: Vec<SourceFile>) -> Plan {
    let ir = &c.ir;
    // Selects are numbered in evaluation order in the plan.
    let mut renumber = vec![SelectId::new(0); ir.selects.len()];
    for (pos, &i) in c.select_order.iter().enumerate() {
        renumber[i.index()] = SelectId::new(pos);
    }
    // Scalar sensors and array sensors are numbered apart in the plan, each in
    // file order.
    let mut sensor_ids = Vec::with_capacity(ir.sensors.len());
    let (mut n_scalar, mut n_array) = (0, 0);
    for s in &ir.sensors {
        if s.over.is_empty() {
            sensor_ids.push(n_scalar);
            n_scalar += 1;
        } else {
            sensor_ids.push(n_array);
            n_array += 1;
        }
    }
    let sig = |s: SigId| match c.signal(s) {
        Signal::Select(i) => Signal::Select(renumber[i.index()]),
        Signal::Sensor(i) => Signal::Sensor(SensorId::new(sensor_ids[i.index()])),
        other => other,
    };
    let dims: Vec<DimPlan> = ir
        .dims
        .iter()
        .map(|d| DimPlan {
            name: d.name.clone(),
            min: d.min,
            max: d.max,
            samples: d.samples as usize,
            unit: d.unit.clone(),
        })
        .collect();
    let dyn_of = |d: &DynIr, inputs: &[InputIr]| Dynamics {
        tau: d.tau,
        bias: d.h
            + inputs
                .iter()
                .map(|i| {
                    if let InputKind::Constant(v) = i.kind {
                        v
                    } else {
                        0.0
                    }
                })
                .sum::<f64>(),
        sigmoid: Sigmoid {
            beta: d.beta,
            x0: d.x0,
        },
        noise: d.noise,
    };

    let mut couplings = Couplings::default();
    let mut nodes = Vec::new();
    let mut node_inputs = Vec::new();
    for (i, n) in ir.nodes.iter().enumerate() {
        let i = NodeId::new(i);
        nodes.push(NodePlan {
            name: n.name.clone(),
            dyn_: dyn_of(&n.dynp, &n.inputs),
            u0: n.init.unwrap_or(n.dynp.h),
        });
        if n.self_exc != 0.0 {
            couplings.node_node.push(Coupling {
                from: i,
                to: i,
                weight: n.self_exc,
            });
        }
        for inp in &n.inputs {
            if let Some(p) = lower_input(&sig, inp, None) {
                node_inputs.push(TargetedInput {
                    target: i,
                    input: p,
                });
            }
        }
    }

    let mut fields = Vec::new();
    let mut field_inputs = Vec::new();
    let mut offset = 0;
    for (i, f) in ir.fields.iter().enumerate() {
        let axes: Vec<DimPlan> = c.field_dims[i]
            .iter()
            .map(|d| dims[d.index()].clone())
            .collect();
        let kernel = f.kernel.as_ref().map(|k| kernel(k, &axes, &f.circular));
        for inp in &f.inputs {
            if let Some(p) = lower_input(&sig, inp, Some((&axes, &f.circular))) {
                field_inputs.push(TargetedInput {
                    target: FieldId::new(i),
                    input: p,
                });
            }
        }
        let len: usize = axes.iter().map(|d| d.samples).product();
        fields.push(FieldPlan {
            name: f.name.clone(),
            offset,
            dyn_: dyn_of(&f.dynp, &f.inputs),
            kernel,
            u0: f.init.unwrap_or(f.dynp.h),
            axes,
        });
        offset += len;
    }

    for (k, cp) in ir.couples.iter().enumerate() {
        let (a, b) = c.couple_ends[k];
        let w = cp.weight;
        match (a, b) {
            (End::Node(f), End::Node(t)) => couplings.node_node.push(Coupling {
                from: f,
                to: t,
                weight: w,
            }),
            (End::Node(f), End::Field(t)) => couplings.node_field.push(Coupling {
                from: f,
                to: t,
                weight: w,
            }),
            (End::Field(f), End::Node(t)) => couplings.field_node.push(Coupling {
                from: f,
                to: t,
                weight: w,
            }),
            (End::Field(f), End::Field(t)) => {
                let (sa, ta) = (&fields[f.index()].axes, &fields[t.index()].axes);
                if let ([src], [dst]) = (sa.as_slice(), ta.as_slice()) {
                    let resample = (src != dst).then(|| resample(src, dst));
                    couplings.field_field.push(FieldCoupling {
                        from: f,
                        to: t,
                        weight: w,
                        resample,
                    });
                } else {
                    // Checked: every field→field coupling has its axis map.
                    let map = c.projections[k].as_ref().expect("checked axis map");
                    let axes = map
                        .axes
                        .iter()
                        .zip(ta)
                        .map(|(s, dst)| {
                            s.map(|s| {
                                let src = &sa[s];
                                ProjectedAxis {
                                    source: s,
                                    resample: (src != dst).then(|| resample(src, dst)),
                                }
                            })
                        })
                        .collect();
                    couplings.projections.push(Projection {
                        from: f,
                        to: t,
                        weight: w,
                        axes,
                        contract: cp.contract.as_ref().map_or(Contract::Sum, |c| c.0),
                    });
                }
            }
        }
    }

    let readouts = ir
        .readouts
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let axis = c.readout_axes[i];
            let dim = &fields[c.readout_fields[i].index()].axes[axis];
            ReadoutPlan {
                name: r.name.clone(),
                field: c.readout_fields[i],
                axis,
                tau: r.tau,
                init: r.init.unwrap_or(0.5 * (dim.min + dim.max)),
            }
        })
        .collect();
    let timings = ir
        .timings
        .iter()
        .map(|t| TimingPlan {
            name: t.name.clone(),
            params: t.params.clone(),
            reads: t.reads.map(|&s| sig(s)),
            x0: t.init,
        })
        .collect();
    let selects: Vec<SelectPlan> = c
        .select_order
        .iter()
        .map(|&i| {
            let s = &ir.selects[i.index()];
            SelectPlan {
                name: s.name.clone(),
                cases: s.cases.iter().map(|&(g, v)| (sig(g), sig(v))).collect(),
                default: sig(s.default),
            }
        })
        .collect();
    let grid = |g: &[DimIr]| -> Vec<DimPlan> {
        g.iter()
            .map(|d| DimPlan {
                name: d.name.clone(),
                min: d.min,
                max: d.max,
                samples: d.samples as usize,
                unit: d.unit.clone(),
            })
            .collect()
    };
    let arrays: Vec<ArraySensorPlan> = ir
        .sensors
        .iter()
        .zip(&c.sensor_grids)
        .filter(|(s, _)| !s.over.is_empty())
        .map(|(s, g)| ArraySensorPlan {
            name: s.name.clone(),
            unit: s.unit.clone(),
            axes: grid(g),
        })
        .collect();
    let pattern_inputs = c
        .patterns
        .iter()
        .map(|(to, j, si, map)| {
            let InputKind::Pattern {
                weight,
                gain,
                contract,
                ..
            } = &ir.fields[to.index()].inputs[*j].kind
            else {
                unreachable!("checked: a pattern input")
            };
            let sensor = ArrayId::new(sensor_ids[*si]);
            let src = &arrays[sensor.index()].axes;
            let dst = &fields[to.index()].axes;
            PatternInput {
                sensor,
                to: *to,
                weight: *weight,
                gain: gain.map(sig),
                axes: map
                    .iter()
                    .zip(dst)
                    .map(|(s, dst)| {
                        s.map(|s| ProjectedAxis {
                            source: s,
                            resample: (&src[s] != dst).then(|| resample(&src[s], dst)),
                        })
                    })
                    .collect(),
                contract: contract.unwrap_or_default(),
            }
        })
        .collect();
    let sensors = ir
        .sensors
        .iter()
        .filter(|s| s.over.is_empty())
        .map(|s| SensorPlan {
            name: s.name.clone(),
            unit: s.unit.clone(),
            stale: StalePolicy {
                hold_steps: s.hold as u32,
            },
            init: s.init,
        })
        .collect();
    let motors = ir
        .motors
        .iter()
        .map(|m| MotorPlan {
            name: m.name.clone(),
            unit: m.unit.clone(),
            source: sig(m.from),
        })
        .collect();
    Plan {
        name: ir.name.clone(),
        dt: ir.dt,
        nodes,
        fields,
        field_len: offset,
        node_inputs,
        field_inputs,
        couplings,
        readouts,
        timings,
        selects,
        sensors,
        arrays,
        pattern_inputs,
        motors,
        sources,
    }
}

fn width_in_samples(w: Width, dim: &DimPlan) -> f64 {
    match w {
        Width::Samples(s) => s,
        Width::Units(u) => u / dim.step(),
    }
}

/// Lower an input of a node (`axes` `None`) or of a field over `axes` with
/// their circular flags.
fn lower_input(
    sig: &impl Fn(SigId) -> Signal,
    i: &InputIr,
    axes: Option<(&[DimPlan], &[bool])>,
) -> Option<InputPlan> {
    Some(match &i.kind {
        InputKind::Constant(_) | InputKind::Pattern { .. } => return None,
        InputKind::Boost {
            signal,
            weight,
            sigmoid,
        } => InputPlan::Boost {
            signal: sig(*signal),
            weight: *weight,
            sigmoid: sigmoid.map(|(beta, x0)| Sigmoid { beta, x0 }),
        },
        InputKind::Gauss {
            centers,
            amplitude,
            widths,
            gain,
        } => {
            let (dims, circular) = axes?;
            match (dims, centers.as_slice()) {
                ([dim], [Some(center)]) => InputPlan::Gauss {
                    center: sig(*center),
                    amplitude: *amplitude,
                    sigma: width_in_samples(widths[0], dim),
                    circular: circular[0],
                    gain: gain.map(sig),
                },
                _ => {
                    let mut axes = [None; MAX_AXES];
                    for (a, c) in centers.iter().enumerate() {
                        axes[a] = c.map(|c| GaussAxis {
                            center: sig(c),
                            sigma: width_in_samples(widths[a], &dims[a]),
                            circular: circular[a],
                        });
                    }
                    InputPlan::GaussAxes {
                        axes,
                        amplitude: *amplitude,
                        gain: gain.map(sig),
                    }
                }
            }
        }
        InputKind::Near {
            a,
            b,
            within,
            weight,
        } => InputPlan::Near {
            a: sig(*a),
            b: sig(*b),
            within: *within,
            weight: *weight,
        },
        InputKind::Window {
            signal,
            above,
            below,
            weight,
        } => InputPlan::Window {
            signal: sig(*signal),
            above: sig(*above),
            below: sig(*below),
            weight: *weight,
        },
    })
}

/// Sample eq. 2.8's local part at integer offsets along each axis, truncate,
/// optionally normalise: the first axis's taps carry `c_exc`, every further
/// axis's are a unit Gaussian (summing to 1 when normalised), so the separable
/// product is `c_exc Π_a exp(−d_a²/2σ_a²)` (normalised as a whole).
fn kernel(k: &KernelIr, axes: &[DimPlan], circular: &[bool]) -> KernelPlan {
    let axes = axes
        .iter()
        .enumerate()
        .map(|(a, dim)| {
            let c_exc = if a == 0 { k.c_exc } else { 1.0 };
            axis_kernel(k, k.widths[a], c_exc, dim, circular[a])
        })
        .collect();
    KernelPlan {
        axes,
        global: k.c_inh,
        method: None,
    }
}

fn axis_kernel(
    k: &KernelIr,
    width: Width,
    c_exc: f64,
    dim: &DimPlan,
    circular: bool,
) -> AxisKernel {
    let sigma = width_in_samples(width, dim);
    let half = match k.truncate {
        Truncate::Widths(t) => (t * sigma).ceil(),
        Truncate::Samples(h) => h.round(),
    } as usize;
    // Beyond the field nothing is read: zero boundary needs at most n − 1 taps each
    // side; a circular kernel wider than the field would wrap onto itself, so it is
    // cut at half the field.
    let n = dim.samples;
    let half = if circular {
        half.min((n - 1) / 2)
    } else {
        half.min(n - 1)
    };
    let mut taps: Vec<f64> = (0..=2 * half)
        .map(|i| {
            let d = i as f64 - half as f64;
            (-d * d / (2.0 * sigma * sigma)).exp()
        })
        .collect();
    let scale = if k.normalize {
        let sum: f64 = taps.iter().sum();
        c_exc / sum
    } else {
        c_exc
    };
    for t in &mut taps {
        *t *= scale;
    }
    AxisKernel {
        taps,
        boundary: if circular {
            Boundary::Circular
        } else {
            Boundary::Zero
        },
    }
}

/// Linear interpolation of `src` samples at `dst` sample positions.
fn resample(src: &DimPlan, dst: &DimPlan) -> Vec<Option<(usize, f64)>> {
    let eps = 1e-9 * src.step().abs();
    (0..dst.samples)
        .map(|i| {
            let x = dst.position(i);
            let s = (x - src.min) / src.step();
            if x < src.min - eps || x > src.max + eps {
                None
            } else {
                let i0 = (s.floor().max(0.0) as usize).min(src.samples - 2);
                Some((i0, (s - i0 as f64).clamp(0.0, 1.0)))
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dim(min: f64, max: f64, n: usize) -> DimPlan {
        DimPlan {
            name: "x".into(),
            min,
            max,
            samples: n,
            unit: "m".into(),
        }
    }

    #[test]
    fn resampling_interpolates_and_zeroes_outside() {
        let r = resample(&dim(0.0, 1.0, 11), &dim(-0.5, 1.0, 4));
        assert_eq!(r[0], None);
        assert_eq!(r[1], Some((0, 0.0)));
        let (i0, frac) = r[2].unwrap();
        assert_eq!(i0, 5);
        assert!(frac.abs() < 1e-9);
        assert_eq!(r[3], Some((9, 1.0)));
    }
}
