//! The CoRA arm end to end: the robot file, the link over the simulated bus with a
//! scripted task-space trajectory, every injected fault ending in the broadcast halt
//! within one control period (asserted on the frames), a run over SLCAN on a
//! pseudo-terminal pair, the command line, and python-can's SLCAN master talking to
//! `dfc cora simulate`.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use dfc::robot::can::slcan::{SlcanAdapter, SlcanMaster};
use dfc::robot::can::{BusLog, Logged, Logging};
use dfc::robot::clock::{SharedClock, VirtualClock, WallClock};
use dfc::robot::description::Robot;
use dfc::robot::link::Link;
use dfc::robot::powercube::{Message, decode};
use dfc::robot::sim::{Fault, FaultKind, SimModules, SimTransport, serve};
use dfc::robot::world::{Bus, RobotWorld, THETA0};
use dfc::world::World;
use dfc::world::plane::port;

use crate::common::wall_clock_turn;

const DT: f64 = 0.02;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn robot() -> Robot {
    Robot::load(&root().join("robots/cora.toml")).expect("robots/cora.toml")
}

fn plane() -> dfc::world::plane::PlaneWorld {
    dfc::world::plane::open(None, 1).expect("plane world")
}

/// A lock-step simulated bus; the modules stay reachable for fault injection.
fn sim_bus(robot: &Robot) -> (Bus, Arc<Mutex<SimModules>>, BusLog, VirtualClock) {
    let clock = VirtualClock::new();
    let t = SimTransport::new(
        SimModules::for_robot(robot),
        Arc::new(clock.clone()),
        robot.bitrate,
    );
    let (modules, log) = (t.modules(), t.log());
    let bus = Bus {
        transport: Box::new(t),
        clock: Arc::new(clock.clone()),
        virtual_clock: Some(clock.clone()),
        log: Some(log.clone()),
    };
    (bus, modules, log, clock)
}

/// A scripted task-space trajectory like the hitting movements: track along the
/// base line, go out to the hitting line, swing, come back.
fn scripted(t: f64) -> [f64; 3] {
    let x = 0.25 * (0.8 * t).sin();
    let y = -0.08 + 0.06 * (0.5 * t).sin().max(0.0);
    let phi = (90.0 + 15.0 * (1.3 * t).sin()).to_radians();
    [x, y, phi]
}

fn is_halt(l: &Logged) -> bool {
    l.from_master && l.frame == Link::halt_frame()
}

/// A broadcast halt among the frames from index `n` on, and no motion after it.
fn halted_after(log: &BusLog, n: usize) -> bool {
    let frames = log.snapshot();
    let Some(h) = frames[n..].iter().position(is_halt) else {
        return false;
    };
    !frames[n + h..].iter().any(is_motion)
}

fn is_motion(l: &Logged) -> bool {
    l.from_master
        && matches!(
            decode(&l.frame),
            Ok(Message::Command(
                _,
                dfc::robot::powercube::Command::Move { .. }
            ))
        )
}

#[test]
fn a_scripted_trajectory_over_the_simulated_bus() {
    let r = robot();
    let (bus, _modules, log, clock) = sim_bus(&r);
    let mut w = RobotWorld::start(r.clone(), plane(), bus, DT, false).expect("start");
    eprintln!(
        "start-up on the simulated bus: {:.2} s virtual (scan, reset, home 1 s, limits, approach), {} frames",
        w.startup.seconds,
        log.snapshot().len()
    );
    assert!(w.startup.others.is_empty());
    assert_eq!(w.startup.found, vec![3, 4, 5, 6, 7, 8, 15, 21]);
    let before = log.snapshot().len();
    let t_run = clock.now_secs();
    let mut sensors = vec![0.0; w.sensors().len()];
    let mut worst = 0.0f64;
    let steps = 500;
    for k in 0..steps {
        let t = k as f64 * DT;
        w.sense(&mut sensors);
        let cmd = scripted(t);
        w.act(&cmd);
        w.advance(DT).unwrap_or_else(|e| panic!("step {k}: {e}"));
        if k > 100 {
            // The racket the plane sees (through FK of the feedback) follows the
            // scripted command, a few periods behind.
            // On the hand's arc: the command places the racket with the hand at
            // φ_init, the hand's turn moves it (world::plane::hand).
            let lag = scripted(t - 3.0 * DT);
            let cfg = w.plane().config();
            let [lx, ly] = dfc::world::plane::hand::racket_centre(
                [lag[0], lag[1]],
                lag[2],
                cfg.stroke.phi_init_deg.to_radians(),
                cfg.racket.lever,
            );
            let e = (sensors[port::RACKET_X] - lx).hypot(sensors[port::RACKET_Y] - ly);
            worst = worst.max(e);
        }
        for i in 0..8 {
            assert!(sensors[THETA0 + i].is_finite());
        }
    }
    let frames = log.snapshot().len() - before;
    eprintln!(
        "{steps} periods: {frames} frames ({:.1} per period), racket within {:.1} mm of the command 3 periods earlier, worst ack wait {:.2} ms (virtual, 1 Mbit/s)",
        frames as f64 / steps as f64,
        worst * 1e3,
        w.link().stats().worst_ack * 1e3
    );
    assert_eq!(
        frames,
        steps * 17,
        "8 FSTEP_ACK + 8 acks + 1 start per period"
    );
    assert!(worst < 0.02, "tracking {worst} m");
    assert!((clock.now_secs() - t_run - steps as f64 * DT).abs() < 1e-6);
    // Dropping the world halts the arm.
    drop(w);
    assert!(is_halt(log.snapshot().last().unwrap()));
}

