//! The robot-only world `--world cora` (issue 25.4): an architecture moves the
//! arm through the IK, the CAN link and the simulated modules.

use std::sync::{Arc, Mutex};

use dfc::robot::clock::VirtualClock;
use dfc::robot::description::Robot;
use dfc::robot::kinematics::JOINTS;
use dfc::robot::sim::{SimModules, SimTransport};
use dfc::robot::world::Bus;
use dfc::runtime::Simulation;
use dfc::runtime::bind::bind;
use dfc::runtime::driver::{Observer, run_lockstep};
use dfc::world::World;
use dfc::world::cora::{CoraWorld, Scenario};

use crate::common::{compile, dfc, repo, scratch_file};

/// How close counts as reached, m (stated: 2 mm).
const TOLERANCE: f64 = 0.002;

/// Grip point from FK of the simulated modules' own joint positions (not the
/// acknowledges the architecture sees), every step.
struct Watch {
    modules: Arc<Mutex<SimModules>>,
    robot: Robot,
    target: [f64; 3],
    /// (t, distance) per step.
    seen: Vec<(f64, f64)>,
}

impl Observer for Watch {
    fn on_step(&mut self, _sim: &Simulation, world: &dyn World) {
        let m = self.modules.lock().unwrap();
        let mut q = [0.0; JOINTS];
        for (i, j) in self.robot.joints.iter().enumerate() {
            q[i] = m
                .modules()
                .iter()
                .find(|s| s.id() == j.module)
                .expect("module")
                .position();
        }
        let g = self.robot.kinematics.fk(&q).grip;
        let d = ((g.x - self.target[0]).powi(2)
            + (g.y - self.target[1]).powi(2)
            + (g.z - self.target[2]).powi(2))
        .sqrt();
        self.seen.push((world.time(), d));
    }
}

#[test]
fn the_reach_architecture_moves_the_arm_to_the_target_and_holds() {
    let plan = compile("tests/arch/reach_arm.toml");
    let robot = Robot::open("cora").unwrap();
    let scenario_path = repo("tests/arch/reach_arm/front.toml");
    let scenario = Scenario::open(scenario_path.to_str().unwrap(), &robot).expect("scenario");
    let target = scenario.target;
    let clock = VirtualClock::new();
    let t = SimTransport::new(
        SimModules::for_robot(&robot),
        Arc::new(clock.clone()),
        robot.bitrate,
    );
    let modules = t.modules();
    let bus = Bus {
        transport: Box::new(t),
        clock: Arc::new(clock.clone()),
        virtual_clock: Some(clock),
        log: None,
    };
    let mut world =
        CoraWorld::start(robot.clone(), scenario, &plan, bus, plan.dt, false).expect("start-up");
    let binding = bind(&plan, &world).expect("binding");
    let mut sim = Simulation::new(&plan, 1).expect("simulation");
    let mut watch = Watch {
        modules,
        robot,
        target,
        seen: Vec::new(),
    };
    // 6 s: the scenario's 4 and two more of holding.
    let steps = (6.0 / plan.dt).round() as u64;
    run_lockstep(&mut sim, &mut world, &binding, steps, &mut watch).expect("run");
    let start = watch.seen[0].1;
    let reached = watch
        .seen
        .iter()
        .find(|(_, d)| *d < TOLERANCE)
        .map(|(t, _)| *t)
        .expect("the grip point never came within 2 mm of the target");
    let after = watch
        .seen
        .iter()
        .filter(|(t, _)| *t >= reached)
        .map(|(_, d)| *d)
        .fold(0.0, f64::max);
    let last = watch.seen.last().unwrap().1;
    println!(
        "reach: {start:.3} m from the target at the start, within {TOLERANCE} m at {reached:.2} s, at most {after:.2e} m after, {last:.2e} m at 6 s"
    );
    assert!(start > 0.3, "the target is {start} m away at first");
    assert!(reached < 3.0, "reached only at {reached} s");
    assert!(after < TOLERANCE, "left the target again: {after} m");
    assert!(last < 2e-4, "holds at {last} m");
    // The architecture's own CoS saw it too.
    let reached_node = plan.nodes.iter().position(|n| n.name == "reached").unwrap();
    assert!(
        sim.node_outputs()[reached_node] > 0.5,
        "the CoS node is off"
    );
}

