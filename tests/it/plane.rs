//! The inclined-plane world (issue 6): vision, prediction, stroke rule, scripted hits,
//! determinism and bad input.

use std::path::Path;

use dfc::thesis::scripted_hitter::{Play, Sample, play};
use dfc::world::World;
use dfc::world::plane::{PlaneConfig, PlaneWorld, open, port, stroke};
use proptest::prelude::*;

const DT: f64 = 0.02;

fn world(scenario: Option<&str>, seed: u64, inclination: f64) -> PlaneWorld {
    let mut cfg = PlaneConfig::load(None, scenario).expect("world file");
    cfg.plane.inclination_deg = inclination;
    PlaneWorld::new(cfg, seed).expect("world")
}

/// The world before issue 21: lossless contacts and rolling, the 1 px camera
/// without latency or dropped frames. The tests of the integrator and of the
/// filters' geometry run in it, so they measure those alone; the shipped world's
/// losses and camera are tested in `stroke_physics.rs`.
fn ideal(cfg: &mut PlaneConfig) {
    cfg.ball.restitution = 1.0;
    cfg.plane.border_restitution = 1.0;
    cfg.racket.restitution = 1.0;
    cfg.ball.rolling_resistance = 0.0;
    cfg.camera.pixel_noise_px = 1.0;
    cfg.camera.latency = 0.0;
    cfg.camera.drop_rate = 0.0;
}

/// One throw with the racket left on the base line (it never touches the ball), in
/// the [`ideal`] world.
fn throw(seed: u64, inclination: f64) -> Vec<Sample> {
    let mut cfg = PlaneConfig::load(None, Some("throw")).expect("world file");
    cfg.plane.inclination_deg = inclination;
    ideal(&mut cfg);
    let mut w = PlaneWorld::new(cfg, seed).expect("world");
    let mut out = Vec::new();
    let mut ev = Vec::new();
    // Park the racket in the right corner of the bottom edge: it never meets the ball.
    let park = [0.38, -0.15, 1.66];
    while w.time() < 10.0 {
        w.act(&park);
        out.push(Sample::now(&mut w));
        w.advance(DT).unwrap();
        w.drain_events(&mut ev);
        assert!(
            !ev.iter().any(|e| e.name() == "hit"),
            "the racket must stay clear"
        );
        if ev.iter().any(|e| e.name() == "lost") {
            break;
        }
    }
    out
}

/// Time at which the true ball centre crosses y = r_b going down (interpolated).
fn crossing(samples: &[Sample], r_b: f64) -> (f64, f64) {
    for w in samples.windows(2) {
        let (y0, y1) = (w[0].truth("truth.ball.y"), w[1].truth("truth.ball.y"));
        if y0 >= r_b && y1 < r_b {
            let f = (y0 - r_b) / (y0 - y1);
            let x0 = w[0].truth("truth.ball.x");
            let x1 = w[1].truth("truth.ball.x");
            return (w[0].t + f * (w[1].t - w[0].t), x0 + f * (x1 - x0));
        }
    }
    panic!("the ball never crossed the hitting line");
}

#[test]
fn kalman_velocity_is_tangent_to_the_true_trajectory() {
    // Fig. 4.6: the estimated velocity follows the direction of motion.
    for (seed, incl) in [(1, 5.0), (2, 10.0)] {
        let samples = throw(seed, incl);
        let (t_c, _) = crossing(&samples, 0.03);
        let mut worst: f64 = 0.0;
        let mut sum = 0.0;
        let mut n = 0;
        for s in samples.iter().filter(|s| s.t > 0.3 && s.t < t_c) {
            assert_eq!(s.sensors[port::TRACKED], 1.0, "tracked at t = {}", s.t);
            let (vx, vy) = (s.sensors[port::BALL_VX], s.sensors[port::BALL_VY]);
            let (tx, ty) = (s.truth("truth.ball.vx"), s.truth("truth.ball.vy"));
            let ang = (vx * ty - vy * tx)
                .atan2(vx * tx + vy * ty)
                .abs()
                .to_degrees();
            worst = worst.max(ang);
            sum += ang;
            n += 1;
        }
        let mean = sum / f64::from(n);
        eprintln!(
            "{incl}°: velocity direction error mean {mean:.2}°, max {worst:.2}° over {n} steps"
        );
        assert!(n > 30, "{n} steps");
        assert!(mean < 3.0, "mean direction error {mean}°");
        assert!(worst < 10.0, "worst direction error {worst}°");
    }
}