trait Secs {
    fn now_secs(&self) -> f64;
}
impl Secs for VirtualClock {
    fn now_secs(&self) -> f64 {
        dfc::robot::clock::Clock::now(self)
    }
}

/// Start, run a few periods, inject `kind` on joint 4's module (15) to act at its
/// next motion command, run until the error; check the halt on the frames.
fn fault_run(kind: FaultKind) -> (String, f64, usize) {
    let r = robot();
    let (bus, modules, log, _clock) = sim_bus(&r);
    let mut w = RobotWorld::start(r, plane(), bus, DT, false).expect("start");
    let mut sensors = vec![0.0; w.sensors().len()];
    for k in 0..20 {
        w.sense(&mut sensors);
        w.act(&scripted(k as f64 * DT));
        w.advance(DT).expect("before the fault");
    }
    let motions = modules.lock().unwrap().modules()[4].motions();
    modules
        .lock()
        .unwrap()
        .inject(Fault {
            module: 15,
            kind,
            at: 0.0,
            after_motions: Some(motions + 1),
        })
        .unwrap();
    let mut err = None;
    for k in 20..200 {
        w.sense(&mut sensors);
        w.act(&scripted(k as f64 * DT));
        if let Err(e) = w.advance(DT) {
            err = Some(e.to_string());
            break;
        }
    }
    let err = err.unwrap_or_else(|| panic!("{kind:?}: no error"));
    // When the module went wrong: the fault (no answer), or the error state it led to.
    let events = modules.lock().unwrap().events().to_vec();
    let t_fault = events
        .iter()
        .filter(|e| e.module == 15)
        .map(|e| e.t)
        .reduce(f64::max)
        .expect("a fault event");
    let frames = log.snapshot();
    let halt = frames
        .iter()
        .find(|l| l.t >= t_fault - 1e-9 && is_halt(l))
        .unwrap_or_else(|| panic!("{kind:?}: no halt after the fault"));
    let delay = halt.t - t_fault;
    assert!(delay <= DT, "{kind:?}: halt {delay} s after the fault");
    let between = frames
        .iter()
        .filter(|l| l.t > t_fault && l.t < halt.t)
        .count();
    // Nothing moves after the halt.
    assert!(
        !frames.iter().any(|l| l.t > halt.t && is_motion(l)),
        "{kind:?}: motion after the halt"
    );
    (err, delay, between)
}

#[test]
fn every_fault_ends_in_the_broadcast_halt_within_one_period() {
    for (kind, says) in [
        (
            FaultKind::NoAnswer,
            "no acknowledge within 10 ms to FSTEP_ACK",
        ),
        (FaultKind::Error, "NOT_OK"),
        (FaultKind::PowerFault, "POWERFAULT"),
        (FaultKind::FollowingError, "TOW_ERROR"),
        (FaultKind::Missing, "no acknowledge"),
    ] {
        let (err, delay, between) = fault_run(kind);
        eprintln!(
            "{:>16}: halt {:5.2} ms after the fault, {between} frames between: {err}",
            kind.name(),
            delay * 1e3
        );
        assert!(err.contains("module 15 (joint 4, elbow)"), "{err}");
        assert!(err.contains(says), "{kind:?}: {err}");
        assert!(err.contains("halted every module (0x100 [02])"), "{err}");
    }
}

