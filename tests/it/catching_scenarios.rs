//! The four experiments of thesis sec. 3.5, run from `architectures/catching.toml`
//! against the catching world with the architecture's noise on, for 20 seeds
//! each: the order of events and the outcome must hold for every seed.
//!
//! Events are what `dfc events` reads off the run's trace (`trace::events`): a
//! node is "on" above +0.5 and "off" below −0.5; world events come from the world.

use dfc::plan::Plan;
use dfc::trace::{Encoding, Options};

use crate::common::events::EventLog;
use crate::common::{catching_run, compile, scratch_file};

const SEEDS: std::ops::RangeInclusive<u64> = 1..=20;
/// The base station, m (`worlds/catching.toml`).
const BASE: f64 = 0.25;
/// How close to the base counts as back (mtb's offset node holds within 3 cm).
const BACK_AT_BASE: f64 = 0.02;
/// How close to its target a movement ended by its 'move' CoS must end (issue 16).
const COS_END: f64 = 0.005;

/// What one run did.
struct Log {
    /// The run's events ([`EventLog`]: order, counts, first times).
    ev: EventLog,
    arm_x: f64,
    arm_max: f64,
    /// Times at which the oscillation starts: 'move' intention output above ½
    /// (u > 0), the `c_hopf` gate of the timing system.
    move_starts: Vec<f64>,
    /// (t, catch point sensor, x_target of the timing system) per step.
    targets: Vec<(f64, f64, f64)>,
    /// Every movement ended by its 'move' CoS, in order.
    cos_ends: Vec<CosEnd>,
}

/// A movement that the 'move' CoS ended (sec. 3.2.1, 3.3.1).
#[derive(Debug)]
struct CosEnd {
    /// When the CoS node turned on (u above +0.5, its "on" event).
    t: f64,
    /// x_target of the timing system the step before.
    target: f64,
    /// The timing variable x where the oscillation stopped: the first step from
    /// the CoS on at which the 'move' intention's output is below ½ (`c_hopf`).
    x: f64,
}

impl std::ops::Deref for Log {
    type Target = EventLog;
    fn deref(&self) -> &EventLog {
        &self.ev
    }
}

fn plan() -> Plan {
    compile("architectures/catching.toml")
}

/// Run `scenario` for its own duration with noise seed `seed`, record it as
/// `dfc run --out` would, and read its events back.
fn run(plan: &Plan, scenario: &str, seed: u64) -> Log {
    let options = Options {
        encoding: Encoding::Binary,
        ..Options::default()
    };
    let trace = catching_run(plan, scenario, seed, options, "scenario");
    let ev = EventLog::of(&trace);
    let channel = |name: &str| {
        trace
            .channels
            .iter()
            .find(|c| c.spec.name == name)
            .unwrap_or_else(|| panic!("no channel {name}"))
            .points()
    };
    let xs: Vec<f64> = channel("arm.x").into_iter().map(|(_, x)| x).collect();
    let move_int = channel("mm.move.int");
    let move_starts = move_int
        .windows(2)
        .filter(|w| w[0].1 <= 0.0 && w[1].1 > 0.0)
        .map(|w| w[1].0)
        .collect();
    let x_target = channel("mm.timing.x_target");
    let cos_ends = cos_ends(
        &move_int,
        &channel("mm.move.cos"),
        &x_target,
        &channel("mm.timing.x"),
    );
    // Sensors and timing variables are separate channels: pair them by time.
    let targets = channel("ball.catch_point")
        .into_iter()
        .filter_map(|(t, cp)| {
            let i = x_target.partition_point(|p| p.0 < t - 1e-9);
            x_target
                .get(i)
                .filter(|p| (p.0 - t).abs() < 1e-9)
                .map(|p| (t, cp, p.1))
        })
        .collect();
    Log {
        ev,
        arm_x: *xs.last().unwrap(),
        arm_max: xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        move_starts,
        targets,
        cos_ends,
    }
}

