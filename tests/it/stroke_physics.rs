//! The hit as the thesis has it (issue 21): contacts that lose energy, a racket
//! swung about the wrist by the hand, rolling resistance, and the camera's noise,
//! latency and dropped frames — each against the number the world file states.

use dfc::world::event::Hit;
use dfc::world::plane::{PlaneConfig, PlaneWorld, hand, port};
use dfc::world::{World, WorldEvent};
use nalgebra::Vector3;

const DT: f64 = 0.02;

fn config() -> PlaneConfig {
    PlaneConfig::load(None, Some("throw")).expect("world file")
}

/// The first `hit` event of a ball put on the plane at `(x, y)` rolling straight
/// down at `speed`, with the racket commanded by `racket(t)`; `None` after 3 s.
fn first_hit(
    cfg: PlaneConfig,
    y: f64,
    speed: f64,
    racket: impl Fn(f64) -> [f64; 3],
) -> Option<WorldEvent> {
    let mut w = PlaneWorld::new(cfg, 1).unwrap();
    let mut ev = Vec::new();
    // Let the scheduled launch happen, then replace it by our own.
    w.act(&racket(0.0));
    w.advance(DT).unwrap();
    w.drain_events(&mut ev);
    w.launch_now(0.0, y, speed, -std::f64::consts::FRAC_PI_2);
    ev.clear();
    while w.time() < 3.0 {
        w.act(&racket(w.time()));
        w.advance(DT).unwrap();
        w.drain_events(&mut ev);
        if let Some(h) = ev.iter().find(|e| e.hit().is_some()) {
            return Some(h.clone());
        }
    }
    None
}

fn hit(e: &WorldEvent) -> &Hit {
    e.hit().unwrap_or_else(|| panic!("a hit: {e:?}"))
}

#[test]
fn a_still_racket_returns_the_restitution_of_the_normal_speed() {
    let cfg = config();
    let e = cfg.ball.restitution.min(cfg.racket.restitution);
    assert!(e < 1.0, "the shipped world loses energy in a hit");
    // Racket face-up on the hitting line, not moving.
    let still = [0.0, 0.0, std::f64::consts::FRAC_PI_2];
    let h = first_hit(cfg, 0.2, 0.6, |_| still).expect("a hit");
    let (vin, vout) = (hit(&h).speed_in, hit(&h).speed_out);
    assert!(hit(&h).face_speed.abs() < 1e-9, "{}", h.detail());
    assert!(
        (vout / vin - e).abs() < 0.03,
        "|v_out|/|v_in| = {} for e = {e}: {}",
        vout / vin,
        h.detail()
    );
}

#[test]
fn a_swinging_racket_sends_the_ball_back_faster() {
    let cfg = config();
    let e = cfg.ball.restitution.min(cfg.racket.restitution);
    let phi0 = cfg.stroke.phi_init_deg.to_radians();
    assert!(
        cfg.racket.lever > 0.3,
        "the racket sits on the hand's lever"
    );
    // The hand turns from φ_init toward φ_init − ζ at 40°/s from t = 0.2 s: the
    // face moves forward at lever · 0.70 rad/s ≈ 0.28 m/s and meets the ball
    // (about 0.34 s) in the middle of the swing.
    let rate = 40f64.to_radians();
    let swing = move |t: f64| {
        let phi = (phi0 - rate * (t - 0.2).max(0.0)).max(phi0 - 10f64.to_radians());
        [0.0, -0.05, phi]
    };
    let h = first_hit(cfg.clone(), 0.2, 0.6, swing).expect("a hit");
    let (vin, vout, face) = (hit(&h).speed_in, hit(&h).speed_out, hit(&h).face_speed);
    assert!(
        (face - cfg.racket.lever * rate).abs() < 0.05,
        "face speed {face} m/s: {}",
        h.detail()
    );
    // Restitution in the racket's frame: v_out,n = −e v_in,n + (1 + e) v_face.
    let vin_n = -hit(&h).v_in[1];
    let predicted = e * vin_n + (1.0 + e) * face;
    let vout_n = hit(&h).v_out[1];
    assert!(
        (vout_n - predicted).abs() < 0.1 * predicted,
        "v_out,n {vout_n} against {predicted}: {}",
        h.detail()
    );
    assert!(vout > vin, "the swing adds speed: {}", h.detail());
    // And the racket met the ball ahead of where it was placed: the hand's arc.
    let placed = hit(&h).placed_y;
    assert!(hit(&h).racket_y > placed + 0.01, "{}", h.detail());
}