#[test]
fn a_module_missing_from_the_start_stops_the_start_up_before_anything_moves() {
    let r = robot();
    let (bus, modules, log, _) = sim_bus(&r);
    modules
        .lock()
        .unwrap()
        .inject(Fault {
            module: 21,
            kind: FaultKind::Missing,
            at: 0.0,
            after_motions: None,
        })
        .unwrap();
    let e = RobotWorld::start(r, plane(), bus, DT, false)
        .err()
        .expect("no start");
    let e = e.to_string();
    assert!(
        e.contains("module 21 (joint 5, forearm-roll): missing from the bus"),
        "{e}"
    );
    let frames = log.snapshot();
    assert!(frames.iter().any(is_halt));
    assert!(
        !frames.iter().any(is_motion),
        "a motion frame before the chain was checked"
    );
}

#[test]
fn a_power_fault_at_power_on_fails_the_start_up() {
    let r = robot();
    let (bus, modules, log, _) = sim_bus(&r);
    modules
        .lock()
        .unwrap()
        .inject(Fault {
            module: 7,
            kind: FaultKind::PowerFault,
            at: 0.0,
            after_motions: None,
        })
        .unwrap();
    let e = RobotWorld::start(r, plane(), bus, DT, false)
        .err()
        .expect("no start")
        .to_string();
    assert!(
        e.contains("module 7 (joint 6, wrist-pitch)") && e.contains("POWERFAULT"),
        "{e}"
    );
    assert!(!log.snapshot().iter().any(is_motion));
}

fn started() -> (RobotWorld, BusLog) {
    let r = robot();
    let (bus, _, log, _) = sim_bus(&r);
    (
        RobotWorld::start(r, plane(), bus, DT, false).expect("start"),
        log,
    )
}

#[test]
fn a_nan_target_halts_in_the_same_period() {
    let (mut w, log) = started();
    w.act(&[0.0, -0.08, 1.6]);
    w.advance(DT).unwrap();
    let n = log.snapshot().len();
    w.act(&[f64::NAN, -0.08, 1.6]);
    let e = w.advance(DT).unwrap_err().to_string();
    assert!(e.contains("NaN target on racket.x_eef"), "{e}");
    let after = &log.snapshot()[n..];
    assert!(
        is_halt(&after[0]),
        "the halt is the first frame: {:?}",
        after.first()
    );
    assert!(!after.iter().any(is_motion));
    // The world stays stopped.
    assert!(w.advance(DT).is_err());
}

#[test]
fn a_target_beyond_a_joint_limit_is_refused_naming_the_joint() {
    let wide = robot();
    let mut r = wide.clone();
    let at = |x: f64, y: f64, deg: f64| dfc::robot::kinematics::TaskPose {
        x,
        y,
        phi: deg.to_radians(),
    };
    // The elbow's range: from home (0) to just past the start pose; a racket pose
    // that folds the elbow further is beyond it.
    let q = r.kinematics.ik(at(0.0, -0.08, 95.0), None).unwrap();
    let (lo, hi) = (q[4].min(0.0) - 0.05, q[4].max(0.0) + 0.05);
    let far = [
        at(0.0, -0.15, 95.0),
        at(0.3, -0.15, 70.0),
        at(-0.3, -0.15, 110.0),
        at(0.3, 0.0, 70.0),
    ]
    .into_iter()
    .find(|t| {
        let q = wide.kinematics.ik(*t, None).unwrap();
        !(lo..=hi).contains(&q[4])
    })
    .expect("a pose beyond the narrowed elbow range");
    r.joints[4].min = lo;
    r.joints[4].max = hi;
    r.kinematics.ranges[4].min = lo;
    r.kinematics.ranges[4].max = hi;
    // The modules keep their own (wide) limits; the file's narrow ones apply.
    let clock = VirtualClock::new();
    let t = SimTransport::new(
        SimModules::for_robot(&wide),
        Arc::new(clock.clone()),
        r.bitrate,
    );
    let log = t.log();
    let bus = Bus {
        transport: Box::new(t),
        clock: Arc::new(clock.clone()),
        virtual_clock: Some(clock),
        log: Some(log.clone()),
    };
    let mut w = RobotWorld::start(r, plane(), bus, DT, false).expect("start");
    let mut err = None;
    for k in 0..400 {
        w.act(&[far.x, far.y, far.phi]);
        if let Err(e) = w.advance(DT) {
            err = Some((k, e.to_string()));
            break;
        }
    }
    let (_, e) = err.unwrap_or_else(|| {
        panic!(
            "no limit error: elbow at {} in [{lo}, {hi}], racket {:?}",
            w.targets()[4],
            (
                w.plane().racket().x,
                w.plane().racket().y,
                w.plane().racket().phi
            )
        )
    });
    assert!(
        e.contains("module 15 (joint 4, elbow)") && e.contains("outside its range"),
        "{e}"
    );
    assert!(halted_after(&log, 0));
}

