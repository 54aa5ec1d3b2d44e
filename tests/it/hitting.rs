//! The hitting architecture (thesis Fig. 4.14, `architectures/hitting.toml`)
//! against the plane world: the five experiments of sec. 4.3.1 for 10 seeds with
//! the architecture's noise on, their golden traces, and the consecutive hits of
//! the default world (random launches, relaunch after each loss).

use dfc::plan::Plan;
use dfc::trace::{Encoding, Options, Trace};

use crate::common::events::EventLog;
use crate::common::golden::{GoldenOptions, assert_golden};
use crate::common::{compile, recorded_run_for};

const SEEDS: std::ops::RangeInclusive<u64> = 1..=10;

fn plan() -> Plan {
    compile("architectures/hitting.toml")
}

/// Run `scenario` (None: the default world, which has no duration of its own,
/// for 100 s) with seed `seed`.
fn run(plan: &Plan, scenario: Option<&str>, seed: u64, options: Options) -> Trace {
    let world = dfc::world::plane::open(scenario, seed).expect("plane world");
    recorded_run_for(
        plan,
        Box::new(world),
        scenario.is_none().then_some(100.0),
        scenario.unwrap_or("default"),
        seed,
        options,
        "hitting",
    )
}

/// How far from the hitting line the arm may have placed the racket at the first
/// hit of a scenario, m. The swing meets the ball before the ball reaches the line
/// (the hand's arc carries the face 3–5 cm forward, b_tim at the contact 0.05–0.1 s),
/// so y, timed by eq. 3.3 to land as b_tim runs out, is still short at the hit: at
/// most 6.8 mm over seeds 1–20 of `success`, `reflect`, `reactivate` and `multi`,
/// 10.7 mm in `deviate`. The defect this guards against left the racket on the
/// base line, 80 mm away.
const PLACED_NEAR_LINE: f64 = 0.012;

/// The same for a hit whose sequence started while 'move to base line' ran
/// (`reactivate`'s second hit): y's update and move phases start near the base
/// line about 0.5 s before the ball arrives, and the contact comes 0.09–0.13 s
/// early, so y has further to go in less time: up to 16.3 mm over seeds 1–20
/// (seed 1), and 10.6 mm before the camera's validation gate (docs/plane.md) moved
/// the first hit's return a little.
const PLACED_AFTER_A_RETURN: f64 = 0.02;

/// The run's events and, for each `hit`, where the arm had placed the racket
/// (`placed_y`, the racket centre with the hand at φ_init), m.
fn events_and_hits(plan: &Plan, scenario: &str, seed: u64) -> (EventLog, Vec<f64>) {
    let options = Options {
        encoding: Encoding::Binary,
        ..Options::default()
    };
    let trace = run(plan, Some(scenario), seed, options);
    let placed = trace
        .events
        .iter()
        .filter(|e| e.source == "world" && e.name == "hit")
        .map(|e| {
            let hit = e.world.as_ref().and_then(|k| k.hit());
            hit.unwrap_or_else(|| panic!("a typed hit in the trace: {e:?}"))
                .placed_y
        })
        .collect();
    (EventLog::of(&trace), placed)
}

/// The hits of the run came with the racket placed on the hitting line ('move to
/// ball' moved y there), not left on the base line: the first within
/// [`PLACED_NEAR_LINE`], the next `more` within [`PLACED_AFTER_A_RETURN`].
fn assert_placed_on_the_line(placed: &[f64], more: usize, run: &str) {
    assert!(placed.len() > more, "{run}: {placed:?}");
    for (k, y) in placed.iter().take(1 + more).enumerate() {
        let bound = if k == 0 {
            PLACED_NEAR_LINE
        } else {
            PLACED_AFTER_A_RETURN
        };
        assert!(
            y.abs() <= bound,
            "{run}: hit {k} with the racket placed at y = {y} m (the line is at 0, the base line at -0.08)"
        );
    }
}

#[test]
fn success_hits_once_and_returns_for_10_seeds() {
    let plan = plan();
    for seed in SEEDS {
        let (log, placed) = events_and_hits(&plan, "success", seed);
        let r = format!("success, seed {seed}");
        assert_placed_on_the_line(&placed, 0, &r);
        // Fig. 4.21: 'move to ball' and the swing, the hit, then both back.
        log.assert_in_order(
            &["world launched", "mtb.int on", "mhf.int on", "world hit"],
            &r,
        );
        log.assert_in_order(
            &[
                "world hit",
                "mtb.perc on",
                "mtb.int off",
                "mtbl.int on",
                "mtbl.cos on",
            ],
            &r,
        );
        // The swing ends by its CoS (the hand at its target) or by the second
        // precondition, whichever comes first.
        log.assert_in_order(
            &["world hit", "mhf.int off", "mhb.int on", "mhb.cos on"],
            &r,
        );
        log.assert_in_order(&["world hit", "mhf.perc on"], &r);
        log.assert_count("world hit", 1, &r);
        log.assert_count("world lost", 0, &r);
        log.assert_count("mtb.int on", 2, &r); // the second for the returning ball
    }
}

