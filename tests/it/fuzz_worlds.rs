//! World and scenario files are user input too: on mutations of the shipped
//! catching and plane files and on scenario files for the null and cora worlds, opening the
//! world returns normally (a world or an error naming the file), and a world that
//! opens can be stepped without panicking, its time never going back. Case counts follow `PROPTEST_CASES`
//! (scripts/fuzz-campaign.sh runs them deep).

use std::path::PathBuf;

use dfc::plan::Plan;
use dfc::world::files::{CATCHING, PLANE, Shipped};
use dfc::world::null::NullWorld;
use dfc::world::{World, WorldEvent};
use proptest::prelude::*;

use crate::fuzz_compiler::{Mutation, mutation};

/// Step `w` for `steps` steps of `dt` with zero motor commands: no panic, time
/// advancing. A world error ends the run (allowed).
fn exercise(w: &mut dyn World, steps: usize, dt: f64) -> Result<(), TestCaseError> {
    let mut sensors = vec![0.0; w.sensors().len()];
    let motors = vec![0.0; w.motors().len()];
    let mut events: Vec<WorldEvent> = Vec::new();
    if let Some(d) = w.duration() {
        prop_assert!(d.is_finite() && d > 0.0, "duration {d}");
    }
    for _ in 0..steps {
        w.sense(&mut sensors);
        w.act(&motors);
        let before = w.time();
        if w.advance(dt).is_err() {
            break;
        }
        prop_assert!(w.time() >= before, "time went back");
        w.drain_events(&mut events);
        events.clear();
    }
    Ok(())
}

/// One scratch directory per world kind and process.
fn dir(tag: &'static str) -> PathBuf {
    use std::collections::HashMap;
    use std::sync::{Mutex, OnceLock};
    static DIRS: OnceLock<Mutex<HashMap<&'static str, PathBuf>>> = OnceLock::new();
    let mut m = DIRS.get_or_init(Default::default).lock().unwrap();
    m.entry(tag)
        .or_insert_with(|| crate::common::scratch(&format!("fuzz-world-{tag}")))
        .clone()
}

/// Write the world file and one scenario of `shipped`, one of them mutated; the
/// paths of both.
fn mutated_files(
    shipped: &Shipped,
    pick: usize,
    mutate_world: bool,
    mutations: &[Mutation],
) -> (PathBuf, PathBuf) {
    let d = dir(shipped.world);
    let (_, scenario) = shipped.scenarios[pick % shipped.scenarios.len()];
    let mut world = shipped.world_file.as_bytes().to_vec();
    let mut scen = scenario.as_bytes().to_vec();
    for m in mutations {
        if mutate_world {
            world = m.apply(&world);
        } else {
            scen = m.apply(&scen);
        }
    }
    let wp = d.join(format!("{}.toml", shipped.world));
    let sp = d.join("scenario.toml");
    std::fs::write(&wp, world).unwrap();
    std::fs::write(&sp, scen).unwrap();
    (wp, sp)
}

/// A plan with a few sensors, for the null world.
fn null_plan() -> Plan {
    let mut b = Plan::builder("fuzz", 0.02);
    b.sensor("a", "m", 0.5, 3);
    b.sensor("ball.x", "m", -1.0, 3);
    b.sensor("ball.tim", "s", 1.0, 3);
    b.finish()
}

/// Lines of the null world's scenario language (and near misses).
fn scenario_line() -> impl Strategy<Value = String> {
    let header = prop::sample::select(vec![
        "[a]",
        "[\"a\"]",
        "[ball.x]",
        "[\"ball.x\"]",
        "[ball]",
        "[ball.tim.more]",
        "[unknown]",
        "[[a]]",
        "[a.points]",
    ]);
    let key = prop::sample::select(vec![
        "points",
        "interpolation",
        "duration",
        "point",
        "x",
        "a",
    ]);
    let value = prop::sample::select(vec![
        "[[0.0, 1.0], [1.0, 2.0]]",
        "[[0, 1], [1, nan]]",
        "[[1.0, 0.0], [0.5, 1.0]]",
        "[[nan, 1.0]]",
        "[[inf, 1.0]]",
        "[[0.0, inf]]",
        "[[0.0, 1e308], [1e-308, -1e308]]",
        "[[0.0]]",
        "[[0.0, 1.0, 2.0]]",
        "[]",
        "[[]]",
        "[\"a\", \"b\"]",
        "\"linear\"",
        "\"step\"",
        "\"cubic\"",
        "3.0",
        "0",
        "-1",
        "nan",
        "inf",
        "1e308",
        "true",
        "{ points = [[0.0, 1.0]] }",
    ]);
    prop_oneof![
        header.prop_map(str::to_string),
        (key, value).prop_map(|(k, v)| format!("{k} = {v}")),
    ]
}