#[test]
fn a_jump_beyond_the_velocity_limit_halts_naming_the_module() {
    let r = robot();
    let (bus, _, log, _) = sim_bus(&r);
    let mut link = Link::new(bus.transport, bus.clock, r, DT);
    let s = link.startup().expect("startup");
    let mut q = s.positions;
    q[2] += 0.5; // 25 rad/s over one period
    let e = link.cycle(&q).unwrap_err();
    assert_eq!(e.module, Some(5));
    assert!(e.to_string().contains("beyond its velocity limit"), "{e}");
    assert!(halted_after(&log, 0));
    assert!(
        link.cycle(&s.positions).is_err(),
        "halted links do not move"
    );
}

#[test]
fn a_jump_beyond_the_acceleration_limit_is_refused_and_a_shaped_stream_is_not() {
    let r = robot();
    let (bus, _, log, _) = sim_bus(&r);
    let mut link = Link::new(bus.transport, bus.clock, r.clone(), DT);
    let s = link.startup().expect("startup");
    let mut q = s.positions;
    q[2] += 0.08; // 4 rad/s from rest in one 20 ms period: 200 rad/s², velocity within
    let e = link.cycle(&q).unwrap_err();
    assert_eq!(e.module, Some(5));
    let m = e.to_string();
    assert!(
        m.contains("module 5 (joint 2, shoulder-pitch)")
            && m.contains("needs 200.000 rad/s²")
            && m.contains("beyond its acceleration limit 10.000 rad/s²"),
        "{m}"
    );
    assert!(halted_after(&log, 0));

    // The same move on the link's ramp: every period taken, the velocity and
    // acceleration by finite differences within the limits, and it arrives.
    let (bus, _, _, _) = sim_bus(&r);
    let mut link = Link::new(bus.transport, bus.clock, r, DT);
    let s = link.startup().expect("startup");
    let mut want = s.positions;
    want[2] += 1.0;
    want[4] -= 0.5;
    let mut sent = vec![s.positions];
    for _ in 0..150 {
        let q = link.shape(&want, 0.98);
        link.cycle(&q).expect("a shaped stream is taken");
        sent.push(q);
    }
    let (mut vmax, mut amax) = (0.0f64, 0.0f64);
    for w in sent.windows(3) {
        for ((a, b), c) in w[0].iter().zip(w[1]).zip(w[2]) {
            let (v0, v1) = ((b - a) / DT, (c - b) / DT);
            vmax = vmax.max(v1.abs());
            amax = amax.max((v1 - v0).abs() / DT);
        }
    }
    assert!(
        vmax <= 0.98 * 5.0 + 1e-9 && amax <= 0.98 * 10.0 + 1e-6,
        "{vmax} {amax}"
    );
    assert!(amax > 9.0, "it ramps at the limit: {amax}");
    assert_eq!(sent.last().unwrap(), &want, "arrived");
}

#[test]
fn a_servo_that_cannot_follow_trips_its_following_error_naming_the_module() {
    let mut r = robot();
    // A slow servo: at 4.9 rad/s a 50 ms lag trails by 0.245 rad, beyond 0.05 rad.
    r.joints[2].servo_lag = 0.05;
    r.joints[2].following_error = 0.05;
    let (bus, modules, log, _) = sim_bus(&r);
    let mut link = Link::new(bus.transport, bus.clock, r, DT);
    let s = link.startup().expect("startup");
    let mut want = s.positions;
    want[2] += 2.0;
    let e = (0..200)
        .find_map(|_| {
            let q = link.shape(&want, 0.98);
            link.cycle(&q).err()
        })
        .expect("a following-error trip");
    let m = e.to_string();
    assert_eq!(e.module, Some(5), "{m}");
    assert!(
        m.contains("TOW_ERROR") && m.contains("following error") && m.contains("0.0500 rad"),
        "{m}"
    );
    assert!(halted_after(&log, 0));
    let ms = modules.lock().unwrap();
    let m5 = ms.modules().iter().find(|m| m.id().get() == 5).unwrap();
    assert!(m5.state().has(dfc::robot::powercube::CubeState::TOW_ERROR));
    assert!(m5.state().has(dfc::robot::powercube::CubeState::ERROR));
    // The others kept their profiles: nothing tripped but module 5.
    for m in ms.modules().iter().filter(|m| m.id().get() != 5) {
        assert!(!m.state().has(dfc::robot::powercube::CubeState::TOW_ERROR));
    }
}

