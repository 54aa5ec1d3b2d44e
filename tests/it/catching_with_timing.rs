//! The timing dynamics (eqs. 3.1–3.3, 3.8) driving the catching world through a
//! scripted sequencer in place of the neural architecture: the frequency rule with
//! the world's `b_tim` must catch the ball in time in every scenario but `reflect`,
//! where the arm returns to base.

use dfc::runtime::timing::{TimeRule, TimingInputs, TimingParams, TimingState, step};
use dfc::world::World;
use dfc::world::catching;

const DT: f64 = 0.02;
/// Fixed half-cycle time of the return to base, s.
const BACK: f64 = 0.6;

#[derive(PartialEq, Clone, Copy, Debug)]
enum Mode {
    Rest,
    Catch,
    Base,
}

struct Outcome {
    events: Vec<(f64, String)>,
    /// (t, commanded x)
    cmd: Vec<(f64, f64)>,
    final_arm_x: f64,
}

/// Length unit of eq. 3.2 for the catching movements, m (see the last test).
const LENGTH_SCALE: f64 = 0.05;

fn run(name: &str) -> Outcome {
    run_with(name, LENGTH_SCALE)
}

fn run_with(name: &str, len: f64) -> Outcome {
    let mut w = catching::open(Some(name), 0).unwrap();
    let base = w.params().arm.base_x;
    let p = TimingParams {
        rule: TimeRule::Frequency,
        length_scale: len,
        ..TimingParams::default()
    };
    let mut s = TimingState::at_rest(base);
    let mut mode = Mode::Rest;
    let mut sv = vec![0.0; 4];
    let mut cmd = Vec::new();
    let steps = (w.scenario().duration / DT).round() as usize;
    for _ in 0..steps {
        w.sense(&mut sv);
        let (catch_point, tim, catchable, arm_x) = (sv[0], sv[1], sv[2] > 0.0, sv[3]);
        // Sequencing: start a catch when the ball becomes catchable, go back to base
        // when it stops being so; each movement starts from the current position
        // (the 'update' EB, eq. 3.8, done at once here).
        let next = match (mode, catchable) {
            (Mode::Catch, false) => Mode::Base,
            (_, true) => Mode::Catch,
            (m, false) => m,
        };
        if next != mode {
            s = TimingState::at_rest(arm_x);
            mode = next;
        }
        let inp = match mode {
            Mode::Rest => TimingInputs {
                c_post: 1.0,
                c_hopf: 0.0,
                c_up: 0.0,
                target: base,
                current: arm_x,
                post: base,
                half_cycle: BACK,
                time_to_impact: 0.0,
                rule_gate: 0.0,
                rule_target: base,
            },
            Mode::Catch => TimingInputs {
                c_post: 0.0,
                c_hopf: 1.0,
                c_up: 0.0,
                target: catch_point,
                current: arm_x,
                post: catch_point,
                half_cycle: BACK,
                time_to_impact: tim,
                rule_gate: 1.0,
                rule_target: catch_point,
            },
            Mode::Base => TimingInputs {
                c_post: 0.0,
                c_hopf: 1.0,
                c_up: 0.0,
                target: base,
                current: arm_x,
                post: base,
                half_cycle: BACK,
                time_to_impact: 0.0,
                rule_gate: 0.0,
                rule_target: base,
            },
        };
        step(&p, &mut s, &inp, DT, [0.0; 2]);
        w.act(&[s.x]);
        cmd.push((w.time(), s.x));
        w.advance(DT).unwrap();
    }
    let mut ev = Vec::new();
    w.drain_events(&mut ev);
    w.sense(&mut sv);
    Outcome {
        events: ev.into_iter().map(|e| (e.t, e.name().to_owned())).collect(),
        cmd,
        final_arm_x: sv[3],
    }
}

fn event(o: &Outcome, name: &str) -> Option<f64> {
    o.events.iter().find(|e| e.1 == name).map(|e| e.0)
}

/// Largest command speed over `[from, to]`, m/s.
fn peak_speed(o: &Outcome, from: f64, to: f64) -> f64 {
    o.cmd
        .windows(2)
        .filter(|w| w[0].0 >= from && w[1].0 <= to)
        .map(|w| ((w[1].1 - w[0].1) / DT).abs())
        .fold(0.0, f64::max)
}

#[test]
fn frequency_rule_catches_the_falling_ball() {
    let o = run("success");
    let caught = event(&o, "caught").unwrap_or_else(|| panic!("{:?}", o.events));
    assert!((caught - 0.675).abs() < 1e-3);
    assert!(
        (o.final_arm_x - 0.25).abs() < 1e-3,
        "back at {}",
        o.final_arm_x
    );
}

#[test]
fn frequency_rule_accelerates_after_deviation_and_catches() {
    let o = run("deviate");
    assert!(event(&o, "caught").is_some(), "{:?}", o.events);
    let plain = run("success");
    let after = peak_speed(&o, 0.44, 0.68);
    let before = peak_speed(&plain, 0.44, 0.68);
    assert!(
        after > 1.1 * before,
        "deviated run peaks at {after:.3} m/s vs {before:.3} m/s"
    );
}

#[test]
fn reflection_aborts_and_returns_to_base() {
    let o = run("reflect");
    assert!(event(&o, "caught").is_none() && event(&o, "missed").is_none());
    assert!(
        (o.final_arm_x - 0.25).abs() < 1e-3,
        "back at {}",
        o.final_arm_x
    );
}

#[test]
fn reactivated_sequence_catches_the_second_fall() {
    let o = run("reactivate");
    let caught = event(&o, "caught").unwrap_or_else(|| panic!("{:?}", o.events));
    assert!((caught - 1.82).abs() < 0.01, "caught at {caught}");
}

/// The basket's x while the ball crossed its height (the last command before it).
fn basket_at_catch(o: &Outcome) -> (f64, f64) {
    let caught = event(o, "caught").unwrap_or_else(|| panic!("{:?}", o.events));
    let x = o.cmd.iter().rfind(|c| c.0 <= caught).unwrap().1;
    (caught, x)
}

#[test]
fn length_scale_lets_the_deviated_catch_reach_the_new_point() {
    // Thesis form, metres: the radius grows 0.10 -> 0.13 m at 0.42 s, but the
    // amplitude relaxes at 2 r² = 0.03 /s, so the basket stays about 2 cm short of
    // 0.51 m and the ball lands in it only thanks to its 3 cm half width.
    // The shift of the thesis's text, at 0.42 s (the shipped scenario shifts one
    // third into the architecture's movement, 0.53 s).
    let early = crate::common::scratch_file(
        "catching-with-timing",
        "deviate-042.toml",
        "description = \"shift at 0.42 s\"\nball_x = 0.45\nduration = 2.5\n[deviate]\nat = 0.42\nshift = 0.06\n",
    );
    let early = early.to_str().unwrap();
    let (_, x1) = basket_at_catch(&run_with(early, 1.0));
    assert!(0.51 - x1 > 0.015, "basket at {x1}");
    // Evaluated in units of 5 cm (stiffness 2 (r/L)² = 13.5 /s): within 1 cm.
    let (t, x) = basket_at_catch(&run_with(early, LENGTH_SCALE));
    assert!((x - 0.51).abs() < 0.01, "basket at {x}");
    assert!((t - 0.675).abs() < 1e-3);
    // The undisturbed catch is as good either way.
    let (_, x) = basket_at_catch(&run_with("success", 1.0));
    assert!((x - 0.45).abs() < 0.005, "basket at {x}");
}
