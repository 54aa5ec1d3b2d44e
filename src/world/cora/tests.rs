use super::*;
use crate::plan::Signal;

fn robot() -> Robot {
    Robot::open("cora").expect("robots/cora.toml")
}

fn plan(motors: &[&str]) -> Plan {
    let mut b = Plan::builder("p", 0.02);
    for m in motors {
        b.motor(
            m,
            if m.starts_with("grip") { "m" } else { "rad" },
            Signal::Const(0.0),
        );
    }
    b.finish()
}

const GRIP: [&str; 3] = ["grip.x_cmd", "grip.y_cmd", "grip.z_cmd"];

fn world(motors: &[&str], scenario: &str) -> CoraWorld {
    let r = robot();
    let s = Scenario::parse(scenario, "test", &r).expect("scenario");
    let c = Connection {
        can: CanSpec::Sim,
        faults: Vec::new(),
        realtime: false,
    };
    let bus = connect(&r, &c).expect("sim bus");
    CoraWorld::start(r, s, &plan(motors), bus, 0.02, false).expect("start-up")
}

/// Motor values in world order, `grip` on the grip ports, NaN elsewhere.
fn grip_cmd(grip: [f64; 3]) -> Vec<f64> {
    let mut m = vec![f64::NAN; port::N_MOTORS];
    m[port::GRIP_X_CMD..=port::GRIP_Z_CMD].copy_from_slice(&grip);
    m
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[test]
fn start_up_brings_the_grip_point_to_the_start_pose() {
    let w = world(&GRIP, "");
    let start = GripPose::DEFAULT_START;
    let d = dist(w.grip(), start.grip);
    // The approach ends within approach_tolerance (0.01 rad) per joint.
    assert!(d < 0.02, "grip {:?}, {d} m from the start", w.grip());
    let mut out = vec![0.0; port::N_SENSORS];
    let mut w = w;
    w.sense(&mut out);
    assert_eq!(&out[port::THETA0..=port::THETA7], &w.feedback());
    assert_eq!(out[port::TARGET_X], start.grip[0]);
    assert!((out[port::DISTANCE] - d).abs() < 1e-12);
}

#[test]
fn a_grip_command_is_followed_within_the_joint_limits_and_held() {
    let mut w = world(&GRIP, "target = [0.6, -0.3, 0.3]");
    let goal = [0.6, -0.3, 0.3];
    let cmd = grip_cmd(goal);
    let mut worst_speed = 0.0f64;
    let vmax = w.startup().limits[0].2;
    let mut prev = w.targets();
    for _ in 0..150 {
        w.act(&cmd);
        let q = w.targets();
        for i in 0..JOINTS {
            worst_speed = worst_speed.max((q[i] - prev[i]).abs() / 0.02 / vmax);
        }
        prev = q;
        w.advance(0.02).expect("advance");
    }
    let d = dist(w.grip(), goal);
    assert!(d < 1e-3, "3 s after a jump command the grip is {d} m off");
    assert!(worst_speed <= VELOCITY_MARGIN + 1e-9, "{worst_speed}");
    // It holds.
    for _ in 0..50 {
        w.act(&cmd);
        w.advance(0.02).expect("advance");
        assert!(dist(w.grip(), goal) < 1e-3);
    }
}

#[test]
fn nan_and_unreachable_commands_halt_naming_the_port_or_the_pose() {
    let mut w = world(&GRIP, "");
    let mut cmd = grip_cmd(GripPose::DEFAULT_START.grip);
    cmd[port::GRIP_Y_CMD] = f64::NAN;
    w.act(&cmd);
    let e = w.advance(0.02).expect_err("NaN");
    assert!(
        e.message().contains("NaN command on grip.y_cmd") && e.message().contains("halted"),
        "{e}"
    );
    assert!(w.advance(0.02).is_err(), "stays stopped");
    let mut w = world(&GRIP, "");
    w.act(&grip_cmd([2.5, 0.0, 0.4]));
    let e = w.advance(0.02).expect_err("out of reach");
    assert!(
        e.message()
            .contains("no joint solution for the command grip (2.500, 0.000, 0.400) m")
            && e.message().contains("out of reach"),
        "{e}"
    );
}

#[test]
fn joints_can_be_driven_instead() {
    let mut w = world(&["cora.theta0_cmd", "cora.theta4_cmd"], "");
    let start = w.targets();
    let mut m = vec![f64::NAN; port::N_MOTORS];
    m[port::Q0_CMD] = 0.3;
    m[port::Q4_CMD] = start[4] + 0.2;
    for _ in 0..100 {
        w.act(&m);
        w.advance(0.02).expect("advance");
    }
    let q = w.feedback();
    assert!((q[0] - 0.3).abs() < 2e-3, "{q:?}");
    assert!((q[4] - start[4] - 0.2).abs() < 2e-3, "{q:?}");
    assert!(
        (q[2] - start[2]).abs() < 2e-3,
        "undriven joints hold: {q:?}"
    );
    m[port::Q0_CMD] = 4.0;
    w.act(&m);
    let e = w.advance(0.02).expect_err("range");
    assert!(
        e.message()
            .contains("cora.theta0_cmd = 4.0000 rad is outside joint 0's range"),
        "{e}"
    );
}

#[test]
fn the_ports_an_architecture_drives_must_make_sense() {
    let r = robot();
    let open = |motors: &[&str]| {
        let bus = connect(
            &r,
            &Connection {
                can: CanSpec::Sim,
                faults: Vec::new(),
                realtime: false,
            },
        )
        .unwrap();
        CoraWorld::start(
            r.clone(),
            Scenario::default(),
            &plan(motors),
            bus,
            0.02,
            false,
        )
        .err()
        .map(|e| e.to_string())
    };
    let e = open(&["grip.x_cmd", "hand.phi_cmd"]).expect("incomplete grip");
    assert!(
        e.contains("drives grip.x_cmd, hand.phi_cmd but not grip.y_cmd, grip.z_cmd"),
        "{e}"
    );
    let e = open(&["grip.x_cmd", "grip.y_cmd", "grip.z_cmd", "cora.theta1_cmd"]).expect("both");
    assert!(e.contains("not both"), "{e}");
    assert!(
        open(&[]).is_none(),
        "an architecture that drives nothing holds the arm"
    );
}

#[test]
fn scenarios_are_checked_against_the_reach() {
    let r = robot();
    let e = Scenario::parse("target = [1.9, 0.0, 0.4]", "s.toml", &r).expect_err("far");
    assert!(
        e.message()
            .contains("target (1.900, 0.000, 0.400) m is out of the arm's reach")
            && e.message().contains("s.toml"),
        "{e}"
    );
    let e = Scenario::parse("targte = [0.5, 0.0, 0.4]", "s.toml", &r).expect_err("typo");
    assert!(e.message().contains("unknown field `targte`"), "{e}");
    let e = Scenario::parse("duration = -1", "s.toml", &r).expect_err("duration");
    assert!(e.message().contains("positive number of seconds"), "{e}");
    let e = Scenario::parse("target = [nan, 0.0, 0.4]", "s.toml", &r).expect_err("nan");
    assert!(e.message().contains("must be finite"), "{e}");
    let e = Scenario::parse("[start]\nhand_deg = [0.0, 90.0, 0.0]", "s.toml", &r)
        .expect_err("singular");
    assert!(e.message().contains("straight up or down"), "{e}");
    let s = Scenario::parse(
        "duration = 3\ntarget = [0.6, 0.2, 0.35]\n[start]\ngrip = [0.65, 0.0, 0.4]",
        "s.toml",
        &r,
    )
    .expect("scenario");
    assert_eq!(s.duration, Some(3.0));
    assert_eq!(s.start.grip, [0.65, 0.0, 0.4]);
}