#[test]
fn forward_kinematics_of_encoder_quantised_joints_stays_within_its_bound() {
    let r = robot();
    let enc = r.joints[0].encoder;
    assert!(r.joints.iter().all(|j| j.encoder == enc));
    // Each joint's half step turns the rest of the chain about its axis; no point
    // of the chain is farther from any axis than the chain is long (1.2022 m from
    // the trunk axis to the grip point, robots/cora.toml), so the grip point moves
    // at most 8 × 1.2022 m × enc / 2 = 0.48 mm at 1e-4 rad.
    let bound = 8.0 * 1.2022 * enc / 2.0;
    assert!(bound < 0.5e-3, "{bound}");
    let mut seed = 1u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut worst = 0.0f64;
    for _ in 0..2000 {
        let mut q = [0.0; 8];
        for (i, x) in q.iter_mut().enumerate() {
            *x = r.joints[i].min + rnd() * (r.joints[i].max - r.joints[i].min);
        }
        let quantised = q.map(|x| (x / enc).round() * enc);
        let d = (r.kinematics.fk(&q).grip - r.kinematics.fk(&quantised).grip).norm();
        assert!(d <= bound, "{d} > {bound} at {q:?}");
        worst = worst.max(d);
    }
    assert!(worst > 0.0 && worst < bound);
}

#[test]
fn an_interrupt_halts_at_the_next_period() {
    let (mut w, log) = started();
    w.act(&[0.0, -0.08, 1.6]);
    w.advance(DT).unwrap();
    w.link_mut().interrupt_flag().store(true, Ordering::Relaxed);
    w.act(&[0.0, -0.08, 1.6]);
    let e = w.advance(DT).unwrap_err().to_string();
    assert!(e.contains("interrupted (SIGINT/SIGTERM)"), "{e}");
    assert!(halted_after(&log, 0));
}

#[test]
fn a_missed_deadline_in_real_time_halts() {
    let _turn = wall_clock_turn();
    let r = robot();
    let clock: SharedClock = Arc::new(WallClock::new());
    let mut r = r;
    // A period may take up to 2 dt (40 ms) before it counts as missed.
    r.link.deadline_slack = 1.0;
    let m = SimModules::for_robot(&r);
    let t = SimTransport::new(m, clock.clone(), r.bitrate);
    let log = t.log();
    let bus = Bus {
        transport: Box::new(t),
        clock,
        virtual_clock: None,
        log: Some(log.clone()),
    };
    let mut w = RobotWorld::start(r, plane(), bus, DT, true).expect("start");
    w.act(&[0.0, -0.08, 1.6]);
    w.advance(DT).unwrap();
    w.act(&[0.0, -0.08, 1.6]);
    w.advance(DT).unwrap();
    let n = log.snapshot().len();
    std::thread::sleep(Duration::from_millis(150));
    w.act(&[0.0, -0.08, 1.6]);
    let e = w.advance(DT).unwrap_err();
    assert!(
        e.missed_deadline(),
        "the driver counts it in the summary: {e}"
    );
    let e = e.to_string();
    assert!(e.contains("missed deadline"), "{e}");
    assert!(is_halt(&log.snapshot()[n]), "the halt comes first");
}

/// Serve the simulated modules over SLCAN on a new pseudo-terminal in a thread.
fn slcan_server(faults: Vec<Fault>) -> (String, Arc<AtomicBool>, std::thread::JoinHandle<u64>) {
    let r = robot();
    let (mut adapter, path) = SlcanAdapter::on_new_pty().expect("pty");
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let h = std::thread::spawn(move || {
        let mut m = SimModules::for_robot(&r).with_faults(&faults).unwrap();
        serve(&mut adapter, &mut m, &WallClock::new(), &s, None).unwrap_or(0)
    });
    (path.display().to_string(), stop, h)
}