#[test]
fn reflect_aborts_returns_and_hits_the_ball_that_comes_back_for_10_seeds() {
    let plan = plan();
    for seed in SEEDS {
        let (log, placed) = events_and_hits(&plan, "reflect", seed);
        let r = format!("reflect, seed {seed}");
        // After the abort, the new 'move to ball' takes y from 'move to base line'.
        assert_placed_on_the_line(&placed, 0, &r);
        // Figs. 4.22-4.23: the ball is sent back up while the racket moves to x_hp;
        // 'move to ball' is aborted, the racket returns, and a new sequence hits.
        log.assert_in_order(
            &[
                "mtb.int on",
                "world reflected",
                "mtb.perc on",
                "mtb.int off",
                "mtbl.int on",
                "mtb.int on",
                "mhf.int on",
                "world hit",
            ],
            &r,
        );
        let reflected = log.first("world reflected").unwrap();
        assert!(
            log.first("world hit").is_some_and(|t| t > reflected),
            "{r}: hit before the reflection:\n{}",
            log.render()
        );
        log.assert_count("world lost", 0, &r);
    }
}

#[test]
fn reactivate_starts_a_new_sequence_during_the_return_for_10_seeds() {
    let plan = plan();
    for seed in SEEDS {
        let (log, placed) = events_and_hits(&plan, "reactivate", seed);
        let r = format!("reactivate, seed {seed}");
        assert_placed_on_the_line(&placed, 1, &r);
        // Figs. 4.24-4.25: a weak hit; the ball is back while the racket returns,
        // and 'move to ball' starts from where the racket is.
        log.assert_in_order(&["world hit", "mtbl.int on", "mtb.int on", "world hit"], &r);
        let hit = log.first("world hit").unwrap();
        let back_on = log
            .times("mtbl.int on")
            .into_iter()
            .find(|&t| t > hit)
            .unwrap();
        let back_off = log
            .times("mtbl.int off")
            .into_iter()
            .find(|&t| t > back_on)
            .unwrap_or(f64::INFINITY);
        assert!(
            log.times("mtb.int on")
                .iter()
                .any(|&t| t > back_on && t <= back_off + 1e-9),
            "{r}: 'move to ball' must start while 'move to base line' runs:\n{}",
            log.render()
        );
        log.assert_count("world lost", 0, &r);
    }
}

#[test]
fn deviate_follows_the_deflected_ball_and_hits_for_10_seeds() {
    let plan = plan();
    for seed in SEEDS {
        let (log, placed) = events_and_hits(&plan, "deviate", seed);
        let r = format!("deviate, seed {seed}");
        assert_placed_on_the_line(&placed, 0, &r);
        // Figs. 4.26-4.28: deflected right after 'move to ball' starts; still a hit.
        log.assert_in_order(&["mtb.int on", "world deviated", "world hit"], &r);
        log.assert_count("world lost", 0, &r);
    }
}

/// `deviate`'s deflected ball needs more turn than the swing range holds
/// (φ_des beyond φ_init = 95°): the world clamps φ_des into the range
/// (`stroke::within_swing`), so the choice gives φ_init, and a swing that had
/// started before the deflection turns back to it (`runtime::timing`, the rule's
/// aim behind the movement). Over seeds 1–20 the first hit comes within 1.5° of
/// the φ_des published at that moment. Where the racket meets the ball is limited
/// by perception: the filters need 0.3–0.5 s after the deflection to know the new
/// course to 2 cm (docs/hitting.md, "The deflected ball"), so single seeds are up
/// to 43 mm off centre; the mean over the 20 seeds is held to 20 mm (it was 30 mm
/// before the filters' validation gate and the turn back).
#[test]
fn deviate_meets_the_ball_at_the_orientation_the_clamp_gives_for_20_seeds() {
    let plan = plan();
    let mut devs = Vec::new();
    for seed in 1..=20 {
        let options = Options {
            encoding: Encoding::Binary,
            select: vec!["stroke.phi_des".into()],
            ..Options::default()
        };
        let trace = run(&plan, Some("deviate"), seed, options);
        let (t, hit) = trace
            .events
            .iter()
            .find_map(|e| Some((e.t, e.world.as_ref()?.hit()?.clone())))
            .unwrap_or_else(|| panic!("deviate, seed {seed}: no hit"));
        let des = trace.channel("stroke.phi_des").expect("stroke.phi_des");
        let k = des
            .times
            .partition_point(|&s| s < t - 1e-9)
            .saturating_sub(1);
        let phi_des = des.values[k].to_degrees();
        assert!(
            (hit.racket_phi_deg - phi_des).abs() <= 1.5,
            "deviate, seed {seed}: phi {:.2} deg at the hit, phi_des {phi_des:.2} deg",
            hit.racket_phi_deg
        );
        devs.push(hit.deviation_mm.abs());
    }
    let mean = devs.iter().sum::<f64>() / devs.len() as f64;
    assert!(mean <= 20.0, "mean |deviation| {mean:.1} mm over {devs:?}");
}