/// The movements the 'move' CoS ended: for each oscillation start (the intention's
/// u crossing 0), the first step before the next start at which the CoS node's u
/// crosses ½ (its "on" event). The channels are one point per step, in step.
fn cos_ends(
    move_int: &[(f64, f64)],
    move_cos: &[(f64, f64)],
    x_target: &[(f64, f64)],
    x: &[(f64, f64)],
) -> Vec<CosEnd> {
    let n = move_int.len();
    assert!(move_cos.len() == n && x_target.len() == n && x.len() == n);
    let starts: Vec<usize> = (1..n)
        .filter(|&i| move_int[i - 1].1 <= 0.0 && move_int[i].1 > 0.0)
        .collect();
    let mut ends = Vec::new();
    for (k, &start) in starts.iter().enumerate() {
        let next = starts.get(k + 1).copied().unwrap_or(n);
        let Some(on) = (start + 1..next).find(|&i| move_cos[i - 1].1 <= 0.5 && move_cos[i].1 > 0.5)
        else {
            continue;
        };
        let stop = (on..n).find(|&i| move_int[i].1 <= 0.0).unwrap_or(n - 1);
        ends.push(CosEnd {
            t: move_cos[on].0,
            target: x_target[on - 1].1,
            x: x[stop].1,
        });
    }
    ends
}

/// `n` movements, each ended by its CoS within [`COS_END`] of its target.
fn assert_cos_ends(log: &Log, n: usize, run: &str) {
    assert_eq!(
        log.cos_ends.len(),
        n,
        "{run}: movements ended by the 'move' CoS: {:?}",
        log.cos_ends
    );
    for end in &log.cos_ends {
        assert!(
            (end.x - end.target).abs() <= COS_END,
            "{run}: the movement the CoS ended at {:.2} s stopped at {:.4} m, {:.1} mm from its target {:.4} m",
            end.t,
            end.x,
            1000.0 * (end.x - end.target).abs(),
            end.target
        );
    }
}

/// Back at base, remembered by the offset node, and no 'move to base' pending.
fn assert_back_at_base(log: &Log, run: &str) {
    assert!(
        (log.arm_x - BASE).abs() < BACK_AT_BASE,
        "{run}: the arm ends at {:.4} m, not at the base {BASE} m:\n{}",
        log.arm_x,
        log.render()
    );
    assert!(
        log.is_on("mtb.off") && !log.is_on("mtb.int"),
        "{run}: the base memory (mtb.off) must hold at the end:\n{}",
        log.render()
    );
}

fn near(t: Option<f64>, want: f64, tol: f64) -> bool {
    t.is_some_and(|t| (t - want).abs() <= tol)
}

#[test]
fn success_catches_and_returns_to_base_for_20_seeds() {
    let plan = plan();
    for seed in SEEDS {
        let log = run(&plan, "success", seed);
        let r = format!("success, seed {seed}");
        log.assert_in_order(
            &[
                "world detected",
                "mtc.perc off",
                "mtc.int on",
                "mm.up.int on",
                "mm.up.cos on",
                "mm.move.int on",
                "mm.move.sup on",
                "mm.fix.int off",
                "world caught",
                "mm.move.cos on",
                "mtc.cos on",
                "mtc.int off",
                "mtb.int on",
                "mm.up.int on",
                "mm.up.cos on",
                "mm.move.int on",
                "mm.move.cos on",
                "mtb.cos on",
                "mtb.int off",
                "mm.fix.int on",
            ],
            &r,
        );
        // Sec. 3.5.1: "'mtc CoS' inhibits 'mtc int'" — the catch is ended by its
        // CoS, not only by the perceptual precondition (back once the ball is in).
        log.assert_count("mtc.cos on", 1, &r);
        log.assert_in_order(&["world caught", "mtc.perc on", "mtc.int off"], &r);
        // Both movements are ended by the 'move' CoS, each within 5 mm of its target.
        assert_cos_ends(&log, 2, &r);
        log.assert_count("world caught", 1, &r);
        log.assert_count("world missed", 0, &r);
        log.assert_count("mtc.int on", 1, &r);
        log.assert_count("mtb.int on", 1, &r);
        // Thesis sec. 3.5.1: mtc.int 0.34 s, caught 0.675 s, mtb back 1.87 s.
        assert!(
            near(log.first("mtc.int on"), 0.34, 0.04),
            "{r}:\n{}",
            log.render()
        );
        assert!(near(log.first("world caught"), 0.675, 0.01), "{r}");
        assert!(
            near(log.first("mtb.cos on"), 1.87, 0.2),
            "{r}:\n{}",
            log.render()
        );
        // Sec. 3.5.1: the movement starts at 0.42 s, 'move to base' at 0.78 s, the
        // return at 0.98 s; each within 0.04 s (two steps).
        let starts = &log.move_starts;
        assert_eq!(starts.len(), 2, "{r}: movement starts {starts:?}");
        assert!(near(Some(starts[0]), 0.42, 0.04 + 1e-9), "{r}: {starts:?}");
        assert!(
            near(log.first("mtb.int on"), 0.78, 0.04 + 1e-9),
            "{r}:\n{}",
            log.render()
        );
        assert!(near(Some(starts[1]), 0.98, 0.04 + 1e-9), "{r}: {starts:?}");
        assert_back_at_base(&log, &r);
    }
}