proptest! {
    #[test]
    fn null_scenarios_never_panic(
        lines in prop::collection::vec(scenario_line(), 0..24),
        raw in any::<String>(),
        use_raw in prop::bool::weighted(0.1),
    ) {
        let _turn = crate::common::wall_clock_turn();
        let plan = null_plan();
        let text = if use_raw { raw } else { lines.join("\n") };
        match NullWorld::with_scenario(&plan, &text, "fuzz.toml") {
            Ok(mut w) => exercise(&mut w, 80, 0.05)?,
            Err(e) => prop_assert!(e.message().starts_with("scenario fuzz.toml"), "{e}"),
        }
    }

    #[test]
    fn mutated_catching_files_never_panic(
        pick in 0usize..16,
        mutate_world in any::<bool>(),
        mutations in prop::collection::vec(mutation(), 1..4),
        seed in 0u64..4,
    ) {
        let _turn = crate::common::wall_clock_turn();
        let (wp, sp) = mutated_files(&CATCHING, pick, mutate_world, &mutations);
        let sp = sp.display().to_string();
        if let Ok(mut w) = dfc::world::catching::open_with(Some(&wp), Some(&sp), seed) {
            exercise(&mut w, 60, 0.02)?;
        }
    }

    // Finding of the issue-13 campaign, fixed: a plane world file with
    // `frame_rate_hz = 1e308` opened, and the first step overflowed computing the
    // next camera frame; the frame rate is now bounded by the physics rate
    // (tests/proptest-regressions/fuzz_worlds.txt replays the case).
    #[test]
    fn mutated_plane_files_never_panic(
        pick in 0usize..16,
        mutate_world in any::<bool>(),
        mutations in prop::collection::vec(mutation(), 1..4),
        seed in 0u64..4,
    ) {
        let _turn = crate::common::wall_clock_turn();
        let (wp, sp) = mutated_files(&PLANE, pick, mutate_world, &mutations);
        let sp = sp.display().to_string();
        if let Ok(mut w) = dfc::world::plane::open_with(Some(&wp), Some(&sp), seed) {
            exercise(&mut w, 60, 0.02)?;
        }
    }
}

/// Motor values for the cora world: plausible grip points and angles, and the
/// values that must not get through (NaN, infinities, far out of reach).
fn cora_value() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1.0f64..1.5,
        prop::sample::select(vec![
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e308,
            -1e308,
            0.0,
            0.7,
            std::f64::consts::FRAC_PI_2,
        ]),
    ]
}

proptest! {
    // Each case starts the arm on the simulated bus (homing, approach): fewer cases.
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// The robot-only world (issue 25.4): mutated scenarios are refused with the
    /// file named, and any commands — NaN, infinite, unreachable — end in a world
    /// error (the arm halted), never a panic.
    #[test]
    fn cora_scenarios_and_commands_never_panic(
        mutations in prop::collection::vec(mutation(), 0..3),
        commands in prop::collection::vec(prop::collection::vec(cora_value(), 6), 1..12),
        joints in any::<bool>(),
    ) {
        use dfc::robot::description::Robot;
        use dfc::world::cora::{CoraWorld, Scenario, port};
        let robot = Robot::open("cora").unwrap();
        let text = std::fs::read(crate::common::repo("tests/arch/reach_arm/front.toml")).unwrap();
        let text = mutations.iter().fold(text, |t, m| m.apply(&t));
        let text = String::from_utf8_lossy(&text);
        let scenario = match Scenario::parse(&text, "fuzz.toml", &robot) {
            Ok(s) => s,
            Err(e) => {
                prop_assert!(e.message().starts_with("scenario fuzz.toml"), "{e}");
                return Ok(());
            }
        };
        let mut b = Plan::builder("fuzz", 0.02);
        let driven: Vec<usize> = if joints {
            (port::Q0_CMD..port::Q0_CMD + 6).collect()
        } else {
            (port::GRIP_X_CMD..=port::HAND_ROLL_CMD).collect()
        };
        for &i in &driven {
            b.motor(
                port::MOTOR_NAMES[i],
                if i <= port::GRIP_Z_CMD { "m" } else { "rad" },
                dfc::plan::Signal::Const(0.0),
            );
        }
        let plan = b.finish();
        let c = dfc::robot::world::Connection {
            can: dfc::robot::can::CanSpec::Sim,
            faults: Vec::new(),
            realtime: false,
        };
        let bus = dfc::robot::world::connect(&robot, &c).unwrap();
        let mut w = match CoraWorld::start(robot, scenario, &plan, bus, 0.02, false) {
            Ok(w) => w,
            Err(e) => {
                prop_assert!(e.message().starts_with("cora start-up"), "{e}");
                return Ok(());
            }
        };
        let mut sensors = vec![0.0; w.sensors().len()];
        let mut motors = vec![f64::NAN; w.motors().len()];
        for cmd in &commands {
            for (&i, &v) in driven.iter().zip(cmd) {
                motors[i] = v;
            }
            w.sense(&mut sensors);
            w.act(&motors);
            match w.advance(0.02) {
                // hand.roll is undefined (NaN) with the hand straight up or down.
                Ok(()) => prop_assert!(
                    sensors
                        .iter()
                        .enumerate()
                        .all(|(i, v)| v.is_finite() || i == port::HAND_ROLL),
                    "{sensors:?}"
                ),
                Err(e) => {
                    prop_assert!(e.message().contains("halted every module"), "{e}");
                    break;
                }
            }
        }
    }
}