#[test]
fn multi_survives_several_obstacles_for_10_seeds() {
    let plan = plan();
    for seed in SEEDS {
        // (Seed 3 was placed 61 mm short before the camera's validation gate: the
        // filters took most of a second to follow the deflected ball, which then
        // came back at the edge of the hitting region 0.34 s before the hit.)
        let (log, placed) = events_and_hits(&plan, "multi", seed);
        let r = format!("multi, seed {seed}");
        assert_placed_on_the_line(&placed, 0, &r);
        // Figs. 4.29-4.30: a post deflects the ball out of reach ('move to ball'
        // aborted), it comes back, and a new sequence hits it.
        log.assert_in_order(
            &[
                "mtb.int on",
                "world deviated",
                "mtb.int off",
                "mtb.int on",
                "world hit",
            ],
            &r,
        );
        log.assert_count("world lost", 0, &r);
    }
}

#[test]
fn hitting_scenarios_match_their_golden_references() {
    let plan = plan();
    let options = || Options {
        select: vec![
            "task".into(),
            "mtb.*".into(),
            "mtbl.*".into(),
            "mhf.*".into(),
            "mhb.*".into(),
            "ball.*".into(),
            "stroke.*".into(),
            "racket.*".into(),
        ],
        ..Options::default()
    };
    let opts = GoldenOptions {
        every: 5,
        atol: 1e-6,
        rtol: 1e-6,
        ..GoldenOptions::default()
    };
    for scenario in ["success", "reflect", "reactivate", "deviate", "multi"] {
        let trace = run(&plan, Some(scenario), 1, options());
        assert_golden(&format!("hitting-{scenario}"), &trace, &opts);
    }
}

/// Sec. 4.3.1: the thesis keeps the ball in play for 20.9 hits per sequence at 5°.
/// The figure, at least 10 per sequence over seeds 1-5 in 300 s, is in
/// docs/hitting.md ("Keeping the ball in play": 53 on average); this is the same
/// count over 100 s, seeds 1-3, which a test can afford.
#[test]
fn the_default_world_is_kept_in_play() {
    let plan = plan();
    let mut per_sequence = Vec::new();
    for seed in 1..=3 {
        let options = Options {
            encoding: Encoding::Binary,
            select: vec!["racket.*".into()],
            ..Options::default()
        };
        let log = EventLog::of(&run(&plan, None, seed, options));
        let hits = log.count("world hit");
        let sequences = log.count("world launched");
        assert!(sequences >= 1);
        per_sequence.push(hits as f64 / sequences as f64);
    }
    let mean = per_sequence.iter().sum::<f64>() / per_sequence.len() as f64;
    assert!(
        mean >= 10.0,
        "hits per sequence {per_sequence:?}, mean {mean:.1} < 10"
    );
}

/// A module that moves again and again must not move before its update phase is
/// done: its precondition re-arms between movements (hitting.toml's `prec_boost`).
/// At Table A.6's boost of 3 a released precondition stayed off, the next
/// intention excited 'move' and the precondition in the same Euler step, and the
/// swing jumped 2.4° (y 6 mm) toward where the previous movement had started.
/// Between each `up.int on` and the `move.int on` after it, the y and φ modules
/// hold still (x is left out: between hits its 'fix' tracks the ball).
#[test]
fn modules_hold_still_until_their_update_is_done() {
    let plan = plan();
    let options = Options {
        encoding: Encoding::Binary,
        ..Options::default()
    };
    let world = dfc::world::plane::open(None, 1).expect("plane world");
    let trace = recorded_run_for(
        &plan,
        Box::new(world),
        Some(40.0),
        "default",
        1,
        options,
        "hitting",
    );
    let log = EventLog::of(&trace);
    for (module, tolerance) in [("my", 0.001), ("mphi", 0.2f64.to_radians())] {
        let x = trace
            .channel(&format!("{module}.timing.x"))
            .unwrap_or_else(|| panic!("{module}.timing.x recorded"));
        let at = |t: f64| {
            let k = x.times.partition_point(|&s| s < t - 1e-9);
            x.values[k.min(x.values.len() - 1)]
        };
        let starts = log.times(&format!("{module}.up.int on"));
        let moves = log.times(&format!("{module}.move.int on"));
        assert!(
            starts.len() >= 10,
            "{module}: {} updates in 40 s",
            starts.len()
        );
        for t0 in starts {
            let Some(t1) = moves.iter().copied().find(|&t| t > t0) else {
                continue;
            };
            let x0 = at(t0);
            let k0 = x.times.partition_point(|&s| s < t0 - 1e-9);
            let k1 = x.times.partition_point(|&s| s < t1 - 1e-9);
            let worst = x.values[k0..k1]
                .iter()
                .map(|v| (v - x0).abs())
                .fold(0.0, f64::max);
            assert!(
                worst <= tolerance,
                "{module}: moved {worst} during the update {t0:.3}-{t1:.3} s (allowed {tolerance})"
            );
        }
    }
}