#[test]
fn reflect_aborts_the_catch_and_returns_to_base_for_20_seeds() {
    let plan = plan();
    for seed in SEEDS {
        let log = run(&plan, "reflect", seed);
        let r = format!("reflect, seed {seed}");
        log.assert_in_order(
            &[
                "world detected",
                "mtc.int on",
                "mm.up.cos on",
                "mm.move.int on",
                "world reflected",
                "mtc.perc on",
                "mtc.int off",
                "mtb.int on",
                "mm.up.int on",
                "mm.up.cos on",
                "mm.move.int on",
                "mm.move.cos on",
                "mtb.cos on",
                "mtb.int off",
            ],
            &r,
        );
        // Aborted: never done, never at the catch point, nothing caught.
        log.assert_count("mtc.cos on", 0, &r);
        log.assert_count("world caught", 0, &r);
        assert!(
            log.arm_max < 0.40,
            "{r}: the arm reached {:.3} m",
            log.arm_max
        );
        // One return, and it stays done.
        log.assert_count("mtb.int on", 1, &r);
        // The aborted catch and the 4 cm return, no other oscillation; the return is
        // ended by its CoS within 5 mm of the base.
        assert_eq!(log.move_starts.len(), 2, "{r}: {:?}", log.move_starts);
        assert_cos_ends(&log, 1, &r);
        assert!(
            (log.cos_ends[0].target - BASE).abs() < 1e-3,
            "{r}: {:?}",
            log.cos_ends
        );
        assert_back_at_base(&log, &r);
    }
}

#[test]
fn reactivate_starts_a_new_catch_from_the_current_position_for_20_seeds() {
    let plan = plan();
    for seed in SEEDS {
        let log = run(&plan, "reactivate", seed);
        let r = format!("reactivate, seed {seed}");
        log.assert_in_order(
            &[
                "mtc.int on",
                "mm.move.int on",
                "world reflected",
                "mtc.int off",
                "mtb.int on",
                "mm.move.int on",
                // The ball falls again while the arm moves back to base.
                "world detected",
                "interrupt on",
                // A new sequence, with its own update, from where the arm is.
                "mm.up.int on",
                "mm.up.cos on",
                "mm.move.int on",
                "world caught",
                "mtc.int off",
                "mtb.int on",
                "mm.up.int on",
                "mm.move.int on",
                "mtb.cos on",
            ],
            &r,
        );
        // The catch takes over from 'move to base' before the new movement starts
        // (the update may start a step before mtc.int crosses +0.5).
        log.assert_in_order(
            &[
                "world detected",
                "interrupt on",
                "mtc.int on",
                "mtb.int off",
                "mm.move.int on",
                "world caught",
            ],
            &r,
        );
        // Sec. 3.5.3: the module runs four times, each time after an update.
        log.assert_count("mm.move.int on", 4, &r);
        log.assert_count("mm.up.int on", 4, &r);
        // No other oscillation, not even for a step (a handover that lets 'move to
        // base' drive the intention before the update's precondition is back).
        assert_eq!(log.move_starts.len(), 4, "{r}: {:?}", log.move_starts);
        // The new catch and its return are ended by the 'move' CoS, within 5 mm;
        // the first catch was aborted and the first return interrupted.
        log.assert_count("mtc.cos on", 1, &r);
        assert_cos_ends(&log, 2, &r);
        log.assert_count("world caught", 1, &r);
        assert!(near(log.first("world caught"), 1.82, 0.01), "{r}");
        assert_back_at_base(&log, &r);
    }
}

