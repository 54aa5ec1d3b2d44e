//! Workloads of `shared/reference/benchmarks.md`, shared by the bench targets: each
//! is an architecture file under `benches/workloads/` (written by
//! `benches/gen_workloads.py`), compiled by `dfc::compile` like any user file.
//!
//! W1 is dnf-composer's benchmark. dnf-composer also computes per-field statistics
//! every step (sum, norm, min, max, a stability flag, bump detection); we do NOT
//! compute norm, min, max, the stability flag or bump detection. We do compute
//! `Σ f` per field every step (the integrator needs it for global inhibition,
//! field→node couplings and readouts), and check every new sample for NaN/∞.

#![allow(dead_code, unreachable_pub)]

use dfc::Plan;
use dfc::plan::ConvMethod;

/// Compile `path` (relative to the crate root) or panic with its diagnostics.
pub fn compile(path: &str) -> Plan {
    let full = format!("{}/{path}", env!("CARGO_MANIFEST_DIR"));
    dfc::compile(&full).unwrap_or_else(|d| panic!("{path}:\n{}", d.render()))
}

/// W1 and W2, by name.
pub fn workloads() -> Vec<(String, Plan)> {
    let mut v = Vec::new();
    for size in ["1x100", "100x100", "1x1000"] {
        for noise in ["off", "on"] {
            let file = format!("benches/workloads/w1_{size}_noise_{noise}.toml");
            v.push((format!("w1/{size}/noise_{noise}"), compile(&file)));
        }
    }
    v.push((
        "w2/12x100+60".to_owned(),
        compile("benches/workloads/w2.toml"),
    ));
    v
}

/// Single-field workloads at N = 100, 1000, 10000, narrow (51 taps) and wide
/// (N/2 + 1 taps) kernels, each forced to the direct and to the FFT method (the
/// figures `conv::choose_method`'s crossover comes from).
pub fn single_fields() -> Vec<(String, Plan)> {
    let mut v = Vec::new();
    for n in [100usize, 1000, 10_000] {
        let mut taps = vec![51, n / 2 + 1];
        taps.dedup();
        for t in taps {
            let plan = compile(&format!("benches/workloads/field_n{n}_taps{t}.toml"));
            for method in [ConvMethod::Direct, ConvMethod::Fft] {
                let mut p = plan.clone();
                if let Some(k) = p.fields[0].kernel.as_mut() {
                    k.method = Some(method);
                }
                v.push((format!("field/n{n}/taps{t}/{method:?}"), p));
            }
        }
    }
    v
}

/// Fields over two and three axes (issue 26): F2 of ../shared/bench-dff (100 ×
/// 100) with the runtime's choice of method per axis and with FFT forced, and
/// a 40 × 40 × 20 field.
pub fn multi_axis() -> Vec<(String, Plan)> {
    let f2 = compile("benches/workloads/f2_100x100.toml");
    let mut fft = f2.clone();
    if let Some(k) = fft.fields[0].kernel.as_mut() {
        k.method = Some(ConvMethod::Fft);
    }
    vec![
        ("field2d/f2_100x100".to_owned(), f2),
        ("field2d/f2_100x100/Fft".to_owned(), fft),
        (
            "field3d/40x40x20".to_owned(),
            compile("benches/workloads/f3_40x40x20.toml"),
        ),
    ]
}

/// The catching architecture (`architectures/catching.toml`).
pub fn catching() -> Plan {
    compile("architectures/catching.toml")
}
