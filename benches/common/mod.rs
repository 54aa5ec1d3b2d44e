//! Workloads of `shared/reference/benchmarks.md`, shared by the bench targets.
//!
//! W1 is dnf-composer's benchmark. dnf-composer also computes per-field statistics
//! every step (sum, norm, min, max, a stability flag, bump detection); we do NOT
//! compute norm, min, max, the stability flag or bump detection. We do compute
//! `Σ f` per field every step (the integrator needs it for global inhibition,
//! field→node couplings and readouts), and check every new sample for NaN/∞.

#![allow(dead_code)]

use dfc::Plan;
use dfc::plan::{
    Boundary, ConvMethod, Coupling, Couplings, DimPlan, Dynamics, FieldPlan, InputPlan, KernelPlan,
    NodePlan, Sigmoid, Signal, TargetedInput,
};

fn gauss_taps(c: f64, sigma: f64, half: usize, normalise: bool) -> Vec<f64> {
    let mut t: Vec<f64> = (0..=2 * half)
        .map(|k| {
            let d = k as f64 - half as f64;
            (-d * d / (2.0 * sigma * sigma)).exp()
        })
        .collect();
    if normalise {
        let s: f64 = t.iter().sum();
        t.iter_mut().for_each(|w| *w /= s);
    }
    t.iter_mut().for_each(|w| *w *= c);
    t
}

fn empty(name: &str, dt: f64) -> Plan {
    Plan {
        name: name.into(),
        dt,
        nodes: vec![],
        fields: vec![],
        field_len: 0,
        node_inputs: vec![],
        field_inputs: vec![],
        couplings: Couplings::default(),
        readouts: vec![],
        timings: vec![],
        selects: vec![],
        sensors: vec![],
        motors: vec![],
        sources: vec![],
    }
}

#[allow(clippy::too_many_arguments)]
fn add_field(
    p: &mut Plan,
    name: &str,
    n: usize,
    tau: f64,
    h: f64,
    beta: f64,
    noise: f64,
    kernel: Option<KernelPlan>,
) -> u32 {
    let offset = p.field_len;
    p.fields.push(FieldPlan {
        name: name.into(),
        offset,
        dim: DimPlan {
            name: "x".into(),
            min: 0.0,
            max: (n - 1) as f64,
            samples: n,
            unit: "1".into(),
        },
        dyn_: Dynamics {
            tau,
            bias: h,
            sigmoid: Sigmoid { beta, x0: 0.0 },
            noise,
        },
        kernel,
        u0: h,
    });
    p.field_len += n;
    (p.fields.len() - 1) as u32
}

/// W1: `fields` independent circular fields of `n` cells (benchmarks.md).
pub fn w1(fields: usize, n: usize, noise: bool) -> Plan {
    let mut p = empty("w1", 25.0);
    for i in 0..fields {
        let k = KernelPlan {
            taps: gauss_taps(5.0, 3.0, 15, true),
            global: 0.0,
            boundary: Boundary::Circular,
            method: ConvMethod::Direct,
        };
        let f = add_field(
            &mut p,
            &format!("f{i}"),
            n,
            25.0,
            -5.0,
            100.0,
            if noise { 0.1 } else { 0.0 },
            Some(k),
        );
        p.field_inputs.push(TargetedInput {
            target: f,
            input: InputPlan::Gauss {
                center: Signal::Const((2 * i + 1) as f64 * n as f64 / (2 * fields) as f64),
                amplitude: 10.0,
                sigma: 5.0,
                circular: true,
                gain: None,
            },
        });
    }
    p
}

/// W2: 12 fields × 100 samples and 60 densely coupled nodes.
pub fn w2() -> Plan {
    let mut p = empty("w2", 0.02);
    for i in 0..12 {
        let k = KernelPlan {
            taps: gauss_taps(5.0, 5.0, 25, false),
            global: 0.2,
            boundary: Boundary::Zero,
            method: ConvMethod::Direct,
        };
        let f = add_field(
            &mut p,
            &format!("f{i}"),
            100,
            0.1,
            -5.0,
            4.0,
            0.005,
            Some(k),
        );
        p.field_inputs.push(TargetedInput {
            target: f,
            input: InputPlan::Gauss {
                center: Signal::Const(50.0),
                amplitude: 6.0,
                sigma: 5.0,
                circular: false,
                gain: None,
            },
        });
    }
    for i in 0..60u32 {
        p.nodes.push(NodePlan {
            name: format!("n{i}"),
            dyn_: Dynamics {
                tau: 0.1,
                bias: -5.0,
                sigmoid: Sigmoid { beta: 4.0, x0: 0.0 },
                noise: 0.005,
            },
            u0: -5.0,
        });
        for j in 0..60u32 {
            let w = if i == j {
                6.0
            } else {
                -0.5 / 60.0 * f64::from(1 + (i * 7 + j) % 5)
            };
            p.couplings.node_node.push(Coupling {
                from: j,
                to: i,
                weight: w,
            });
        }
        // Each field drives five nodes (peak detectors); each node boosts one field.
        p.couplings.field_node.push(Coupling {
            from: i / 5,
            to: i,
            weight: 0.1,
        });
        p.couplings.node_field.push(Coupling {
            from: i,
            to: i % 12,
            weight: 0.5,
        });
        p.node_inputs.push(TargetedInput {
            target: i,
            input: InputPlan::Boost {
                signal: Signal::Const(f64::from(i % 3)),
                weight: 2.0,
                sigmoid: None,
            },
        });
    }
    p
}

/// One field of `n` samples with a `taps`-tap kernel, zero ends, noise on.
pub fn single(n: usize, half: usize, method: ConvMethod) -> Plan {
    let mut p = empty("single", 0.02);
    let sigma = (half as f64 / 5.0).max(1.0);
    let k = KernelPlan {
        taps: gauss_taps(5.0, sigma, half, false),
        global: 0.2,
        boundary: Boundary::Zero,
        method,
    };
    let f = add_field(&mut p, "f", n, 0.1, -5.0, 4.0, 0.005, Some(k));
    p.field_inputs.push(TargetedInput {
        target: f,
        input: InputPlan::Gauss {
            center: Signal::Const(n as f64 / 2.0),
            amplitude: 6.0,
            sigma: 5.0,
            circular: false,
            gain: None,
        },
    });
    p
}

/// The W1/W2 workloads by name.
pub fn workloads() -> Vec<(String, Plan)> {
    let mut v = Vec::new();
    for (fields, n) in [(1, 100), (100, 100), (1, 1000)] {
        for noise in [false, true] {
            let id = format!("w1/{fields}x{n}/noise_{}", if noise { "on" } else { "off" });
            v.push((id, w1(fields, n, noise)));
        }
    }
    v.push(("w2/12x100+60".to_owned(), w2()));
    v
}

/// Single-field workloads `(n, taps, method)`: narrow (51 taps) and wide (n/2 + 1).
pub fn single_fields() -> Vec<(String, Plan)> {
    let mut v = Vec::new();
    for n in [100usize, 1000, 10_000] {
        for half in [25usize, n / 4] {
            for method in [ConvMethod::Direct, ConvMethod::Fft] {
                let id = format!("field/n{n}/taps{}/{method:?}", 2 * half + 1);
                v.push((id, single(n, half, method)));
            }
        }
    }
    v
}
