//! The timed-movement experiments of thesis Figs. 3.1–3.8 (definitions in
//! `dfc::runtime::timing::experiments`), checked for arrival time and position
//! error within the tolerances stated in docs/timing.md.

use dfc::thesis::timing_experiments::{
    DT, Figure, KICK_FACTOR, MT, Outcome, Trace, figure, peak_velocity, run_figure,
};

fn fig(id: &str) -> (Figure, Vec<(Trace, Outcome)>) {
    let f = figure(id).expect("figure defined");
    let runs = run_figure(&f);
    (f, runs)
}

/// Every realization of the figure arrives within `dt` seconds of `MT` and within
/// `err` of its final target.
fn all_on_time(id: &str, dt: f64, err: f64) {
    let (f, runs) = fig(id);
    for (spec, (_, o)) in f.runs.iter().zip(&runs) {
        assert!(
            (o.movement_time - MT).abs() <= dt,
            "Fig. {id} '{}': arrived after {:.3} s, want {MT} ± {dt} s",
            spec.label,
            o.movement_time
        );
        assert!(
            o.end_error <= err,
            "Fig. {id} '{}': position error {:.4} at arrival, want ≤ {err}",
            spec.label,
            o.end_error
        );
        assert!(
            o.final_error <= err,
            "Fig. {id} '{}': drifted to error {:.4} at rest",
            spec.label,
            o.final_error
        );
    }
}

#[test]
fn fig3_1_half_cycle_arrives_in_time() {
    let (_, runs) = fig("3.1");
    let o = runs[0].1;
    assert!((o.movement_time - MT).abs() <= 0.05, "{o:?}");
    assert!(o.end_error <= 2e-3, "{o:?}");
    // A half cycle: x rises monotonically while the move lasts, at rest at both ends.
    let tr = &runs[0].0;
    let moving =
        tr.t.iter()
            .zip(&tr.xdot)
            .filter(|&(&t, _)| t > tr.t_start && t <= tr.t_end);
    assert!(moving.clone().all(|(_, &v)| v >= 0.0), "x went back");
    assert!(tr.xdot[0] == 0.0 && tr.xdot.last().unwrap().abs() < 1e-3);
    assert!(o.velocity_at_mt.abs() < 0.05, "{o:?}");
}

#[test]
fn fig3_1_recovers_after_short_perturbation() {
    let (f, runs) = fig("3.1");
    let (kick_at, _) = f.runs[1].kick.expect("perturbed run");
    let tr = &runs[1].0;
    let at = |since: f64| {
        tr.t.iter()
            .position(|&t| t >= tr.t_start + since - 1e-9)
            .unwrap()
    };
    // The perturbation really moved the state off the cycle ...
    let just_after = tr.radius[at(kick_at) + 1];
    assert!(
        (just_after - KICK_FACTOR).abs() < 0.05,
        "radius after kick {just_after}"
    );
    // ... and the limit cycle pulled it back: the 30 % deficit shrinks by at least
    // a factor of 4 per second (the linearised rate 2 λ = 2 /s gives 7.4).
    let r1 = tr.radius[at(kick_at + 1.0)];
    let r2 = tr.radius[at(kick_at + 2.0)];
    assert!((1.0 - r1).abs() < 0.075, "radius 1 s after kick {r1}");
    assert!((1.0 - r2).abs() < 0.02, "radius 2 s after kick {r2}");
    // Radial perturbation leaves the phase alone: still on time, close to target.
    let o = runs[1].1;
    assert!((o.movement_time - MT).abs() <= 0.05, "{o:?}");
    assert!(o.end_error <= 0.01, "{o:?}");
}

#[test]
fn fig3_2_unmodulated_oscillator_misses_the_time() {
    let (_, runs) = fig("3.2");
    let (base, moved) = (runs[0].1, runs[1].1);
    assert!((base.movement_time - MT).abs() <= 0.05, "{base:?}");
    // The perturbed system accelerates ...
    assert!(moved.peak_speed > 1.3 * base.peak_speed, "{moved:?}");
    // ... but is still far from 3 and moving at MT, and arrives late.
    assert!(moved.error_at_mt > 0.15, "{moved:?}");
    assert!(moved.velocity_at_mt > 0.5, "{moved:?}");
    assert!(moved.movement_time > MT + 0.3, "{moved:?}");
}

#[test]
fn fig3_3_frequency_rule_instantaneous_move() {
    all_on_time("3.3", 0.1, 0.015);
}

#[test]
fn fig3_4_frequency_rule_gradual_move() {
    all_on_time("3.4", 0.1, 2e-3);
}

#[test]
fn fig3_5_frequency_rule_decelerates() {
    all_on_time("3.5", 0.1, 2e-3);
    decelerates("3.5");
}

#[test]
fn fig3_6_coupling_rule_instantaneous_move() {
    all_on_time("3.6", 0.08, 2e-3);
    // The coupling accelerates smoothly enough: at most about twice the
    // unperturbed 0 → 3 peak speed (c_w = 10 gave five times).
    let (_, runs) = fig("3.6");
    assert!(
        runs[2].1.peak_speed < 2.2 * runs[1].1.peak_speed,
        "{:?}",
        runs[2].1
    );
}

#[test]
fn fig3_7_coupling_rule_gradual_move() {
    all_on_time("3.7", 0.08, 2e-3);
}

#[test]
fn fig3_8_coupling_rule_decelerates() {
    all_on_time("3.8", 0.08, 2e-3);
    decelerates("3.8");
}

/// After the 3 → 2.5 switch the perturbed run is slower than the unperturbed 0 → 3
/// run over the rest of the movement, and it accelerated before the switch exactly
/// like it.
fn decelerates(id: &str) {
    let (_, runs) = fig(id);
    let (fast, moved) = (&runs[1].0, &runs[2].0);
    let switch = 2.0 * MT / 3.0;
    let before_fast = peak_velocity(fast, 0.0, switch - DT);
    let before_moved = peak_velocity(moved, 0.0, switch - DT);
    assert!((before_fast - before_moved).abs() < 1e-9);
    let after_fast = peak_velocity(fast, switch + 0.1, MT - 0.1);
    let after_moved = peak_velocity(moved, switch + 0.1, MT - 0.1);
    assert!(
        after_moved < 0.8 * after_fast,
        "Fig. {id}: peak velocity after the switch {after_moved:.3} vs unperturbed {after_fast:.3}"
    );
}

#[test]
fn experiments_are_deterministic() {
    let (_, a) = fig("3.3");
    let (_, b) = fig("3.3");
    assert_eq!(a, b);
}