#[test]
fn hitting_point_error_shrinks_toward_the_line() {
    // Fig. 4.9b: x_hp gains precision as the ball approaches the hitting line.
    for (seed, incl) in [(1, 5.0), (3, 5.0), (2, 10.0)] {
        let samples = throw(seed, incl);
        let (t_c, x_c) = crossing(&samples, 0.03);
        let pred: Vec<&Sample> = samples
            .iter()
            .filter(|s| s.sensors[port::B_TIM] >= 0.0 && s.t < t_c)
            .collect();
        assert!(pred.len() >= 15, "{} predictions", pred.len());
        let third = pred.len() / 3;
        let err = |s: &&Sample| (s.sensors[port::X_HP] - x_c).abs();
        let early: f64 = pred[..third].iter().map(err).sum::<f64>() / third as f64;
        let late: f64 = pred[pred.len() - third..].iter().map(err).sum::<f64>() / third as f64;
        let last = err(pred.last().unwrap());
        eprintln!(
            "{incl}° seed {seed}: |x_hp error| early {early:.4} m, late {late:.4} m, last {last:.4} m"
        );
        assert!(late < 0.5 * early, "early {early}, late {late}");
        assert!(last < 0.01, "last error {last} m");
        // The prediction, once found, stays found (no flicker) until the line.
        let first = samples
            .iter()
            .position(|s| s.sensors[port::B_TIM] >= 0.0)
            .unwrap();
        for s in samples[first..].iter().filter(|s| s.t < t_c - 0.05) {
            assert!(
                s.sensors[port::B_TIM] >= 0.0,
                "prediction lost at t = {}",
                s.t
            );
        }
    }
}

#[test]
fn time_to_impact_matches_the_simulated_truth() {
    // b_tim over the last 0.5 s before the ball reaches the hitting line.
    // One camera frame: the worst error seen over these 20 throws was 0.028 s.
    const TOL: f64 = 1.0 / 30.0; // s
    let mut all = Vec::new();
    for (seed, incl) in (1..=10)
        .map(|s| (s, 5.0))
        .chain((1..=10).map(|s| (s, 10.0)))
    {
        let samples = throw(seed, incl);
        let (t_c, _) = crossing(&samples, 0.03);
        let mut worst: f64 = 0.0;
        for s in samples.iter().filter(|s| s.t >= t_c - 0.5 && s.t < t_c) {
            let b = s.sensors[port::B_TIM];
            assert!(b >= 0.0, "no b_tim at t = {}", s.t);
            worst = worst.max((b - (t_c - s.t)).abs());
            all.push((b - (t_c - s.t)).abs());
        }
        eprintln!("{incl}° seed {seed}: worst |b_tim error| over the last 0.5 s = {worst:.4} s");
        assert!(worst < TOL, "b_tim error {worst} s");
        // Before any intersection, the reset values of the thesis.
        let s0 = &samples[5];
        assert_eq!(s0.sensors[port::B_TIM], -1.0);
        assert_eq!(s0.sensors[port::B_REACHABLE], -1.0);
        assert_eq!(s0.sensors[port::X_HP], 0.0);
    }
    let mean = all.iter().sum::<f64>() / all.len() as f64;
    eprintln!("mean |b_tim error| over the last 0.5 s of 20 throws = {mean:.4} s");
    assert!(mean < 0.01, "mean b_tim error {mean} s");
}

proptest! {
    #[test]
    fn back_projection_inverts_projection_on_the_plane(
        x in -0.5f64..0.5, y in -0.15f64..1.2, tenth in proptest::bool::ANY
    ) {
        let w = world(None, 1, if tenth { 10.0 } else { 5.0 });
        let cam = w.camera();
        let p = nalgebra::Vector3::new(x, y, 0.03);
        let (u, v) = cam.project(p).unwrap();
        prop_assert!(cam.in_image(u, v));
        let q = cam.back_project(u, v, 0.03).unwrap();
        prop_assert!((q - p).norm() < 1e-9, "{:?} -> {:?}", p, q);
    }

    #[test]
    fn reflection_law_mirrors_about_the_normal(a in 0.0..std::f64::consts::TAU, b in 0.0..std::f64::consts::TAU) {
        let vi = [a.cos(), a.sin()];
        let vo = [b.cos(), b.sin()];
        prop_assume!((a - b).abs() > 1e-3);
        let n = stroke::racket_normal(vi, vo).unwrap();
        let r = stroke::reflect(vi, n);
        prop_assert!((r[0] - vo[0]).abs() < 1e-9 && (r[1] - vo[1]).abs() < 1e-9);
        // Mirrored: equal angles on both sides of the normal line.
        let t = [-n[1], n[0]];
        let dot = |p: [f64; 2], q: [f64; 2]| p[0] * q[0] + p[1] * q[1];
        prop_assert!((dot(vi, t) - dot(vo, t)).abs() < 1e-9);
        prop_assert!((dot(vi, n) + dot(vo, n)).abs() < 1e-9);
    }
}