#[test]
fn a_run_over_slcan_on_a_pseudo_terminal() {
    let _turn = wall_clock_turn();
    let (path, stop, server) = slcan_server(vec![Fault {
        module: 8,
        kind: FaultKind::Error,
        at: 6.0,
        after_motions: None,
    }]);
    let mut r = robot();
    // A pseudo-terminal and a serving thread on a shared two-core machine where
    // other builds run: allow 100 ms for a period's acknowledges and run at 10 Hz
    // (alone, the worst wait is about 6 ms in a debug build).
    r.link.ack_timeout = 0.1;
    r.link.command_timeout = 0.3;
    r.link.deadline_slack = 1.0;
    const DT: f64 = 0.1;
    let t0 = Instant::now();
    let master = SlcanMaster::open_device(&path, r.bitrate).expect("open the SLCAN master");
    let log = BusLog::default();
    let bus = Bus {
        transport: Box::new(Logging::new(master, log.clone())),
        clock: Arc::new(WallClock::new()),
        virtual_clock: None,
        log: None,
    };
    let mut w = RobotWorld::start(r, plane(), bus, DT, true).expect("start over SLCAN");
    let startup = t0.elapsed().as_secs_f64();
    let frames_startup = log.snapshot().len();
    let mut sensors = vec![0.0; w.sensors().len()];
    let mut deadline = Instant::now();
    let mut err = None;
    let mut steps = 0;
    let run0 = Instant::now();
    for k in 0..400 {
        w.sense(&mut sensors);
        w.act(&scripted(k as f64 * DT));
        if let Err(e) = w.advance(DT) {
            err = Some(e.to_string());
            break;
        }
        steps += 1;
        deadline += Duration::from_secs_f64(DT);
        if let Some(d) = deadline.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
    }
    eprintln!(
        "SLCAN on a pty: start-up {startup:.2} s wall ({frames_startup} frames), then {steps} periods at 10 Hz in {:.2} s, worst ack wait {:.2} ms",
        run0.elapsed().as_secs_f64(),
        w.link().stats().worst_ack * 1e3
    );
    // The error bit (module 8 at 6 s on the server's clock) stops the run with the halt.
    let e = err.expect("the injected error");
    assert!(
        e.contains("module 8 (joint 7, wrist-roll)") && e.contains("NOT_OK"),
        "{e}"
    );
    assert!(steps > 10, "{steps} periods before the fault");
    assert!(halted_after(&log, frames_startup));
    stop.store(true, Ordering::Relaxed);
    drop(w);
    assert!(server.join().unwrap() > 100);
}

fn dfc() -> Command {
    Command::new(env!("CARGO_BIN_EXE_dfc"))
}