#[test]
fn deviate_accelerates_and_still_catches_for_20_seeds() {
    let plan = plan();
    for seed in SEEDS {
        let log = run(&plan, "deviate", seed);
        let r = format!("deviate, seed {seed}");
        log.assert_in_order(
            &[
                "world detected",
                "mtc.int on",
                "mm.move.int on",
                // One third into the movement (0.53 s).
                "world deviated",
                "world caught",
                "mtc.int off",
                "mtb.int on",
                "mm.move.cos on",
                "mtb.cos on",
            ],
            &r,
        );
        // Caught at the shifted point (0.51 m), at the unperturbed time.
        log.assert_count("world caught", 1, &r);
        assert!(near(log.first("world caught"), 0.675, 0.01), "{r}");
        assert!(
            log.arm_max > 0.49,
            "{r}: the arm reached only {:.3} m",
            log.arm_max
        );
        log.assert_count("mtc.int on", 1, &r);
        // The catch at the shifted point and the return, each ended by the 'move'
        // CoS within 5 mm of its target.
        assert_eq!(log.move_starts.len(), 2, "{r}: {:?}", log.move_starts);
        log.assert_count("mtc.cos on", 1, &r);
        assert_cos_ends(&log, 2, &r);
        assert_back_at_base(&log, &r);
        // The shift reaches x_target two steps after the sensor shows it.
        let latency = target_latency(&log);
        assert!(
            latency <= 0.04 + 1e-9,
            "{r}: x_target followed in {latency:.3} s"
        );
    }
}

/// From the step at which the catch-point sensor jumps to the step at which the
/// timing system's x_target is within 5 mm of the new value, s.
fn target_latency(log: &Log) -> f64 {
    // The last jump: the first is the detection (0.25 m → the catch point).
    let jump = log
        .targets
        .windows(2)
        .rfind(|w| (w[1].1 - w[0].1).abs() > 0.03)
        .map(|w| w[1])
        .expect("the catch point never jumps");
    let (t0, cp, _) = jump;
    let reached = log
        .targets
        .iter()
        .find(|(t, _, xt)| *t >= t0 && (xt - cp).abs() < 0.005)
        .expect("x_target never follows the shift");
    reached.0 - t0
}

/// Sec. 3.5.4's perturbation at any time from the movement's start (0.46 s) to
/// half-way into it (0.5675 s): the arm re-times the movement and catches.
#[test]
fn shifts_up_to_half_way_into_the_movement_are_caught_for_20_seeds() {
    let plan = plan();
    for at in [0.46, 0.49, 0.52, 0.55, 0.5675] {
        let file = scratch_file(
            "catching-sweep",
            &format!("deviate-{at}.toml"),
            &format!(
                "description = \"shift at {at} s\"\nball_x = 0.45\nduration = 1.2\n\n[deviate]\nat = {at}\nshift = 0.06\n"
            ),
        );
        for seed in SEEDS {
            let log = run(&plan, file.to_str().unwrap(), seed);
            let r = format!("shift at {at} s, seed {seed}");
            log.assert_in_order(&["world deviated", "world caught"], &r);
            log.assert_count("world missed", 0, &r);
            assert!(
                log.arm_max > 0.49,
                "{r}: the arm reached {:.3} m",
                log.arm_max
            );
            let latency = target_latency(&log);
            assert!(
                latency <= 0.04 + 1e-9,
                "{r}: x_target followed in {latency:.3} s"
            );
            // The catch is ended by the 'move' CoS within 5 mm of the shifted
            // point (the run ends before the return does).
            assert_cos_ends(&log, 1, &r);
        }
    }
}
