//! Golden-trace regression tests. Each test produces a trace and compares it
//! with its reference in `tests/golden/`; `DFC_BLESS=1 cargo test --test golden`
//! rewrites the references (review the `git diff` before committing).
//!
//! Until the runtime lands, the reference here is a scripted recording that goes
//! through the whole path a real run takes: recorder → MCAP file → reader →
//! downsampled comparison. Real runs (`architectures/*.toml` against the
//! catching world's scenarios) are added beside it the same way.

use crate::common::golden::{self, GoldenOptions, assert_golden};
use crate::common::{compile, repo};
use dfc::trace::{ChannelSpec, Group, Metadata, Options, Recorder, Selector, Trace};

/// A deterministic two-node, one-field recording written and read back as MCAP.
fn scripted_run() -> Trace {
    let path = std::env::temp_dir().join(format!("dfc-golden-run-{}.mcap", std::process::id()));
    let specs = vec![
        ChannelSpec::scalar("mtc.int", "1", Group::NODE),
        ChannelSpec::scalar("mtc.cos", "1", Group::NODE),
        ChannelSpec::vector("perc.field", 21, 0.0, 0.4),
        ChannelSpec::scalar(
            "ball.catch_point",
            "m",
            Group::Element(dfc::plan::ElementKind::Sensor),
        ),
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

/// Run `arch` (a path) against the catching world's `scenario` for the scenario's
/// duration with noise seed 1, recording nodes and ports, and read the trace back.
fn catching_run(arch: &std::path::Path, scenario: &str, tag: &str) -> Trace {
    let options = Options {
        // Nodes and ports: the fields are summarised by the events they cause.
        select: vec![
            "task".into(),
            "mtc.*".into(),
            "mtb.*".into(),
            "mm.*.int".into(),
            "mm.*.cos".into(),
            "mm.*.prec".into(),
            "mm.*.sup".into(),
            "ball.*".into(),
            "arm.*".into(),
        ],
        ..Options::default()
    };
    crate::common::catching_run(&compile(arch), scenario, 1, options, tag)
}

fn catching_opts() -> GoldenOptions {
    GoldenOptions {
        every: 5,
        atol: 1e-6,
        rtol: 1e-6,
        ..GoldenOptions::default()
    }
}

fn shipped_catching() -> std::path::PathBuf {
    repo("architectures/catching.toml")
}

#[test]
fn catching_scenarios_match_their_golden_references() {
    for scenario in ["success", "reflect", "reactivate", "deviate"] {
        let trace = catching_run(&shipped_catching(), scenario, "shipped");
        assert_golden(&format!("catching-{scenario}"), &trace, &catching_opts());
    }
}

#[test]
fn changing_one_weight_fails_the_regression_test_readably() {
    // A copy of architectures/ with the perceptual precondition's release weight
    // changed from -2 to -1.
    let src = repo("architectures");
    let dir = crate::common::scratch("golden-weight");
    std::fs::create_dir_all(dir.join("lib")).unwrap();
    for e in std::fs::read_dir(src.join("lib")).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, dir.join("lib").join(p.file_name().unwrap())).unwrap();
    }
    let text = std::fs::read_to_string(src.join("catching.toml")).unwrap();
    assert!(text.contains("release = -2.0"));
    std::fs::write(
        dir.join("catching.toml"),
        text.replacen("release = -2.0", "release = -1.0", 1),
    )
    .unwrap();
    let trace = catching_run(&dir.join("catching.toml"), "success", "changed");
    let err = golden::check_with(
        &golden::golden_path("catching-success"),
        &trace,
        &catching_opts(),
        false,
    )
    .expect_err("a changed weight must change the run");
    let report = err.to_string();
    assert!(
        report.contains("mtc.perc"),
        "the report names the channel that moved:\n{report}"
    );
    assert!(report.lines().count() >= 2, "{report}");
    eprintln!("{report}");
}