#[test]
fn dfc_check_reads_robot_files_with_located_diagnostics() {
    let out = dfc()
        .arg("check")
        .arg(root().join("robots/cora.toml"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.stderr.is_empty());
    let dir = std::env::temp_dir().join(format!("dfc-cora-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    let text = std::fs::read_to_string(root().join("robots/cora.toml"))
        .unwrap()
        .replacen("module = 21", "module = 3", 1);
    std::fs::write(&bad, text).unwrap();
    let out = dfc().arg("check").arg(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("error[dfc::robot-duplicate-module]"), "{err}");
    assert!(err.contains("bad.toml:87:10"), "{err}");
    assert!(err.contains("= hint:"), "{err}");
    let json = dfc()
        .args(["check", "--format", "json"])
        .arg(&bad)
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    assert_eq!(v["diagnostics"][0]["line"], 87);
}

#[test]
fn the_checked_in_robot_schema_is_current() {
    let on_disk = std::fs::read_to_string(root().join("schemas/robot.schema.json")).unwrap();
    assert!(
        on_disk == dfc::robot::description::json_schema(),
        "schemas/robot.schema.json is stale: run `cargo run -- schema --robot > schemas/robot.schema.json`"
    );
    let out = dfc().args(["schema", "--robot"]).output().unwrap();
    assert_eq!(String::from_utf8_lossy(&out.stdout), on_disk);
    let first = std::fs::read_to_string(root().join("robots/cora.toml")).unwrap();
    assert!(first.starts_with("#:schema ../schemas/robot.schema.json"));
}

#[test]
fn dfc_run_with_the_robot_over_the_simulated_bus() {
    let arch = root().join("tests/cora/track.toml");
    let out = dfc()
        .current_dir(root())
        .arg("run")
        .arg(&arch)
        .args([
            "--world",
            "plane",
            "--robot",
            "cora",
            "--can",
            "sim",
            "--duration",
            "10",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("cora.ready"), "{err}");
    let hits = err.lines().filter(|l| l.contains(" hit (")).count();
    assert!(hits >= 2, "{hits} hits: {err}");
    // An injected fault: exit 1, the module named.
    let out = dfc()
        .current_dir(root())
        .arg("run")
        .arg(&arch)
        .args([
            "--world",
            "plane",
            "--robot",
            "cora",
            "--can",
            "sim",
            "--faults",
            "6:power-fault@3.5",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("module 6 (joint 3, upper-arm-roll)") && err.contains("POWERFAULT"),
        "{err}"
    );
    // Hardware buses need real time; an unknown transport is a usage error.
    for can in ["socketcan:can0", "usb:x"] {
        let out = dfc()
            .current_dir(root())
            .arg("run")
            .arg(&arch)
            .args(["--world", "plane", "--robot", "cora", "--can", can])
            .output()
            .unwrap();
        assert_eq!(
            out.status.code(),
            Some(2),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

#[test]
fn sigint_halts_a_real_time_run() {
    let _turn = wall_clock_turn();
    let child = dfc()
        .current_dir(root())
        .arg("run")
        .arg(root().join("tests/cora/track.toml"))
        .args([
            "--world",
            "plane",
            "--robot",
            "cora",
            "--can",
            "sim",
            "--realtime",
            "--duration",
            "30",
        ])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Start-up (homing 1 s, the approach) plus a little running.
    std::thread::sleep(Duration::from_secs(5));
    let pid = child.id() as i32;
    // SIGINT, as Ctrl-C sends it.
    let _ = Command::new("kill")
        .args(["-INT", &pid.to_string()])
        .status();
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    // The run stops between steps (exit 128 + SIGINT) and the robot world halts
    // every module on the way out.
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(
        err.contains("interrupted by SIGINT") && err.contains("world: every module halted"),
        "{err}"
    );
}

#[test]
fn dfc_cora_lab_tools_on_the_simulated_bus() {
    let out = dfc()
        .args(["cora", "home", "--can", "sim"])
        .current_dir(root())
        .output()
        .unwrap();
    let so = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(so.contains("8 modules homed and checked"), "{so}");
    assert!(
        so.contains("that simulation ended with this command"),
        "{so}"
    );
    // Each --can sim command has its own simulation, and status says so: the
    // modules home homed are gone.
    let out = dfc()
        .args(["cora", "status", "--can", "sim"])
        .current_dir(root())
        .output()
        .unwrap();
    let so = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{so}");
    assert!(
        so.starts_with("--can sim: a fresh simulation, made for this command alone"),
        "{so}"
    );
    assert!(so.contains("dfc cora simulate --can slcan:pty"), "{so}");
    assert_eq!(so.matches("rad, not homed, CubeState").count(), 8, "{so}");
    let out = dfc().args(["cora", "--help"]).output().unwrap();
    let help = String::from_utf8_lossy(&out.stdout);
    assert!(
        help.contains("make a simulation of") && help.contains("dfc cora simulate --can slcan:pty"),
        "{help}"
    );
    let out = dfc()
        .args(["cora", "scan", "--can", "sim"])
        .current_dir(root())
        .output()
        .unwrap();
    let so = String::from_utf8_lossy(&out.stdout);
    assert!(so.contains("module 15: joint 4 (elbow)"), "{so}");
    let out = dfc()
        .args(["cora", "scan", "--can", "sim", "--faults", "8:missing"])
        .current_dir(root())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("modules not on the bus: 8"));
    // Times that are not finite and non-negative are refused, not taken.
    for (args, want) in [
        (
            &["simulate", "--seconds", "inf"][..],
            "--seconds inf: give a finite",
        ),
        (
            &["simulate", "--seconds=-1"][..],
            "--seconds -1: give a finite",
        ),
        (
            &["scan", "--faults", "15:error@-1"][..],
            "`-1` is not a time in seconds",
        ),
        (
            &["scan", "--faults", "15:error@nan"][..],
            "`nan` is not a time in seconds",
        ),
    ] {
        let out = dfc()
            .arg("cora")
            .args(args)
            .args([
                "--can",
                if args[0] == "simulate" {
                    "slcan:pty"
                } else {
                    "sim"
                },
            ])
            .current_dir(root())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
    }
}

/// Start `dfc cora simulate --can slcan:pty` and read the pty's path.
fn simulate(extra: &[&str]) -> (std::process::Child, String) {
    let mut child = dfc()
        .args(["cora", "simulate", "--can", "slcan:pty", "--seconds", "60"])
        .args(extra)
        .current_dir(root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    (child, line.trim().to_string())
}

#[test]
fn our_link_against_dfc_cora_simulate() {
    let _turn = wall_clock_turn();
    let (mut child, path) = simulate(&[]);
    assert!(Path::new(&path).exists(), "{path}");
    // The shipped file's 50 ms per start-up command, relaxed for a loaded machine.
    let dir = std::env::temp_dir().join(format!("dfc-cora-link-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("cora.toml");
    let text = std::fs::read_to_string(root().join("robots/cora.toml"))
        .unwrap()
        .replacen("command_timeout = 0.05", "command_timeout = 0.5", 1);
    std::fs::write(&file, text).unwrap();
    let out = dfc()
        .args(["cora", "home", "--robot"])
        .arg(&file)
        .args(["--can", &format!("slcan:{path}")])
        .current_dir(root())
        .output()
        .unwrap();
    // The simulation outlives the command: status on the same pty sees the
    // modules home has homed (and halted at its end).
    let status = dfc()
        .args(["cora", "status", "--robot"])
        .arg(&file)
        .args(["--can", &format!("slcan:{path}")])
        .current_dir(root())
        .output()
        .unwrap();
    let _ = child.kill();
    let _ = child.wait();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!(
        "dfc cora home over SLCAN: {}",
        String::from_utf8_lossy(&out.stdout).trim()
    );
    let so = String::from_utf8_lossy(&status.stdout);
    assert!(
        status.status.success(),
        "{so}{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let joints: Vec<&str> = so.lines().filter(|l| l.starts_with("joint ")).collect();
    assert_eq!(joints.len(), 8, "{so}");
    assert!(
        joints
            .iter()
            .all(|l| l.contains("HOME_OK") && l.contains("HALTED") && !l.contains("not homed")),
        "{so}"
    );
    assert!(!so.contains("fresh simulation"), "{so}");
}

/// python-can's own SLCAN master (an implementation we did not write) scans,
/// resets, homes and steps the modules `dfc cora simulate` serves.
#[test]
fn python_can_talks_to_dfc_cora_simulate() {
    let _turn = wall_clock_turn();
    let py = crate::common::python::python();
    let (mut child, path) = simulate(&[]);
    let out = Command::new(py)
        .arg(root().join("tests/cora/python_can_master.py"))
        .arg(&path)
        .output()
        .unwrap();
    let _ = child.kill();
    let _ = child.wait();
    let so = String::from_utf8_lossy(&out.stdout);
    let se = String::from_utf8_lossy(&out.stderr);
    eprintln!("python-can said:\n{so}{se}");
    assert!(
        out.status.success(),
        "python-can's master failed against dfc cora simulate"
    );
    assert!(
        so.contains("found modules [3, 4, 5, 6, 7, 8, 15, 21]"),
        "{so}"
    );
    assert!(so.contains("all homed"), "{so}");
}

/// `dfc cora halt` on an adapter that never stops sending frames (a pty whose
/// other end this test plays): the broadcast halt is the first line written,
/// before anything is read, it is sent again once the channel is open, and the
/// command ends within its deadlines.
#[test]
fn dfc_cora_halt_reaches_an_adapter_that_never_stops_talking() {
    use std::io::{Read, Write};
    let pty = nix::pty::openpty(None, None).expect("a pseudo-terminal");
    let path = nix::unistd::ttyname(&pty.slave).expect("its name");
    // Raw from the start: no echo of what this side writes.
    let mut t = nix::sys::termios::tcgetattr(&pty.slave).unwrap();
    nix::sys::termios::cfmakeraw(&mut t);
    nix::sys::termios::tcsetattr(&pty.slave, nix::sys::termios::SetArg::TCSANOW, &t).unwrap();
    let mut master = std::fs::File::from(pty.master);
    let flags = nix::fcntl::fcntl(&master, nix::fcntl::FcntlArg::F_GETFL).unwrap();
    let flags = nix::fcntl::OFlag::from_bits_truncate(flags) | nix::fcntl::OFlag::O_NONBLOCK;
    nix::fcntl::fcntl(&master, nix::fcntl::FcntlArg::F_SETFL(flags)).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let heard = Arc::new(Mutex::new(Vec::<u8>::new()));
    let babbler = {
        let (stop, heard) = (Arc::clone(&stop), Arc::clone(&heard));
        std::thread::spawn(move || {
            let mut buf = [0u8; 4096];
            while !stop.load(Ordering::Relaxed) {
                let _ = master.write(b"t0A36001122AABBCC\r");
                if let Ok(n) = master.read(&mut buf)
                    && n > 0
                {
                    // Answer every command line, as an adapter does.
                    let answers = buf[..n].iter().filter(|&&b| b == b'\r').count();
                    let _ = master.write(&vec![b'\r'; answers]);
                    heard.lock().unwrap().extend_from_slice(&buf[..n]);
                }
                std::thread::sleep(Duration::from_micros(200));
            }
            drop(pty.slave);
        })
    };
    let t0 = Instant::now();
    let out = dfc()
        .args(["cora", "halt", "--can"])
        .arg(format!("slcan:{}", path.display()))
        .current_dir(root())
        .output()
        .unwrap();
    let took = t0.elapsed();
    std::thread::sleep(Duration::from_millis(50));
    stop.store(true, Ordering::Relaxed);
    babbler.join().unwrap();
    let so = String::from_utf8_lossy(&out.stdout);
    let se = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{se}");
    assert!(so.contains("sent the broadcast halt 0x100 [02]"), "{so}");
    assert!(took < Duration::from_secs(5), "took {took:?}");
    let heard = String::from_utf8_lossy(&heard.lock().unwrap()).into_owned();
    let head: String = heard.chars().take(200).collect();
    assert!(
        heard.starts_with("\r\r\rt100102\r"),
        "the halt first: {head:?}"
    );
    assert_eq!(
        heard.matches("t100102\r").count(),
        2,
        "and again at the end: {heard:?}"
    );
}
