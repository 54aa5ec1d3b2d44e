//! The four experiments of thesis sec. 3.5, run from `architectures/catching.toml`
//! against the catching world with the architecture's noise on, for 20 seeds
//! each: the order of events and the outcome must hold for every seed.
//!
//! Events are what `dfc events` reads off the run's trace (`trace::events`): a
//! node is "on" above +0.5 and "off" below −0.5; world events come from the world.

use dfc::plan::Plan;
use dfc::trace::events::{EventOptions, extract};
use dfc::trace::{Encoding, Options};

use crate::common::{catching_run, compile};

const SEEDS: std::ops::RangeInclusive<u64> = 1..=20;
/// The base station, m (`worlds/catching.toml`).
const BASE: f64 = 0.25;
/// How close to the base counts as back (mtb's offset node holds within 3 cm).
const BACK_AT_BASE: f64 = 0.02;

/// What one run did.
struct Log {
    /// (time, "mtc.int on" | "world caught" | ...), in time order.
    events: Vec<(f64, String)>,
    arm_x: f64,
    arm_max: f64,
}

impl Log {
    fn count(&self, what: &str) -> usize {
        self.events.iter().filter(|(_, e)| e == what).count()
    }

    /// `what` happened exactly `n` times.
    fn assert_count(&self, what: &str, n: usize, run: &str) {
        assert_eq!(self.count(what), n, "{run}: '{what}':\n{}", self.render());
    }

    fn first(&self, what: &str) -> Option<f64> {
        self.events.iter().find(|(_, e)| e == what).map(|(t, _)| *t)
    }

    /// Whether `node` is on at the end of the run.
    fn is_on(&self, node: &str) -> bool {
        let (on, off) = (format!("{node} on"), format!("{node} off"));
        self.events
            .iter()
            .rev()
            .find(|(_, e)| *e == on || *e == off)
            .is_some_and(|(_, e)| *e == on)
    }

    fn render(&self) -> String {
        self.events
            .iter()
            .map(|(t, e)| format!("  {t:.3} {e}"))
            .collect::<Vec<_>>()
            .join("\n")
    }

    /// Each of `seq` occurs, in this order (other events may come between;
    /// events of the same step count as simultaneous, in any order).
    fn assert_in_order(&self, seq: &[&str], run: &str) {
        let mut used = vec![false; self.events.len()];
        let mut since = f64::NEG_INFINITY;
        for want in seq {
            let hit = self
                .events
                .iter()
                .enumerate()
                .position(|(i, (t, e))| !used[i] && *t >= since - 1e-9 && e == want);
            match hit {
                Some(i) => {
                    used[i] = true;
                    since = self.events[i].0;
                }
                None => panic!(
                    "{run}: expected '{want}' at or after {since:.3} s in the sequence {seq:?}; the run:\n{}",
                    self.render()
                ),
            }
        }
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
    let events = extract(&trace, &EventOptions::default())
        .into_iter()
        .map(|e| (e.t, format!("{} {}", e.source, e.name)))
        .collect();
    let arm = trace
        .channels
        .iter()
        .find(|c| c.spec.name == "arm.x")
        .unwrap();
    let xs: Vec<f64> = arm.points().into_iter().map(|(_, x)| x).collect();
    Log {
        events,
        arm_x: *xs.last().unwrap(),
        arm_max: xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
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
                "mtc.perc on",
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
                "world deviated",
                "mm.move.int on",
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
        assert_back_at_base(&log, &r);
    }
}