#[test]
fn dfc_runs_the_reach_on_the_cora_world_and_checks_its_ports() {
    let (code, _, err) = dfc(&[
        "run",
        "tests/arch/reach_arm.toml",
        "--world",
        "cora",
        "--scenario",
        "front",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("cora.ready"), "{err}");
    // The same with the robot and bus named.
    let (code, _, err) = dfc(&[
        "run",
        "tests/arch/reach_arm.toml",
        "--world",
        "cora",
        "--robot",
        "robots/cora.toml",
        "--can",
        "sim",
        "--duration",
        "1",
    ]);
    assert_eq!(code, 0, "{err}");
    // A module fault mid-reach (the bus clock runs from start-up: homing and
    // the approach take 3.6 s of it): exit 1, the module and the cause named.
    let (code, _, err) = dfc(&[
        "run",
        "tests/arch/reach_arm.toml",
        "--world",
        "cora",
        "--scenario",
        "front",
        "--faults",
        "15:power-fault@5",
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("module 15 (joint 4, elbow)") && err.contains("POWERFAULT"),
        "{err}"
    );
    // The null world has no arm: a clear pointer to --world cora.
    let (code, _, err) = dfc(&[
        "run",
        "tests/arch/reach_arm.toml",
        "--world",
        "null",
        "--robot",
        "cora",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("the arm alone is --world cora"), "{err}");
    // --can without a robot is refused, not ignored.
    let (code, _, err) = dfc(&[
        "run",
        "tests/arch/reach_arm.toml",
        "--world",
        "null",
        "--can",
        "sim",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--can and --faults choose the robot's bus"),
        "{err}"
    );
    // An unreachable target in a scenario is named before anything moves.
    let far = scratch_file("cora-world", "far.toml", "target = [1.9, 0.0, 0.4]\n");
    let (code, _, err) = dfc(&[
        "run",
        "tests/arch/reach_arm.toml",
        "--world",
        "cora",
        "--scenario",
        far.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("out of the arm's reach"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    // dfc check knows the arm's ports: alone, and beside the plane's.
    for args in [
        &["check", "tests/arch/reach_arm.toml", "--robot", "cora"][..],
        &["check", "tests/arch/reach_arm.toml", "--world", "cora"][..],
    ] {
        let (code, _, err) = dfc(args);
        assert_eq!(code, 0, "{args:?}: {err}");
    }
    let (code, _, err) = dfc(&["check", "tests/arch/reach_arm.toml", "--world", "plane"]);
    assert_eq!(code, 1, "{err}");
    let joints = scratch_file(
        "cora-world",
        "joints.toml",
        "[architecture]\nname = \"joints\"\ndt = 0.02\n\n[sensor.\"cora.theta4\"]\nunit = \"rad\"\n\n[sensor.\"ball.x_hp\"]\nunit = \"m\"\n\n[node.a]\ninputs = [{ boost = \"cora.theta4\", weight = 1.0 }]\n\n[motor.\"racket.x_eef\"]\nunit = \"m\"\nfrom = \"ball.x_hp\"\n",
    );
    let j = joints.to_str().unwrap();
    let (code, _, err) = dfc(&["check", j, "--world", "plane", "--robot", "cora"]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = dfc(&["check", j, "--world", "plane"]);
    assert_eq!(
        code, 1,
        "without --robot the plane has no cora.theta4: {err}"
    );
    assert!(err.contains("cora.theta4"), "{err}");
    // An unknown port of the arm world is named, with its ports.
    let (code, _, err) = dfc(&["check", j, "--robot", "cora"]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("racket.x_eef") && err.contains("grip.x_cmd"),
        "{err}"
    );
}

/// The frame docs/cora.md shows for one joint of one control period.
#[test]
fn the_step_frame_docs_cora_md_shows_is_what_the_link_encodes() {
    use dfc::robot::powercube::{Command, Message, ModuleId, Motion, encode};
    let f = encode(&Message::Command(
        ModuleId::new(15).unwrap(),
        Command::Move {
            motion: Motion::FStep { pos: 0.5, ms: 30 },
            ack: true,
        },
    ));
    assert_eq!(f.raw_id(), 0x0EF);
    assert_eq!(f.bytes(), &[0x0B, 0x10, 0x00, 0x00, 0x00, 0x3F, 0x1E, 0x00]);
    let doc = std::fs::read_to_string(repo("docs/cora.md")).unwrap();
    assert!(doc.contains("0x0EF [0B 10 00 00 00 3F 1E 00]"));
}
