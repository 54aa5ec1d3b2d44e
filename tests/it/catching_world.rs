//! The catching world (thesis sec. 3.4) against scripted arms: free fall, time to
//! impact, b_catchable transitions and events per scenario, kinematics, determinism
//! and bad input.

use dfc::world::World;
use dfc::world::catching::{self, CatchingWorld};

use crate::common::repo;

const DT: f64 = 0.02;
const G: f64 = 9.81;
/// Free fall from 2 m to the basket line 0.235 m below the shoulder.
const T_FALL: f64 = 0.675_030_5;

/// One recorded sample: time, sensors, truth.
struct Sample {
    t: f64,
    catch_point: f64,
    tim: f64,
    catchable: f64,
    arm_x: f64,
    ball_z: f64,
}

struct Run {
    samples: Vec<Sample>,
    events: Vec<(f64, String)>,
}

impl Run {
    fn event(&self, name: &str) -> Option<f64> {
        self.events.iter().find(|(_, n)| n == name).map(|e| e.0)
    }
    fn names(&self) -> Vec<&str> {
        self.events.iter().map(|(_, n)| n.as_str()).collect()
    }
    /// Times at which b_catchable changes, with the new value.
    fn transitions(&self) -> Vec<(f64, f64)> {
        self.samples
            .windows(2)
            .filter(|w| w[0].catchable != w[1].catchable)
            .map(|w| (w[1].t, w[1].catchable))
            .collect()
    }
}

/// Run a scenario with a scripted arm `control(sensors) -> arm.x_cmd`.
fn run(world: &mut CatchingWorld, control: impl Fn(&[f64]) -> f64) -> Run {
    let duration = world.scenario().duration;
    let mut s = vec![0.0; world.sensors().len()];
    let mut samples = Vec::new();
    let mut events = Vec::new();
    let steps = (duration / DT).round() as usize;
    for _ in 0..=steps {
        world.sense(&mut s);
        let mut truth = vec![0.0; world.truth_names().len()];
        world.truth(&mut truth);
        let z = world.truth_names().iter().position(|n| *n == "ball.z");
        let ball_z = truth[z.unwrap()];
        samples.push(Sample {
            t: world.time(),
            catch_point: s[0],
            tim: s[1],
            catchable: s[2],
            arm_x: s[3],
            ball_z,
        });
        let cmd = control(&s);
        world.act(&[cmd]);
        world.advance(DT).unwrap();
    }
    let mut ev = Vec::new();
    world.drain_events(&mut ev);
    events.extend(ev.into_iter().map(|e| (e.t, e.name().to_owned())));
    Run { samples, events }
}

fn open(name: &str) -> CatchingWorld {
    catching::open(Some(name), 7).unwrap()
}

/// Goes for the catch point while the ball is catchable, else back to base.
fn follower(base: f64) -> impl Fn(&[f64]) -> f64 {
    move |s: &[f64]| if s[2] > 0.0 { s[0] } else { base }
}

fn base_x(w: &CatchingWorld) -> f64 {
    w.params().arm.base_x
}