fn run(seed: u64, inclination: f64, seconds: f64) -> Play {
    let mut w = world(None, seed, inclination);
    play(&mut w, DT, seconds, true).unwrap()
}

#[test]
fn scripted_hitter_keeps_the_ball_in_play_at_5_degrees() {
    for seed in 1..=5 {
        let p = run(seed, 5.0, 40.0);
        let n = p.hits().count();
        eprintln!("seed {seed}: {n} hits in 40 s");
        assert!(n >= 10, "seed {seed}: only {n} hits");
        // The stroke rule brings the ball toward the middle of the hitting line.
        let hits: Vec<_> = p.hits().collect();
        let last: Vec<f64> = hits[hits.len() - 3..]
            .iter()
            .map(|e| e.hit().unwrap().x)
            .collect();
        // A rally is chaotic (a sub-step more or less before a hit changes where the
        // next one lands), so the criterion is on the three together: about one late
        // hit in five lands beyond 8 cm (200 campaign sequences).
        let mean = last.iter().map(|x| x.abs()).sum::<f64>() / 3.0;
        assert!(mean < 0.08, "seed {seed}: late hits at x = {last:?}");
    }
}

#[test]
fn same_seed_same_run_other_seed_other_run() {
    let a = run(7, 5.0, 8.0);
    let b = run(7, 5.0, 8.0);
    let c = run(8, 5.0, 8.0);
    assert_eq!(a.events, b.events);
    assert_eq!(a.samples.len(), b.samples.len());
    for (x, y) in a.samples.iter().zip(&b.samples) {
        for (p, q) in x.sensors.iter().zip(&y.sensors) {
            assert!(p.to_bits() == q.to_bits(), "t = {}: {p} vs {q}", x.t);
        }
    }
    assert_ne!(a.events, c.events);
}

#[test]
fn obstacles_reflect_and_deviate() {
    for (scenario, event) in [("reflect", "reflected"), ("deviate", "deviated")] {
        let mut w = open(Some(scenario), 1).unwrap();
        let p = play(&mut w, DT, 4.0, true).unwrap();
        let first_contact = p
            .events
            .iter()
            .find(|e| e.name() != "launched")
            .unwrap_or_else(|| panic!("{scenario}: no event"));
        assert_eq!(first_contact.name(), event, "{scenario}: {:?}", p.events);
        assert!(first_contact.detail().starts_with("obstacle 0"));
    }
}

#[test]
fn lost_ball_is_relaunched_and_filters_reset() {
    let mut cfg = PlaneConfig::load(None, None).unwrap();
    cfg.launch.delay = 0.5;
    let mut w = PlaneWorld::new(cfg, 3).unwrap();
    let mut ev = Vec::new();
    let mut s = vec![0.0; port::N_SENSORS];
    // Park the racket in a corner: every ball is missed.
    let park = [0.38, -0.15, 1.66];
    let mut saw_lost_untracked = false;
    while w.time() < 12.0 {
        w.act(&park);
        w.advance(DT).unwrap();
        let before = ev.len();
        w.drain_events(&mut ev);
        if ev[before..].iter().any(|e| e.name() == "lost") {
            w.sense(&mut s);
            assert_eq!(s[port::TRACKED], -1.0);
            assert!(s[port::BALL_X].is_nan());
            assert_eq!(s[port::B_TIM], -1.0);
            saw_lost_untracked = true;
        }
    }
    let names: Vec<&str> = ev.iter().map(|e| e.name()).collect();
    let lost = names
        .iter()
        .position(|n| *n == "lost")
        .expect("a lost ball");
    assert_eq!(names[0], "launched");
    assert!(names[lost..].contains(&"launched"), "{names:?}");
    assert!(saw_lost_untracked);
    assert_eq!(w.hits(), 0);
}

