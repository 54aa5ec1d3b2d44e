//! Behaviour of the integrator on small hand-built plans.

use dfc::Plan;
use dfc::plan::{
    Boundary, ConvMethod, DimPlan, Dynamics, ElementKind, FieldId, InputPlan, KernelPlan, NodeId,
    PlanBuilder, SelectId, SensorId, Signal, TimeRule, TimingParams, TimingPlan, TimingReads,
    TimingVar,
};
use dfc::runtime::{Simulation, StepError};

fn empty(dt: f64) -> PlanBuilder {
    Plan::builder("t", dt)
}

fn dynamics(tau: f64, h: f64, noise: f64) -> Dynamics {
    Dynamics::new(tau, h, 4.0, noise)
}

fn node(p: &mut PlanBuilder, name: &str, tau: f64, h: f64, noise: f64) -> NodeId {
    p.node(name, dynamics(tau, h, noise))
}

fn kernel(
    c_exc: f64,
    sigma: f64,
    half: usize,
    c_inh: f64,
    boundary: Boundary,
    method: ConvMethod,
) -> KernelPlan {
    KernelPlan::one(
        (0..=2 * half)
            .map(|k| {
                let d = k as f64 - half as f64;
                c_exc * (-d * d / (2.0 * sigma * sigma)).exp()
            })
            .collect(),
        c_inh,
        boundary,
        Some(method),
    )
}

fn field(
    p: &mut PlanBuilder,
    name: &str,
    n: usize,
    tau: f64,
    h: f64,
    noise: f64,
    k: Option<KernelPlan>,
) -> FieldId {
    let dim = DimPlan::new("x", 0.0, 2.0, n, "m");
    p.field(name, dim, dynamics(tau, h, noise), k)
}

fn sensor(p: &mut PlanBuilder, name: &str, init: f64, hold: u32) -> SensorId {
    p.sensor(name, "1", init, hold)
}

fn gauss(
    p: &mut PlanBuilder,
    target: FieldId,
    center: Signal,
    amplitude: f64,
    sigma: f64,
    gain: Option<Signal>,
) {
    p.field_input(
        target,
        InputPlan::Gauss {
            center,
            amplitude,
            sigma,
            circular: false,
            gain,
        },
    );
}

fn boost(signal: Signal, weight: f64) -> InputPlan {
    InputPlan::Boost {
        signal,
        weight,
        sigmoid: None,
    }
}

/// A timing system reading constants except where `reads` says otherwise.
fn timing(name: &str, params: TimingParams, reads: TimingReads<Signal>) -> TimingPlan {
    TimingPlan {
        name: name.into(),
        params,
        reads,
        x0: 0.0,
    }
}

fn reads(c_hopf: Signal, target: Signal, half_cycle: f64, rule_gate: f64) -> TimingReads<Signal> {
    TimingReads {
        c_post: Signal::Const(0.0),
        c_hopf,
        c_up: Signal::Const(0.0),
        target,
        current: Signal::Const(0.0),
        post: Signal::Const(0.0),
        half_cycle: Signal::Const(half_cycle),
        time_to_impact: Signal::Const(half_cycle),
        rule_gate: Signal::Const(rule_gate),
        rule_target: target,
    }
}

/// A plan that exercises every element kind with noise on.
fn everything() -> Plan {
    let mut p = empty(0.01);
    let s = sensor(&mut p, "s", 0.7, 5);
    let a = node(&mut p, "a", 0.1, -1.0, 0.05);
    let b = node(&mut p, "b", 0.05, -2.0, 0.02);
    let f = field(
        &mut p,
        "f",
        61,
        0.1,
        -3.0,
        0.05,
        Some(kernel(
            1.5,
            3.0,
            12,
            0.05,
            Boundary::Zero,
            ConvMethod::Direct,
        )),
    );
    let g = field(
        &mut p,
        "g",
        61,
        0.2,
        -2.0,
        0.01,
        Some(kernel(
            1.0,
            4.0,
            40,
            0.0,
            Boundary::Circular,
            ConvMethod::Fft,
        )),
    );
    gauss(
        &mut p,
        f,
        Signal::Sensor(s),
        5.0,
        3.0,
        Some(Signal::NodeOutput(a)),
    );
    p.node_node(a, a, 2.0);
    p.node_node(a, b, 3.0);
    p.field_node(f, b, 0.2);
    p.node_field(b, g, 1.0);
    p.field_field(f, g, 2.0, None);
    p.node_input(a, boost(Signal::Sensor(s), 3.0));
    let r = p.readout("r", f, 0.05, 0.0);
    let sel = p.select(
        "sel",
        vec![(Signal::NodeOutput(b), Signal::Readout(r))],
        Signal::Const(0.0),
    );
    let params = TimingParams {
        noise: 0.01,
        ..TimingParams::default()
    };
    let tm = p.timing(timing(
        "tm",
        params,
        reads(Signal::NodeOutput(b), Signal::Select(sel), 1.0, 1.0),
    ));
    p.motor("m", "m", Signal::Timing(tm, TimingVar::X));
    p.finish()
}

