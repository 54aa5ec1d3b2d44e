//! Golden-trace regression tests. Each test produces a trace and compares it
//! with its reference in `tests/golden/`; `DFC_BLESS=1 cargo test --test golden`
//! rewrites the references (review the `git diff` before committing).
//!
//! Until the runtime lands, the reference here is a scripted recording that goes
//! through the whole path a real run takes: recorder → MCAP file → reader →
//! downsampled comparison. Real runs (`architectures/*.toml` against the
//! catching world's scenarios) are added beside it the same way.

use dfc::trace::golden::{GoldenOptions, assert_golden};
use dfc::trace::{ChannelSpec, Group, Metadata, Options, Recorder, Selector, Trace};

/// A deterministic two-node, one-field recording written and read back as MCAP.
fn scripted_run() -> Trace {
    let path = std::env::temp_dir().join(format!("dfc-golden-run-{}.mcap", std::process::id()));
    let specs = vec![
        ChannelSpec::scalar("mtc.int", "1", Group::Node),
        ChannelSpec::scalar("mtc.cos", "1", Group::Node),
        ChannelSpec::vector("perc.field", 21, 0.0, 0.4),
        ChannelSpec::scalar("ball.catch_point", "m", Group::Port),
    ];
    let mut rec = Recorder::create(&path, &Metadata::default(), specs, Options::default()).unwrap();
    // Two coupled relaxation equations, Euler-integrated: int follows a boost
    // switched on at 0.2 s, cos follows int; a field peak tracks the catch point.
    let (dt, tau) = (0.01, 0.05);
    let (mut int, mut cos) = (-2.0f64, -2.0f64);
    let mut field = [-2.0; 21];
    for k in 0..150 {
        let t = k as f64 * dt;
        let catch = 0.1 + 0.1 * t;
        let boost = if t >= 0.2 { 4.0 } else { 0.0 };
        let f = |u: f64| 1.0 / (1.0 + (-4.0 * u).exp());
        int += dt / tau * (-int - 2.0 + boost);
        cos += dt / tau * (-cos - 2.0 + 3.5 * f(int) * (t - 0.5).max(0.0) * 4.0);
        for (i, u) in field.iter_mut().enumerate() {
            let x = 0.02 * i as f64;
            let input = 3.0 * f(int) * (-(x - catch).powi(2) / (2.0 * 0.03f64.powi(2))).exp();
            *u += dt / tau * (-*u - 2.0 + input);
        }
        let vals = [int, cos, catch];
        rec.record(t, |i| match i {
            0 => &vals[0..1],
            1 => &vals[1..2],
            2 => &field[..],
            _ => &vals[2..3],
        })
        .unwrap();
        if k == 120 {
            rec.event(t, "world", "caught", "at 0.22 m").unwrap();
        }
    }
    rec.finish().unwrap();
    let trace = Trace::open(&path).unwrap();
    let _ = std::fs::remove_file(&path);
    trace
}

#[test]
fn scripted_run_matches_its_golden_reference() {
    let opts = GoldenOptions {
        every: 10,
        channels: Selector::default(),
        atol: 1e-9,
        rtol: 1e-9,
        ..GoldenOptions::default()
    };
    assert_golden("scripted-run", &scripted_run(), &opts);
}