#[test]
fn nan_motor_commands_and_bad_dt_are_handled() {
    let mut w = world(None, 1, 5.0);
    w.act(&[f64::NAN, f64::INFINITY, f64::NAN]);
    w.advance(DT).unwrap();
    let r = w.racket();
    assert!(r.x.is_finite() && r.y.is_finite() && r.phi.is_finite());
    assert!(w.advance(f64::NAN).is_err());
    assert!(w.advance(-0.02).is_err());
    assert!(w.advance(0.0).is_err());
    // Steps shorter than a physics sub-step add up.
    let t0 = w.time();
    for _ in 0..40 {
        w.advance(0.0005).unwrap();
    }
    assert!((w.time() - t0 - 0.02).abs() < 1e-9, "{}", w.time() - t0);
    // Commands beyond the hitting region are clamped to it (the hand at φ_init,
    // so the racket centre is where the arm placed it).
    w.act(&[5.0, 5.0, w.config().stroke.phi_init_deg.to_radians()]);
    w.advance(2.0).unwrap();
    assert!((w.racket().x - 0.38).abs() < 1e-9 && w.racket().y.abs() < 1e-9);
}

fn default_text() -> String {
    std::fs::read_to_string(crate::common::repo("worlds/plane.toml")).unwrap()
}

#[test]
fn bad_world_files_give_clear_errors() {
    let base = default_text();
    let cases: &[(&str, &str, &str)] = &[
        (
            "inclination_deg = 5.0",
            "inclination_deg = -5.0",
            "plane.inclination_deg",
        ),
        (
            "inclination_deg = 5.0",
            "inclination_deg = \"five\"",
            "inclination_deg",
        ),
        ("radius = 0.03", "radius = 0.0", "ball.radius"),
        ("rate_hz = 600.0", "rate_hz = 1e12", "physics.rate_hz"),
        ("speed = [0.6, 0.8]", "speed = [0.8, 0.6]", "launch.speed"),
        (
            "angle_deg = [95.0, 120.0]",
            "angle_deg = [95.0, 200.0]",
            "launch.angle_deg",
        ),
        (
            "safety_margin = 0.12",
            "safety_margin = 0.6",
            "plane.safety_margin",
        ),
        ("sigma_a_x = 0.15", "sigma_a_x = nan", "kalman.sigma_a_x"),
        ("min_frames = 3", "min_frames = -3", "min_frames"),
        (
            "heading_length = 10.0",
            "heading_lenght = 10.0",
            "heading_lenght",
        ),
        ("[predict]", "[predict", "plane.toml"),
        (
            "focal_px = 420.0",
            "focal_px = 4200.0",
            "camera does not see",
        ),
    ];
    for (from, to, expect) in cases {
        assert!(base.contains(from), "default file lacks {from}");
        let text = base.replacen(from, to, 1);
        let res = PlaneConfig::from_toml(Path::new("worlds/plane.toml"), &text)
            .and_then(|cfg| PlaneWorld::new(cfg, 1).map(|_| ()));
        let err = res.expect_err(&format!("{to} accepted"));
        assert!(
            err.message().contains(expect),
            "{to}: message {:?} should mention {expect}",
            err.message()
        );
    }
}

#[test]
fn bad_scenarios_give_clear_errors() {
    let dir = std::env::temp_dir().join(format!("dfc-plane-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cases: &[(&str, &str)] = &[
        (
            "[[obstacle]]\nkind = \"bounce\"\nsegment = [[0.0, 0.3], [0.1, 0.3]]\n",
            "kind",
        ),
        ("[[obstacle]]\nkind = \"reflect\"\n", "exactly one of"),
        (
            "[[obstacle]]\nkind = \"reflect\"\ncircle = { center = [0.0, 0.3], radius = -1.0 }\n",
            "radius",
        ),
        (
            "[[obstacle]]\nkind = \"reflect\"\nsegment = [[0.0, 0.3], [0.0, 0.3]]\n",
            "shorter",
        ),
        ("inclination_deg = 90.0\n", "inclination_deg"),
        ("[launch]\nspeed = 0.7\n", "missing field"),
        ("colour = \"red\"\n", "colour"),
    ];
    for (i, (text, expect)) in cases.iter().enumerate() {
        let p = dir.join(format!("bad{i}.toml"));
        std::fs::write(&p, text).unwrap();
        let err =
            PlaneConfig::load(None, p.to_str()).expect_err(&format!("scenario {text:?} accepted"));
        assert!(
            err.message().contains(expect) && err.message().contains(&format!("bad{i}.toml")),
            "{text:?}: {:?} should name the file and mention {expect}",
            err.message()
        );
    }
    let err = open(Some("no_such_scenario"), 1)
        .err()
        .expect("missing file accepted");
    assert!(
        err.message().contains("no_such_scenario"),
        "{}",
        err.message()
    );
}

#[test]
fn every_shipped_scenario_opens() {
    let dir = crate::common::repo("worlds/plane");
    let mut n = 0;
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            open(p.to_str(), 1).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            n += 1;
        }
    }
    assert!(n >= 4);
}