fn run_bits(plan: &Plan, seed: u64, steps: usize) -> (Vec<u64>, Vec<u64>) {
    let mut sim = Simulation::new(plan, seed).expect("plan");
    let mut motors = Vec::new();
    for k in 0..steps {
        // A sensor that drifts, with dropouts.
        let v = if k % 7 == 3 {
            f64::NAN
        } else {
            0.5 + 0.001 * k as f64
        };
        sim.set_sensors(&[v]).expect("sensors");
        sim.step().expect("step");
        motors.push(sim.motors()[0].to_bits());
    }
    (sim.state_bits(), motors)
}

#[test]
fn same_seed_same_bits_other_seed_other_bits() {
    let plan = everything();
    let a = run_bits(&plan, 42, 400);
    let b = run_bits(&plan, 42, 400);
    assert_eq!(a, b, "two runs with one seed differ");
    let c = run_bits(&plan, 43, 400);
    assert_ne!(a.0, c.0, "the seed does not reach the noise");
    // A clone is a snapshot: continuing it gives the same future.
    let mut sim = Simulation::new(&plan, 7).expect("plan");
    for _ in 0..50 {
        sim.step().expect("step");
    }
    let mut snap = sim.clone();
    for _ in 0..50 {
        sim.step().expect("step");
        snap.step().expect("step");
    }
    assert_eq!(sim.state_bits(), snap.state_bits());
}

#[test]
fn node_turns_on_only_when_input_exceeds_resting_level() {
    for (input, on) in [(3.0, true), (1.5, false)] {
        let mut p = empty(0.005);
        let n = node(&mut p, "n", 0.05, -2.0, 0.0);
        p.node_input(n, boost(Signal::Const(input), 1.0));
        let mut sim = Simulation::new(&p.finish(), 0).expect("plan");
        for _ in 0..200 {
            sim.step().expect("step");
        }
        let u = sim.node_activations()[0];
        // Fixed point u* = h + input (no self-excitation).
        assert!((u - (input - 2.0)).abs() < 1e-6, "u = {u}");
        assert_eq!(
            sim.node_outputs()[0] > 0.5,
            on,
            "input {input}: f = {}",
            sim.node_outputs()[0]
        );
    }
}

/// Fig. 2.5: a sub-threshold input leaves the field below 0 (a); a stronger one
/// makes a peak through the detection instability (b); back at the level of (a),
/// the self-stabilised peak stays (c).
#[test]
fn field_peak_forms_and_is_kept_after_the_input_drops() {
    let mut p = empty(0.01);
    let gain = sensor(&mut p, "gain", 0.0, 0);
    let f = field(
        &mut p,
        "f",
        101,
        0.1,
        -5.0,
        0.0,
        Some(kernel(
            1.0,
            4.0,
            20,
            0.1,
            Boundary::Zero,
            ConvMethod::Direct,
        )),
    );
    // Centre at x = 1.0 m, i.e. sample 50 (the dimension spans 0..2 m).
    gauss(
        &mut p,
        f,
        Signal::Const(1.0),
        1.0,
        4.0,
        Some(Signal::Sensor(gain)),
    );
    let mut sim = Simulation::new(&p.finish(), 0).expect("plan");
    let phase = |sim: &mut Simulation, g: f64| {
        for _ in 0..300 {
            sim.set_sensors(&[g]).expect("sensor");
            sim.step().expect("step");
        }
        sim.field(dfc::plan::FieldId::new(0)).to_vec()
    };
    let a = phase(&mut sim, 3.0);
    assert!(
        a.iter().all(|&u| u < 0.0),
        "(a) sub-threshold, max {}",
        max(&a)
    );
    assert!(
        (a[50] - (-2.0)).abs() < 0.2,
        "(a) input-driven, u[50] = {}",
        a[50]
    );
    let b = phase(&mut sim, 7.0);
    assert!(b[50] > 0.5, "(b) no peak: u[50] = {}", b[50]);
    assert!(
        b[0] < -3.0 && b[100] < -3.0,
        "(b) not localised: {} {}",
        b[0],
        b[100]
    );
    let c = phase(&mut sim, 3.0);
    assert!(c[50] > 0.5, "(c) peak lost: u[50] = {}", c[50]);
    assert!(
        c[0] < -3.0 && c[100] < -3.0,
        "(c) spread: {} {}",
        c[0],
        c[100]
    );
    let argmax = c
        .iter()
        .enumerate()
        .max_by(|x, y| x.1.total_cmp(y.1))
        .map(|(i, _)| i);
    assert_eq!(argmax, Some(50));
}