#[test]
fn the_hand_turns_the_racket_about_the_wrist() {
    let cfg = config();
    let (phi0, lever) = (cfg.stroke.phi_init_deg.to_radians(), cfg.racket.lever);
    let mut w = PlaneWorld::new(cfg, 3).unwrap();
    let cmd = [0.1, -0.04];
    let wrist = hand::wrist(cmd, phi0, lever);
    let mut s = vec![0.0; w.sensors().len()];
    // Place the racket first (the arm moves the wrist at ≤ 1.5 m/s).
    for _ in 0..25 {
        w.act(&[cmd[0], cmd[1], phi0]);
        w.advance(DT).unwrap();
    }
    for k in 0..40 {
        let phi = phi0 - 0.25 * f64::from(k).to_radians();
        w.act(&[cmd[0], cmd[1], phi]);
        w.advance(DT).unwrap();
        w.sense(&mut s);
        let (x, y) = (s[port::RACKET_X], s[port::RACKET_Y]);
        let r = ((x - wrist[0]).powi(2) + (y - wrist[1]).powi(2)).sqrt();
        assert!((r - lever).abs() < 1e-9, "step {k}: {r} m from the wrist");
    }
    // 10° of swing moved the centre up the slope by lever · 2 sin 5°.
    assert!(
        (s[port::RACKET_Y] - cmd[1] - lever * 2.0 * 5f64.to_radians().sin()).abs() < 0.01,
        "{}",
        s[port::RACKET_Y]
    );
}

#[test]
fn rolling_resistance_slows_the_ball_as_stated() {
    let cfg = config();
    let alpha = cfg.plane.inclination_deg.to_radians();
    let a_y = 5.0 / 7.0 * cfg.physics.gravity * alpha.sin();
    let a_rr = 5.0 / 7.0 * cfg.ball.rolling_resistance * cfg.physics.gravity * alpha.cos();
    assert!(a_rr > 0.0, "the shipped ball has rolling resistance");
    let mut w = PlaneWorld::new(cfg, 1).unwrap();
    w.act(&[0.38, -0.15, 1.66]);
    w.advance(DT).unwrap();
    let v0 = 0.8;
    w.launch_now(0.0, 0.05, v0, std::f64::consts::FRAC_PI_2);
    let t0 = w.time();
    // Going up, rolling and resistance both decelerate: the peak comes at
    // v0 / (a_y + a_rr), 6 % earlier at 5° than without resistance.
    let mut peak = None;
    let mut last = v0;
    while w.time() < t0 + 3.0 {
        w.advance(0.001).unwrap();
        let (_, v) = w.ball_truth();
        if last > 0.0 && v[1] <= 0.0 {
            peak = Some(w.time() - t0);
            break;
        }
        last = v[1];
    }
    let peak = peak.expect("the ball turned");
    let want = v0 / (a_y + a_rr);
    assert!(
        (peak - want).abs() < 0.01,
        "peak after {peak} s, stated {want} s (lossless {})",
        v0 / a_y
    );
}

#[test]
fn the_cameras_noise_on_the_plane_is_table_a1s() {
    // σ_z = 10 mm (Table A.1) at the hitting line: the pixel noise seen through the
    // camera's back-projection, per axis, averaged over the hitting region.
    let cfg = config();
    let w = PlaneWorld::new(cfg.clone(), 1).unwrap();
    let cam = w.camera();
    let (r_b, px) = (cfg.ball.radius, cfg.camera.pixel_noise_px);
    let mut sd = [0.0; 2];
    let n = 9;
    for i in 0..n {
        let x = -0.38 + 0.76 * f64::from(i) / f64::from(n - 1);
        let (u, v) = cam.project(Vector3::new(x, r_b, r_b)).unwrap();
        let p = cam.back_project(u, v, r_b).unwrap();
        let du = cam.back_project(u + 1.0, v, r_b).unwrap() - p;
        let dv = cam.back_project(u, v + 1.0, r_b).unwrap() - p;
        // Independent noise of σ px on u and v: σ_x² = σ²(du_x² + dv_x²), same for y.
        sd[0] += px * (du.x.powi(2) + dv.x.powi(2)).sqrt() / f64::from(n);
        sd[1] += px * (du.y.powi(2) + dv.y.powi(2)).sqrt() / f64::from(n);
    }
    let rms = ((sd[0].powi(2) + sd[1].powi(2)) / 2.0).sqrt();
    assert!(
        (rms - cfg.kalman.sigma_z_y).abs() < 0.0015,
        "σ on the plane at the hitting line: x {:.1} mm, y {:.1} mm",
        sd[0] * 1e3,
        sd[1] * 1e3
    );
}

/// When the filters first publish a track after a launch, s after it.
fn first_track(cfg: PlaneConfig) -> f64 {
    let mut w = PlaneWorld::new(cfg, 2).unwrap();
    let mut s = vec![0.0; w.sensors().len()];
    let launch = w.config().launch.delay;
    while w.time() < 3.0 {
        w.act(&[0.38, -0.15, 1.66]);
        w.advance(0.001).unwrap();
        w.sense(&mut s);
        if s[port::TRACKED] > 0.0 {
            return w.time() - launch;
        }
    }
    panic!("never tracked");
}

#[test]
fn camera_latency_delays_the_track_by_itself() {
    let mut cfg = config();
    cfg.camera.drop_rate = 0.0;
    cfg.camera.latency = 0.0;
    let prompt = first_track(cfg.clone());
    cfg.camera.latency = 0.1;
    let late = first_track(cfg.clone());
    assert!(
        (late - prompt - 0.1).abs() < 0.002,
        "tracked after {prompt} s without latency, {late} s with 0.1 s"
    );
    // Every frame dropped: never tracked is an error of the test, so 0.9 it is:
    // the track comes later than with none dropped, the estimate still comes.
    cfg.camera.latency = 0.0;
    cfg.camera.drop_rate = 0.9;
    assert!(first_track(cfg) > prompt);
}