#[test]
fn ports_are_declared_with_units() {
    let w = world(None, 1, 5.0);
    assert_eq!(w.sensors().len(), port::N_SENSORS);
    assert_eq!(w.motors().len(), 3);
    for p in w.sensors().iter().chain(w.motors()) {
        assert!(!p.unit.is_empty() && !p.doc.is_empty(), "{}", p.name);
    }
    assert_eq!(w.sensors()[port::X_HP].name, "ball.x_hp");
    assert_eq!(w.sensors()[port::B_TIM].unit, "s");
    assert_eq!(w.motors()[port::PHI_EEF].unit, "rad");
}

/// Free rolling against the analytic solution and the energy kept through border
/// bounces, for several physics rates (the numbers of docs/plane.md); the shipped
/// rate must stay within 1 mm and lose under 1 % of speed per bounce.
#[test]
fn physics_rate_accuracy() {
    for rate in [150.0, 300.0, 600.0, 1200.0] {
        let mut cfg = PlaneConfig::load(None, None).unwrap();
        cfg.physics.rate_hz = rate;
        ideal(&mut cfg);
        cfg.launch.delay = 100.0; // no scheduled launch
        let mut w = PlaneWorld::new(cfg, 1).unwrap();
        let a = w.rolling_acceleration();
        let (x0, y0, v, ang) = (0.0, 0.05, 0.7, 100f64.to_radians());
        w.launch_now(x0, y0, v, ang);
        let t0 = w.time();
        let mut worst: f64 = 0.0;
        while w.time() - t0 < 1.5 - 1e-9 {
            w.advance(DT).unwrap();
            let t = w.time() - t0;
            let (p, _) = w.ball_truth();
            let ex = x0 + v * ang.cos() * t;
            let ey = y0 + v * ang.sin() * t - 0.5 * a * t * t;
            worst = worst.max((p[0] - ex).hypot(p[1] - ey));
        }
        // Bounce between the side borders: horizontal launch high on the plane.
        w.launch_now(0.0, 1.1, 2.0, 0.0);
        let mut ev = Vec::new();
        w.drain_events(&mut ev);
        let t1 = w.time();
        while w.time() - t1 < 1.6 {
            w.advance(DT).unwrap();
        }
        w.drain_events(&mut ev);
        let bounces = ev.iter().filter(|e| e.name() == "reflected").count();
        let (_, vel) = w.ball_truth();
        let kept = vel[0].abs() / 2.0;
        let loss = (1.0 - kept.powf(1.0 / bounces as f64)) * 100.0;
        eprintln!(
            "{rate:6.0} Hz: worst trajectory error over 1.5 s {:.3} mm; {bounces} bounces, \
             {loss:.3} % of |vx| lost per bounce",
            worst * 1e3
        );
        assert!(bounces >= 3, "{bounces} bounces");
        if rate == 600.0 {
            assert!(worst < 1e-3, "trajectory error {worst} m");
            assert!(loss < 1.0, "loss per bounce {loss} %");
        }
    }
}

#[test]
fn a_malformed_world_file_is_reported_without_rust_type_names() {
    let path = crate::common::scratch_file("plane-files", "bad-world.toml", "plane = 5\n");
    let e = dfc::world::plane::open_with(Some(&path), None, 1)
        .err()
        .expect("a number where a table belongs is an error");
    let m = e.to_string();
    assert!(m.contains("bad-world.toml") && m.contains("line 1"), "{m}");
    assert!(m.contains("expected a table"), "{m}");
    assert!(!m.contains("struct"), "{m}");
}