fn max(x: &[f64]) -> f64 {
    x.iter().copied().fold(f64::NEG_INFINITY, f64::max)
}

#[test]
fn readout_settles_on_the_peak_without_overshoot() {
    let mut p = empty(0.01);
    let f = field(&mut p, "f", 101, 0.1, -5.0, 0.0, None);
    // Peak at x = 1.5 m (sample 75).
    gauss(&mut p, f, Signal::Const(1.5), 10.0, 3.0, None);
    // τ much shorter than dt·Σf: Euler would overshoot and oscillate.
    p.readout("r", f, 0.001, 0.0);
    let mut sim = Simulation::new(&p.finish(), 0).expect("plan");
    let mut prev = 0.0;
    for _ in 0..200 {
        sim.step().expect("step");
        let x = sim.readouts()[0];
        assert!(x <= 1.5 + 1e-9, "overshoot: {x}");
        assert!(x >= prev - 1e-12, "not monotone: {prev} → {x}");
        prev = x;
    }
    assert!((prev - 1.5).abs() < 1e-6, "readout {prev}");
}

#[test]
fn stale_sensor_holds_then_stops_with_its_name() {
    let mut p = empty(0.02);
    sensor(&mut p, "ball.x", 0.0, 3);
    let mut sim = Simulation::new(&p.finish(), 0).expect("plan");
    sim.set_sensors(&[1.25]).expect("fresh");
    sim.step().expect("step");
    // Two dropouts, a fresh value: the counter resets.
    for _ in 0..2 {
        sim.set_sensors(&[f64::NAN]).expect("held");
        assert_eq!(sim.sensors()[0], 1.25);
        sim.step().expect("step");
    }
    sim.set_sensors(&[2.0]).expect("fresh");
    sim.step().expect("step");
    for k in 0..3 {
        sim.set_sensors(&[f64::NAN])
            .unwrap_or_else(|e| panic!("hold {k}: {e}"));
        assert_eq!(sim.sensors()[0], 2.0);
        sim.step().expect("step");
    }
    let e = sim.set_sensors(&[f64::NAN]).expect_err("fourth dropout");
    match &e {
        StepError::StaleSensor {
            name,
            steps,
            hold,
            t,
        } => {
            assert_eq!(name, "ball.x");
            assert_eq!((*steps, *hold), (4, 3));
            assert!((t - 7.0 * 0.02).abs() < 1e-12, "t = {t}");
        }
        other => panic!("{other:?}"),
    }
    assert!(e.to_string().contains("ball.x"), "{e}");
}