fn near(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn sensor_and_motor_ports_are_declared_with_units() {
    let w = open("success");
    let s: Vec<(&str, &str)> = w
        .sensors()
        .iter()
        .map(|p| (p.name.as_str(), p.unit.as_str()))
        .collect();
    assert_eq!(
        s,
        [
            ("ball.catch_point", "m"),
            ("ball.tim", "s"),
            ("ball.catchable", "1"),
            ("arm.x", "m")
        ]
    );
    let m: Vec<(&str, &str)> = w
        .motors()
        .iter()
        .map(|p| (p.name.as_str(), p.unit.as_str()))
        .collect();
    assert_eq!(m, [("arm.x_cmd", "m")]);
}

#[test]
fn ball_falls_freely_and_reaches_the_basket_height_at_0_675_s() {
    let mut w = open("success");
    let base = base_x(&w);
    let r = run(&mut w, |_| base);
    for s in r.samples.iter().filter(|s| s.t < 0.66) {
        let z = 2.0 - 0.5 * G * s.t * s.t;
        assert!(
            near(s.ball_z, z, 1e-9),
            "t = {}: z = {} vs {z}",
            s.t,
            s.ball_z
        );
    }
    // The arm stayed at base (0.25 m), the ball falls at 0.45 m: missed.
    let missed = r.event("missed").expect("missed");
    assert!(near(missed, T_FALL, 1e-3), "missed at {missed}");
    assert!(r.event("caught").is_none());
    assert_eq!(r.names(), ["launched", "detected", "missed"]);
    // A missed ball falls on past the basket to the floor.
    let after = r.samples.iter().find(|s| s.t > 0.8).unwrap();
    assert!(after.ball_z < -0.235 - 0.5, "z = {}", after.ball_z);
}

#[test]
fn time_to_impact_predicts_the_catch() {
    let mut w = open("success");
    let base = base_x(&w);
    let r = run(&mut w, follower(base));
    let caught = r.event("caught").expect("caught");
    assert!(near(caught, T_FALL, 1e-3), "caught at {caught}");
    let tracked: Vec<&Sample> = r.samples.iter().filter(|s| s.catchable > 0.0).collect();
    assert!(tracked.len() > 15);
    for s in tracked {
        assert!(
            near(s.t + s.tim, caught, 1e-3),
            "t = {}: b_tim = {} predicts {} vs {caught}",
            s.t,
            s.tim,
            s.t + s.tim
        );
        assert!(near(s.catch_point, 0.45, 1e-12));
    }
    // No ball, no time to impact.
    assert!(
        r.samples
            .iter()
            .filter(|s| s.catchable < 0.0)
            .all(|s| s.tim == 0.0)
    );
}

#[test]
fn success_timeline() {
    let mut w = open("success");
    let base = base_x(&w);
    let r = run(&mut w, follower(base));
    assert_eq!(r.names(), ["launched", "detected", "caught"]);
    assert!(near(r.event("detected").unwrap(), 0.225, 1e-3));
    let tr = r.transitions();
    assert_eq!(tr.len(), 2, "{tr:?}");
    assert!(tr[0].1 == 1.0 && near(tr[0].0, 0.24, 1e-9), "{tr:?}");
    assert!(tr[1].1 == -1.0 && near(tr[1].0, 0.68, 1e-9), "{tr:?}");
    // Before detection: -1, and the catch point reads the base station.
    let first = &r.samples[0];
    assert_eq!((first.catchable, first.catch_point), (-1.0, base));
    // The ball rides in the basket back to base.
    let last = r.samples.last().unwrap();
    assert!(near(last.arm_x, base, 1e-9));
    assert!(near(last.ball_z, -0.235, 1e-9));
}

#[test]
fn reflect_timeline_aborts_the_catch() {
    let mut w = open("reflect");
    let base = base_x(&w);
    let r = run(&mut w, follower(base));
    assert_eq!(r.names(), ["launched", "detected", "reflected", "lost"]);
    assert!(near(r.event("reflected").unwrap(), 0.52, 1e-3));
    let lost = r.event("lost").unwrap();
    assert!(lost > 0.6 && lost < 1.0, "lost at {lost}");
    let tr = r.transitions();
    assert_eq!(tr.len(), 2, "{tr:?}");
    assert!(tr[0].1 == 1.0 && tr[1].1 == -1.0 && near(tr[1].0, 0.54, 1e-9));
    // The arm went toward the catch point, then back to base.
    let at_reflect = r.samples.iter().find(|s| s.t >= 0.52).unwrap();
    assert!(at_reflect.arm_x > base + 0.1);
    assert!(near(r.samples.last().unwrap().arm_x, base, 1e-9));
}

#[test]
fn reactivate_timeline_catches_the_second_fall() {
    let mut w = open("reactivate");
    let base = base_x(&w);
    let r = run(&mut w, follower(base));
    assert_eq!(
        r.names(),
        ["launched", "detected", "reflected", "detected", "caught"]
    );
    let second = r
        .events
        .iter()
        .filter(|e| e.1 == "detected")
        .nth(1)
        .unwrap()
        .0;
    assert!(near(second, 1.10, 0.01), "falls again at {second}");
    let caught = r.event("caught").unwrap();
    assert!(near(caught, 1.82, 0.01), "caught at {caught}");
    let tr: Vec<f64> = r.transitions().iter().map(|t| t.1).collect();
    assert_eq!(tr, [1.0, -1.0, 1.0, -1.0]);
}

#[test]
fn deviate_timeline_needs_the_updated_catch_point() {
    let mut w = open("deviate");
    let base = base_x(&w);
    let r = run(&mut w, follower(base));
    assert_eq!(r.names(), ["launched", "detected", "deviated", "caught"]);
    assert!(near(r.event("deviated").unwrap(), 0.53, 1e-3));
    assert!(near(r.event("caught").unwrap(), T_FALL, 1e-3));
    let before = r.samples.iter().rfind(|s| s.t < 0.52).unwrap();
    let after = r.samples.iter().find(|s| s.t > 0.54).unwrap();
    assert!(near(before.catch_point, 0.45, 1e-9));
    assert!(near(after.catch_point, 0.51, 1e-9), "{}", after.catch_point);
    // An arm that stays at the first prediction misses.
    let mut w = open("deviate");
    let r = run(&mut w, |_| 0.45);
    assert_eq!(r.names(), ["launched", "detected", "deviated", "missed"]);
}

#[test]
fn ik_then_fk_is_the_identity_over_the_reach() {
    let w = open("success");
    let k = w.kinematics();
    let (lo, hi) = k.reach();
    assert!(
        lo <= 0.2 && hi >= 0.6,
        "reach [{lo}, {hi}] must cover the region"
    );
    for i in 0..=1000 {
        let x = lo + (hi - lo) * f64::from(i) / 1000.0;
        let q = k.ik(x).unwrap_or_else(|| panic!("x = {x} in reach"));
        let (fx, fz) = k.fk(q);
        assert!(
            near(fx, x, 1e-9) && near(fz, k.basket_z, 1e-9),
            "x = {x}: fk = ({fx}, {fz})"
        );
        // Elbow up: the elbow is above the shoulder-hand line.
        let elbow = (k.l1 * q[0].cos(), k.l1 * q[0].sin());
        let cross = x * elbow.1 - k.basket_z * elbow.0;
        assert!(cross >= -1e-12, "elbow below the line at x = {x}");
    }
    assert!(k.ik(hi + 0.01).is_none());
}

#[test]
fn unreachable_commands_are_clamped_and_reported_once() {
    let mut w = open("success");
    let (_, hi) = w.kinematics().reach();
    for _ in 0..5 {
        w.act(&[2.0]);
        w.advance(DT).unwrap();
    }
    w.act(&[f64::NAN]); // ignored: the last command holds
    w.advance(DT).unwrap();
    let mut s = vec![0.0; 4];
    w.sense(&mut s);
    assert!(near(s[3], hi, 1e-9), "arm.x = {}", s[3]);
    let mut ev = Vec::new();
    w.drain_events(&mut ev);
    assert_eq!(ev.iter().filter(|e| e.name() == "unreachable").count(), 1);
    // Back in reach, then out again: a second report.
    w.act(&[0.4]);
    w.act(&[-5.0]);
    ev.clear();
    w.drain_events(&mut ev);
    assert_eq!(ev.iter().filter(|e| e.name() == "unreachable").count(), 1);
    assert!(w.advance(f64::NAN).is_err());
    assert!(w.advance(0.0).is_err());
}

fn noisy_world(seed: u64) -> CatchingWorld {
    let dir = repo("worlds");
    let world = std::fs::read_to_string(dir.join("catching.toml"))
        .unwrap()
        .replace("catch_point_noise = 0.0", "catch_point_noise = 0.01")
        .replace("tim_noise = 0.0", "tim_noise = 0.005");
    let scen = std::fs::read_to_string(dir.join("catching/deviate.toml")).unwrap();
    catching::from_toml(&world, &scen, "deviate", seed).unwrap()
}

fn stream(mut w: CatchingWorld) -> (Vec<Vec<u64>>, Vec<String>) {
    let base = base_x(&w);
    let mut out = Vec::new();
    let mut s = vec![0.0; 4];
    for _ in 0..60 {
        w.sense(&mut s);
        out.push(s.iter().map(|v| v.to_bits()).collect());
        w.act(&[follower(base)(&s)]);
        w.advance(DT).unwrap();
    }
    let mut ev = Vec::new();
    w.drain_events(&mut ev);
    (
        out,
        ev.iter()
            .map(|e| format!("{} {} {}", e.t, e.name(), e.detail()))
            .collect(),
    )
}

#[test]
fn deterministic_for_a_seed() {
    assert_eq!(stream(noisy_world(3)), stream(noisy_world(3)));
    assert_ne!(stream(noisy_world(3)).0, stream(noisy_world(4)).0);
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let e = catching::open(Some("nope"), 0)
        .unwrap_err()
        .message()
        .to_owned();
    assert!(
        e.contains("unknown catching scenario 'nope'")
            && e.contains("deviate, reactivate, reflect, success"),
        "{e}"
    );
    let dir = repo("worlds");
    let world = std::fs::read_to_string(dir.join("catching.toml")).unwrap();
    let scen = std::fs::read_to_string(dir.join("catching/success.toml")).unwrap();
    let e = catching::from_toml("[world\ng = 1", &scen, "x", 0)
        .unwrap_err()
        .message()
        .to_owned();
    assert!(e.starts_with("world parameters:"), "{e}");
    let e = catching::from_toml(
        &world,
        "ball_x = 0.4\nduration = 1.0\ndescription = ''\nspeed = 3",
        "odd",
        0,
    )
    .unwrap_err()
    .message()
    .to_owned();
    assert!(e.contains("scenario 'odd'") && e.contains("speed"), "{e}");
    let e = catching::from_toml(
        &world.replace("base_x = 0.25", "base_x = 3.0"),
        &scen,
        "s",
        0,
    )
    .unwrap_err()
    .message()
    .to_owned();
    assert!(e.contains("out of reach"), "{e}");
    let e = catching::from_toml(&world.replace("g = 9.81", "g = nan"), &scen, "s", 0)
        .unwrap_err()
        .message()
        .to_owned();
    assert!(e.contains("finite"), "{e}");
    // A scenario given as a path works too.
    let path = dir.join("catching/reflect.toml");
    let w = catching::open(Some(path.to_str().unwrap()), 0).unwrap();
    assert_eq!(w.scenario().name, "reflect");
}

#[test]
fn world_errors_say_their_kind_and_keep_their_cause() {
    use dfc::world::WorldErrorKind;
    use std::error::Error as _;
    let e = catching::open(Some("nope"), 0).unwrap_err();
    assert_eq!(e.kind(), WorldErrorKind::Unknown, "{e}");
    assert!(e.source().is_none());
    let scen = std::fs::read_to_string(repo("worlds").join("catching/success.toml")).unwrap();
    let e = catching::from_toml("[world\ng = 1", &scen, "x", 0).unwrap_err();
    assert_eq!(e.kind(), WorldErrorKind::Config, "{e}");
    let cause = e.source().expect("the TOML error underneath");
    assert!(cause.is::<toml::de::Error>(), "{cause:?}");
    let missing = std::path::Path::new("/nonexistent/world.toml");
    let e = dfc::world::plane::open_with(Some(missing), None, 1)
        .err()
        .unwrap();
    assert_eq!(e.kind(), WorldErrorKind::Config, "{e}");
    let cause = e.source().expect("the file error underneath");
    let file = cause
        .downcast_ref::<dfc::files::FileError>()
        .expect("a FileError");
    assert!(file.source().is_some_and(|io| io.is::<std::io::Error>()));
    let mut w = dfc::world::plane::open(None, 1).unwrap();
    let e = dfc::world::World::advance(&mut w, -1.0).unwrap_err();
    assert_eq!(e.kind(), WorldErrorKind::Usage, "{e}");
}