#[test]
fn non_finite_value_names_element_sample_and_time() {
    let mut p = empty(0.01);
    field(&mut p, "quiet", 20, 0.1, -5.0, 0.0, None);
    let f = field(&mut p, "loud", 41, 0.01, -5.0, 0.0, None);
    // Two inputs at the largest amplitude overflow only at their shared centre,
    // sample 30 (x = 1.5 m).
    for _ in 0..2 {
        gauss(&mut p, f, Signal::Const(1.5), f64::MAX, 0.3, None);
    }
    let mut sim = Simulation::new(&p.finish(), 0).expect("plan");
    let e = sim.step().expect_err("overflow");
    match &e {
        StepError::NonFinite {
            kind,
            name,
            sample,
            t,
            ..
        } => {
            assert_eq!(*kind, ElementKind::Field);
            assert_eq!(name, "loud");
            assert_eq!(*sample, Some(30));
            assert!((t - 0.01).abs() < 1e-15);
        }
        other => panic!("{other:?}"),
    }
    let msg = e.to_string();
    assert!(
        msg.contains("field `loud` at sample 30") && msg.contains("t = 0.01"),
        "{msg}"
    );

    let mut p = empty(0.01);
    let n = node(&mut p, "runaway", 0.01, 0.0, 0.0);
    p.node_input(n, boost(Signal::Const(f64::INFINITY), 1.0));
    let e = Simulation::new(&p.finish(), 0)
        .expect("plan")
        .step()
        .expect_err("inf");
    assert!(
        e.to_string()
            .starts_with("node `runaway` became non-finite"),
        "{e}"
    );
}

#[test]
fn fft_and_direct_give_the_same_field_dynamics() {
    for boundary in [Boundary::Zero, Boundary::Circular] {
        let run = |method| {
            let mut p = empty(0.01);
            let f = field(
                &mut p,
                "f",
                120,
                0.1,
                -3.0,
                0.1,
                Some(kernel(1.2, 5.0, 25, 0.05, boundary, method)),
            );
            gauss(&mut p, f, Signal::Const(0.4), 6.0, 5.0, None);
            let mut sim = Simulation::new(&p.finish(), 9).expect("plan");
            sim.step().expect("step");
            let one = sim.field(dfc::plan::FieldId::new(0)).to_vec();
            for _ in 0..99 {
                sim.step().expect("step");
            }
            (one, sim.field(dfc::plan::FieldId::new(0)).to_vec())
        };
        let (d1, d100) = run(ConvMethod::Direct);
        let (f1, f100) = run(ConvMethod::Fft);
        for (a, b) in d1.iter().zip(&f1) {
            assert!((a - b).abs() < 1e-12, "{boundary:?} step 1: {a} vs {b}");
        }
        for (a, b) in d100.iter().zip(&f100) {
            assert!((a - b).abs() < 1e-9, "{boundary:?} step 100: {a} vs {b}");
        }
    }
}

#[test]
fn timing_system_reads_its_signals_and_drives_a_motor() {
    let mut p = empty(0.01);
    let params = TimingParams {
        rule: TimeRule::Fixed,
        ..TimingParams::default()
    };
    let tm = p.timing(timing(
        "tm",
        params,
        reads(Signal::Const(1.0), Signal::Const(2.0), 3.0, 0.0),
    ));
    p.motor("x", "m", Signal::Timing(tm, TimingVar::X));
    let mut sim = Simulation::new(&p.finish(), 0).expect("plan");
    for _ in 0..300 {
        sim.step().expect("step");
    }
    // Fig. 3.1: a 3 s half cycle carries x from 0 to 2.
    assert!(
        (sim.motors()[0] - 2.0).abs() < 0.01,
        "x = {}",
        sim.motors()[0]
    );
    assert_eq!(sim.motors()[0], sim.timings()[0].x);
}

#[test]
fn bad_plans_are_errors_not_panics() {
    let mut p = empty(0.01);
    p.select(
        "s",
        vec![(Signal::Select(SelectId::new(0)), Signal::Const(1.0))],
        Signal::Const(0.0),
    );
    let e = Simulation::new(&p.finish(), 0).expect_err("self-reading select");
    assert!(e.to_string().contains("select `s`"), "{e}");
    let mut p = empty(0.01);
    p.motor("m", "1", Signal::NodeOutput(NodeId::new(3)));
    assert!(Simulation::new(&p.finish(), 0).is_err());
}

#[test]
fn every_instruction_set_gives_the_same_bits() {
    use dfc::runtime::Isa;
    let plan = everything();
    let run = |isa| {
        let mut sim = Simulation::new(&plan, 5).expect("plan");
        sim.set_isa(isa);
        for _ in 0..300 {
            sim.step().expect("step");
        }
        (sim.isa(), sim.state_bits())
    };
    let (_, base) = run(Isa::Baseline);
    for isa in [Isa::Avx2, Isa::Avx512] {
        let (used, bits) = run(isa);
        assert_eq!(bits, base, "{used:?} differs from the baseline");
    }
}

#[test]
fn selects_blend_gated_cases_with_the_default() {
    let mut p = empty(0.01);
    let mut sel = |cases: Vec<(f64, f64)>| {
        let cases = cases
            .into_iter()
            .map(|(g, v)| (Signal::Const(g), Signal::Const(v)))
            .collect();
        p.select("s", cases, Signal::Const(-1.0))
    };
    // Σg = 0.8 → w0 = 0.2: (0.3·10 + 0.5·20 − 0.2) / 1.0.
    let first = sel(vec![(0.3, 10.0), (0.5, 20.0)]);
    // Σg = 1.5 → w0 = 0: (9 + 12) / 1.5.
    sel(vec![(0.9, 10.0), (0.6, 20.0)]);
    // No gate on: the default.
    sel(vec![(0.0, 10.0)]);
    // A later select reads an earlier one.
    p.select(
        "t",
        vec![(Signal::Const(1.0), Signal::Select(first))],
        Signal::Const(0.0),
    );
    let sim = Simulation::new(&p.finish(), 0).expect("plan");
    let s = sim.selects();
    assert!((s[0] - 12.8).abs() < 1e-12, "{}", s[0]);
    assert!((s[1] - 14.0).abs() < 1e-12, "{}", s[1]);
    assert_eq!(s[2], -1.0);
    assert_eq!(s[3], s[0]);
}

/// The convention of `noise` (src/plan/noise.rs): a node at rest, far below
/// threshold, fluctuates with the stationary s.d. q/√(2τ − dt) of the
/// Euler–Maruyama update — not the continuous-time q/√(2τ) when dt is near τ.
#[test]
fn noise_gives_the_stationary_sd_the_docs_state() {
    let dt = 0.02;
    for tau in [0.022, 0.1] {
        let q = 0.2;
        let mut p = empty(dt);
        node(&mut p, "n", tau, -50.0, q);
        let plan = p.finish();
        let mut sim = Simulation::new(&plan, 7).unwrap();
        for _ in 0..200 {
            sim.step().unwrap();
        }
        let (mut s, mut s2, n) = (0.0, 0.0, 100_000);
        for _ in 0..n {
            sim.step().unwrap();
            let e = sim.node_activations()[0] + 50.0;
            s += e;
            s2 += e * e;
        }
        let mean = s / n as f64;
        let sd = (s2 / n as f64 - mean * mean).sqrt();
        let want = dfc::plan::noise::stationary_sd(q, tau, dt);
        assert!(
            (sd / want - 1.0).abs() < 0.03,
            "τ = {tau}: measured s.d. {sd:.4}, formula {want:.4}"
        );
        if tau < 0.05 {
            let ou = q / (2.0 * tau).sqrt();
            assert!((sd / ou - 1.0).abs() > 0.2, "the test tells them apart");
        }
    }
}

/// The ignition estimate points the right way: a node it expects to ignite many
/// times within the run does switch on, one it does not report stays at rest.
#[test]
fn noise_ignites_what_the_estimate_says_and_nothing_else() {
    let dt = 0.02;
    let build = |noise: f64| {
        let mut p = empty(dt);
        let n = p.node("n", Dynamics::new(0.1, -2.0, 5.0, noise));
        p.node_node(n, n, 4.0);
        p.finish()
    };
    let duration = 10.0;
    let loud = build(0.6);
    let ig = dfc::plan::noise::ignitions(&loud, duration);
    assert_eq!(ig.len(), 1, "{ig:?}");
    assert!(ig[0].expected > 5.0, "{ig:?}");
    assert!(ig[0].describe(duration).contains("node 'n'"));
    let quiet = build(0.05);
    assert!(dfc::plan::noise::ignitions(&quiet, duration).is_empty());
    let steps = (duration / dt) as usize;
    for seed in 1..=5 {
        let ignites = |plan: &dfc::Plan| {
            let mut sim = Simulation::new(plan, seed).unwrap();
            (0..steps).any(|_| {
                sim.step().unwrap();
                sim.node_activations()[0] > 1.0
            })
        };
        assert!(ignites(&loud), "seed {seed}: expected to ignite");
        assert!(!ignites(&quiet), "seed {seed}: expected to stay at rest");
    }
}
