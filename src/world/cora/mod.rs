//! `--world cora`: the CoRA arm alone, for any architecture that moves it (a
//! reach, a reach-and-grasp).
//!
//! The motor ports are the arm's task space — the grip point (`grip.x_cmd`,
//! `grip.y_cmd`, `grip.z_cmd`, m, robot frame Σ_b of `robots/cora.toml`: origin
//! on the floor under the trunk axis, z up, x along the stretched arm) and the
//! hand's orientation (`hand.phi_cmd`, `hand.theta_cmd`, `hand.roll_cmd`, rad,
//! [`hand_frame`]) — or its joints (`cora.theta0_cmd` … `cora.theta7_cmd`, rad);
//! an architecture drives one of the two. The sensors are the joint angles
//! (`cora.theta0` … `cora.theta7`, as the modules' last acknowledges reported
//! them), the grip point and hand angles from the forward kinematics of those
//! (`grip.x`, …, `hand.roll`), and the scenario's target (`target.x`, `target.y`,
//! `target.z`, and `target.distance` from the grip point to it).
//!
//! Per control period (`act`): the command is checked (a NaN on a port the
//! architecture drives halts the arm, naming the port; so does a grip pose the
//! inverse kinematics cannot reach, naming the pose and the reason), then followed
//! no faster than the joints' velocity limits allow — the move toward the command
//! is shortened until no joint needs more than 98 % of its limit (the link would
//! halt on more), as the plane's robot world does — and the joint targets go to the
//! link (`advance`): FSTEP_ACK per joint, their acknowledges, the broadcast
//! StartMotion (`src/robot/link.rs`). With `--can sim` the modules are simulated
//! (`src/robot/sim.rs`: the ramp profile under MaxVel and MaxAcc, the servo's
//! 4 ms lag) in lock-step on a virtual clock; with a real bus the run is
//! `--realtime`. Undriven orientation ports hold the scenario's start orientation;
//! undriven joints hold their start angle.
//!
//! Start-up is the link's (scan, reset, home, limits), then the approach to the
//! scenario's start pose. The link watches SIGINT/SIGTERM only when the run is on
//! the wall clock (`--realtime`, hardware): in lock-step the start-up takes no wall
//! time and `dfc run`'s own interrupt stops the run between steps, after which
//! [`World::stop`] halts the arm.
//!
//! Scenario files (TOML, every key optional; docs/cora.md):
//!
//! ```toml
//! duration = 4.0                  # s: the run ends here unless --duration says
//! target = [0.75, -0.25, 0.30]    # m, Σ_b: the target.* sensors (default: the start grip point)
//! [start]                         # where the approach brings the arm before the run
//! grip = [0.70, 0.0, 0.45]        # m, Σ_b
//! hand_deg = [0.0, 30.0, 0.0]     # φ, ϑ (positive down), roll, degrees
//! ```

use nalgebra::Vector3;
use serde::Deserialize;

use super::event::RobotEvent;
use super::{PortDecl, World, WorldError, WorldEvent};
use crate::plan::Plan;
use crate::robot::can::{BusLog, CanSpec};
use crate::robot::clock::{Pace, VirtualClock};
use crate::robot::description::Robot;
use crate::robot::kinematics::{IkError, JOINTS, Joints, hand_angles, hand_frame, wrap};
use crate::robot::link::{Link, LinkError, Startup};
use crate::robot::powercube::ModuleId;
use crate::robot::world::{Bus, Connection, connect};

/// The robot-only world's ports, each written once (`port_table!`).
pub mod port {
    port_table! {
        /// The sensor ports' declarations, in index order.
        sensors, N_SENSORS, SENSOR_NAMES {
            /// Joint 0 (trunk), rad.
            THETA0 = "cora.theta0", "rad", "joint 0 as its last acknowledge reported";
            /// Joint 1, rad.
            THETA1 = "cora.theta1", "rad", "joint 1 as its last acknowledge reported";
            /// Joint 2, rad.
            THETA2 = "cora.theta2", "rad", "joint 2 as its last acknowledge reported";
            /// Joint 3, rad.
            THETA3 = "cora.theta3", "rad", "joint 3 as its last acknowledge reported";
            /// Joint 4, rad.
            THETA4 = "cora.theta4", "rad", "joint 4 as its last acknowledge reported";
            /// Joint 5, rad.
            THETA5 = "cora.theta5", "rad", "joint 5 as its last acknowledge reported";
            /// Joint 6, rad.
            THETA6 = "cora.theta6", "rad", "joint 6 as its last acknowledge reported";
            /// Joint 7, rad.
            THETA7 = "cora.theta7", "rad", "joint 7 as its last acknowledge reported";
            /// Grip point x, m.
            GRIP_X = "grip.x", "m",
                "grip point x, forward kinematics of the joints (robot frame: origin on the floor under the trunk axis, z up, x along the stretched arm)";
            /// Grip point y, m.
            GRIP_Y = "grip.y", "m", "grip point y, forward kinematics of the joints (robot frame)";
            /// Grip point z, m.
            GRIP_Z = "grip.z", "m", "grip point z (height above the floor), forward kinematics of the joints";
            /// Hand azimuth, rad.
            HAND_PHI = "hand.phi", "rad", "azimuth of the hand direction about z from x, forward kinematics";
            /// Hand elevation, rad.
            HAND_THETA = "hand.theta", "rad", "elevation of the hand direction, positive downward, forward kinematics";
            /// Hand roll, rad.
            HAND_ROLL = "hand.roll", "rad", "roll of the gripper about the hand direction (0: gripper axis horizontal), forward kinematics";
            /// Target x, m.
            TARGET_X = "target.x", "m", "the scenario's target grip point x (robot frame)";
            /// Target y, m.
            TARGET_Y = "target.y", "m", "the scenario's target grip point y (robot frame)";
            /// Target z, m.
            TARGET_Z = "target.z", "m", "the scenario's target grip point z (robot frame)";
            /// Distance grip point – target, m.
            DISTANCE = "target.distance", "m", "distance from the grip point (forward kinematics) to the target";
        }
    }
    port_table! {
        /// The motor ports' declarations, in index order.
        motors, N_MOTORS, MOTOR_NAMES {
            /// Grip point x command, m.
            GRIP_X_CMD = "grip.x_cmd", "m", "grip point x command (robot frame), through the inverse kinematics";
            /// Grip point y command, m.
            GRIP_Y_CMD = "grip.y_cmd", "m", "grip point y command (robot frame)";
            /// Grip point z command, m.
            GRIP_Z_CMD = "grip.z_cmd", "m", "grip point z command (robot frame)";
            /// Hand azimuth command, rad.
            HAND_PHI_CMD = "hand.phi_cmd", "rad", "hand azimuth command (undriven: the start pose's)";
            /// Hand elevation command, rad.
            HAND_THETA_CMD = "hand.theta_cmd", "rad", "hand elevation command, positive downward (undriven: the start pose's)";
            /// Hand roll command, rad.
            HAND_ROLL_CMD = "hand.roll_cmd", "rad", "gripper roll command about the hand direction (undriven: the start pose's)";
            /// Joint 0 command, rad.
            Q0_CMD = "cora.theta0_cmd", "rad", "joint 0 target (joint-space driving; not with grip.*)";
            /// Joint 1 command, rad.
            Q1_CMD = "cora.theta1_cmd", "rad", "joint 1 target";
            /// Joint 2 command, rad.
            Q2_CMD = "cora.theta2_cmd", "rad", "joint 2 target";
            /// Joint 3 command, rad.
            Q3_CMD = "cora.theta3_cmd", "rad", "joint 3 target";
            /// Joint 4 command, rad.
            Q4_CMD = "cora.theta4_cmd", "rad", "joint 4 target";
            /// Joint 5 command, rad.
            Q5_CMD = "cora.theta5_cmd", "rad", "joint 5 target";
            /// Joint 6 command, rad.
            Q6_CMD = "cora.theta6_cmd", "rad", "joint 6 target";
            /// Joint 7 command, rad.
            Q7_CMD = "cora.theta7_cmd", "rad", "joint 7 target";
        }
    }
    /// Ground truth recorded beside the ports.
    pub mod truth {
        port_table! {
            /// The truth values' declarations, in index order.
            decls, N, NAMES {
                /// Joint 0 target, rad.
                TARGET0 = "cora.target0", "rad", "joint 0 target sent to the module";
                /// Joint 1 target, rad.
                TARGET1 = "cora.target1", "rad", "joint 1 target sent to the module";
                /// Joint 2 target, rad.
                TARGET2 = "cora.target2", "rad", "joint 2 target sent to the module";
                /// Joint 3 target, rad.
                TARGET3 = "cora.target3", "rad", "joint 3 target sent to the module";
                /// Joint 4 target, rad.
                TARGET4 = "cora.target4", "rad", "joint 4 target sent to the module";
                /// Joint 5 target, rad.
                TARGET5 = "cora.target5", "rad", "joint 5 target sent to the module";
                /// Joint 6 target, rad.
                TARGET6 = "cora.target6", "rad", "joint 6 target sent to the module";
                /// Joint 7 target, rad.
                TARGET7 = "cora.target7", "rad", "joint 7 target sent to the module";
            }
        }
    }
}

/// The ports of the robot-only world for `robot`: `(sensors, motors)`, the joint
/// ports' docs naming the robot's joints and modules. What `dfc check --world cora`
/// (or `--robot R` alone) checks against, without opening a bus.
pub fn ports(robot: &Robot) -> (Vec<PortDecl>, Vec<PortDecl>) {
    let mut s = port::sensors();
    let mut m = port::motors();
    for (i, j) in robot.joints.iter().enumerate().take(JOINTS) {
        s[port::THETA0 + i].doc = format!(
            "joint {i} ({}, module {}) as its last acknowledge reported",
            j.name, j.module
        );
        m[port::Q0_CMD + i].doc = format!(
            "joint {i} ({}, module {}) target (joint-space driving; not with grip.*_cmd)",
            j.name, j.module
        );
    }
    (s, m)
}

/// A grip pose: grip point (m, Σ_b) and hand angles (rad, [`hand_frame`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GripPose {
    /// Grip point, m.
    pub grip: [f64; 3],
    /// Azimuth φ, rad.
    pub phi: f64,
    /// Elevation ϑ (positive down), rad.
    pub theta: f64,
    /// Roll about the hand direction, rad.
    pub roll: f64,
}

impl GripPose {
    /// The default start pose (choice): the grip point 0.7 m ahead of the trunk
    /// axis at 0.45 m (a little above the shoulder's 0.4205 m), the hand straight
    /// ahead tilted 30° down — well inside the 0.635 m shoulder–wrist reach
    /// (upper arm 0.325 m + forearm 0.31 m, cedar's description), away from the
    /// stretched home posture, where the arm is singular.
    pub const DEFAULT_START: Self = Self {
        grip: [0.70, 0.0, 0.45],
        phi: 0.0,
        theta: std::f64::consts::FRAC_PI_6,
        roll: 0.0,
    };

    fn describe(&self) -> String {
        format!(
            "grip ({:.3}, {:.3}, {:.3}) m, hand φ {:.1}°, ϑ {:.1}°, roll {:.1}°",
            self.grip[0],
            self.grip[1],
            self.grip[2],
            self.phi.to_degrees(),
            self.theta.to_degrees(),
            self.roll.to_degrees()
        )
    }
}

/// A scenario of the robot-only world (the format in the module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// How long it plays, s.
    pub duration: Option<f64>,
    /// Where the approach brings the arm.
    pub start: GripPose,
    /// The target grip point, m (Σ_b).
    pub target: [f64; 3],
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            duration: None,
            start: GripPose::DEFAULT_START,
            target: GripPose::DEFAULT_START.grip,
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioFile {
    duration: Option<f64>,
    target: Option<[f64; 3]>,
    start: Option<StartFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StartFile {
    grip: Option<[f64; 3]>,
    hand_deg: Option<[f64; 3]>,
}

impl Scenario {
    /// Parse a scenario text; `origin` names it in messages. Every value is
    /// checked against `robot`'s reach: the start pose and the target (with the
    /// start's hand orientation) must have a joint solution.
    pub fn parse(text: &str, origin: &str, robot: &Robot) -> Result<Self, WorldError> {
        let fail = |m: String| {
            WorldError::config(format!(
                "scenario {origin} (the cora world's scenario format: `duration`, `target = [x, y, z]` in m, `[start] grip = [x, y, z]`, `hand_deg = [φ, ϑ, roll]`, see docs/cora.md): {m}"
            ))
        };
        let f: ScenarioFile =
            toml::from_str(text).map_err(|e| fail(e.to_string().trim_end().to_owned()))?;
        let mut s = Self::default();
        if let Some(d) = f.duration {
            if !(d.is_finite() && d > 0.0) {
                return Err(fail(format!(
                    "`duration` must be a positive number of seconds, not {d}"
                )));
            }
            s.duration = Some(d);
        }
        if let Some(st) = f.start {
            if let Some(g) = st.grip {
                s.start.grip = g;
            }
            if let Some([a, b, c]) = st.hand_deg {
                s.start.phi = a.to_radians();
                s.start.theta = b.to_radians();
                s.start.roll = c.to_radians();
            }
        }
        s.target = f.target.unwrap_or(s.start.grip);
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !finite(&s.start.grip) || !finite(&[s.start.phi, s.start.theta, s.start.roll]) {
            return Err(fail("the start pose must be finite".into()));
        }
        if !finite(&s.target) {
            return Err(fail(format!("`target` must be finite, not {:?}", s.target)));
        }
        let start_q = solve(robot, &s.start, None)
            .map_err(|e| fail(format!("start pose {}: {e}", s.start.describe())))?;
        let at_target = GripPose {
            grip: s.target,
            ..s.start
        };
        solve(robot, &at_target, Some(&start_q)).map_err(|e| {
            fail(format!(
                "target ({:.3}, {:.3}, {:.3}) m is out of the arm's reach with the start's hand orientation: {e}",
                s.target[0], s.target[1], s.target[2]
            ))
        })?;
        Ok(s)
    }

    /// Read a scenario file (a path).
    pub fn open(path: &str, robot: &Robot) -> Result<Self, WorldError> {
        let text = crate::files::read_text(
            std::path::Path::new(path),
            crate::files::MAX_TEXT_BYTES,
            "scenario files",
        )
        .map_err(|e| WorldError::config(format!("scenario: {e}")).with_source(e))?;
        Self::parse(&text, path, robot)
    }
}

/// The joint solution of a grip pose.
fn solve(robot: &Robot, p: &GripPose, prev: Option<&Joints>) -> Result<Joints, IkError> {
    let tool = hand_frame(p.phi, p.theta, p.roll)?;
    robot.kinematics.ik_grip(Vector3::from(p.grip), tool, prev)
}

/// What the architecture drives.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Mode {
    /// Nothing: the arm holds its start pose.
    Hold,
    /// The grip point, and the orientation ports marked.
    Task { orientation: [bool; 3] },
    /// The joints marked.
    Joints { driven: [bool; JOINTS] },
}

impl Mode {
    /// From the motor ports `plan` drives.
    fn of(plan: &Plan) -> Result<Self, WorldError> {
        let driven: Vec<bool> = port::MOTOR_NAMES
            .iter()
            .map(|n| plan.motors.iter().any(|m| m.name == *n))
            .collect();
        let names = |r: std::ops::Range<usize>, on: bool| {
            r.filter(|&i| driven[i] == on)
                .map(|i| port::MOTOR_NAMES[i])
                .collect::<Vec<_>>()
                .join(", ")
        };
        let grip = port::GRIP_X_CMD..port::GRIP_Z_CMD + 1;
        let hand = port::HAND_PHI_CMD..port::HAND_ROLL_CMD + 1;
        let joints = port::Q0_CMD..port::Q7_CMD + 1;
        let any = |r: std::ops::Range<usize>| r.clone().any(|i| driven[i]);
        let all = |r: std::ops::Range<usize>| r.clone().all(|i| driven[i]);
        let task = any(grip.clone()) || any(hand.clone());
        if task && any(joints.clone()) {
            return Err(WorldError::usage(format!(
                "the cora world is driven in task space (grip.*_cmd, hand.*_cmd) or in joint space (cora.theta*_cmd), not both: the architecture drives {} and {}",
                names(0..hand.end, true),
                names(joints, true)
            )));
        }
        if task && !all(grip.clone()) {
            return Err(WorldError::usage(format!(
                "the grip point's commands go together: the architecture drives {} but not {}",
                names(0..hand.end, true),
                names(grip, false)
            )));
        }
        if task {
            let mut orientation = [false; 3];
            for (o, i) in orientation.iter_mut().zip(hand) {
                *o = driven[i];
            }
            return Ok(Self::Task { orientation });
        }
        if any(joints.clone()) {
            let mut d = [false; JOINTS];
            for (o, i) in d.iter_mut().zip(joints) {
                *o = driven[i];
            }
            return Ok(Self::Joints { driven: d });
        }
        Ok(Self::Hold)
    }
}

/// The CoRA arm alone, driven through its link.
pub struct CoraWorld {
    link: Link,
    robot: Robot,
    virtual_clock: Option<VirtualClock>,
    realtime: bool,
    dt: f64,
    t: f64,
    tick: f64,
    mode: Mode,
    scenario: Scenario,
    /// The task-space pose followed so far (task mode).
    cmd: GripPose,
    target: Joints,
    fb: Joints,
    /// Forward kinematics of `fb`.
    seen: GripPose,
    pending: Option<(Option<ModuleId>, String)>,
    failed: Option<String>,
    pace: Pace,
    sensors: Vec<PortDecl>,
    motors: Vec<PortDecl>,
    events: Vec<WorldEvent>,
    startup: Startup,
    log: Option<BusLog>,
}

/// Fraction of a joint's velocity limit a period's move may use (the link halts
/// beyond the limit; the margin keeps rounding off it). As the plane's robot world.
const VELOCITY_MARGIN: f64 = 0.98;

impl CoraWorld {
    /// Start the arm on `bus` (scan, reset, home, limits), bring it to the
    /// scenario's start pose, and take the ports `plan` drives. `dt` is the
    /// control period, s; `realtime` puts the run on the wall clock, and only then
    /// does the link watch SIGINT/SIGTERM (see the module doc).
    pub fn start(
        robot: Robot,
        scenario: Scenario,
        plan: &Plan,
        bus: Bus,
        dt: f64,
        realtime: bool,
    ) -> Result<Self, WorldError> {
        let mode = Mode::of(plan)?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(WorldError::usage(format!(
                "the cora world needs a positive control period, not dt = {dt} s"
            )));
        }
        let Bus {
            transport,
            clock,
            virtual_clock,
            log,
        } = bus;
        let mut link = Link::new(transport, clock.clone(), robot.clone(), dt);
        if realtime && let Err(e) = link.watch_signals() {
            return Err(WorldError::link(e));
        }
        let fail = |e: LinkError| WorldError::link(format!("cora start-up: {e}")).with_source(e);
        let startup = link.startup().map_err(fail)?;
        let target = solve(&robot, &scenario.start, Some(&startup.positions)).map_err(|e| {
            link.halt_all();
            WorldError::link(format!(
                "cora start-up: the start pose {}: {e}; halted every module (0x100 [02])",
                scenario.start.describe()
            ))
        })?;
        link.approach(&target).map_err(fail)?;
        let fb = link.feedback();
        let (sensors, motors) = ports(&robot);
        let events = vec![WorldEvent::new(
            0.0,
            RobotEvent::Ready {
                modules: robot.joints.len(),
                seconds: startup.seconds,
            },
        )];
        let tick = clock.now();
        let mut w = Self {
            link,
            robot,
            virtual_clock,
            realtime,
            dt,
            t: 0.0,
            tick,
            mode,
            cmd: scenario.start,
            scenario,
            target,
            fb,
            seen: GripPose::DEFAULT_START,
            pending: None,
            failed: None,
            pace: Pace::default(),
            sensors,
            motors,
            events,
            startup,
            log,
        };
        w.seen = w.fk(&fb);
        Ok(w)
    }

    /// The grip pose forward kinematics gives for joints `q`.
    fn fk(&self, q: &Joints) -> GripPose {
        let p = self.robot.kinematics.fk(q);
        let (phi, theta, roll) = hand_angles(&p.rotation);
        GripPose {
            grip: [p.grip.x, p.grip.y, p.grip.z],
            phi,
            theta,
            roll,
        }
    }

    /// The link (counters, feedback).
    pub fn link(&self) -> &Link {
        &self.link
    }

    /// What start-up found.
    pub fn startup(&self) -> &Startup {
        &self.startup
    }

    /// The frames on a simulated bus.
    pub fn bus_log(&self) -> Option<BusLog> {
        self.log.clone()
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The current joint targets, rad.
    pub fn targets(&self) -> Joints {
        self.target
    }

    /// The joint feedback, rad.
    pub fn feedback(&self) -> Joints {
        self.fb
    }

    /// The grip point from forward kinematics of the feedback, m (Σ_b).
    pub fn grip(&self) -> [f64; 3] {
        self.seen.grip
    }

    fn halt_with(&mut self, e: LinkError) -> WorldError {
        let msg = format!("cora: {e}");
        self.events.push(WorldEvent::new(
            self.t,
            RobotEvent::Halted {
                message: msg.clone(),
            },
        ));
        self.failed = Some(msg.clone());
        WorldError::link(msg).with_source(e)
    }

    /// Task space: follow `want` from `self.cmd` no faster than the joints allow.
    fn follow_task(&mut self, want: GripPose) {
        // An unreachable command halts at once, as given (not once the arm has
        // crept up to it).
        if let Err(e) = solve(&self.robot, &want, Some(&self.target)) {
            self.pending = Some((
                limit_module(&e),
                format!("no joint solution for the command {}: {e}", want.describe()),
            ));
            return;
        }
        let from = self.cmd;
        let mut s = 1.0;
        for _ in 0..8 {
            let lerp = |a: f64, b: f64| a + s * (b - a);
            let turn = |a: f64, b: f64| a + s * wrap(b - a);
            let cand = GripPose {
                grip: [
                    lerp(from.grip[0], want.grip[0]),
                    lerp(from.grip[1], want.grip[1]),
                    lerp(from.grip[2], want.grip[2]),
                ],
                phi: turn(from.phi, want.phi),
                theta: lerp(from.theta, want.theta),
                roll: turn(from.roll, want.roll),
            };
            let q = match solve(&self.robot, &cand, Some(&self.target)) {
                Ok(q) => q,
                Err(e) => {
                    self.pending = Some((
                        limit_module(&e),
                        format!(
                            "no joint solution on the way to the command, at {}: {e}",
                            cand.describe()
                        ),
                    ));
                    return;
                }
            };
            let ratio = self.speed_ratio(&q);
            if ratio <= VELOCITY_MARGIN {
                self.cmd = cand;
                self.target = q;
                return;
            }
            s *= 0.95 * VELOCITY_MARGIN / ratio;
        }
        // No move fits this period: hold.
    }

    /// The largest joint speed `q` needs from the current targets, as a fraction of
    /// the joint's velocity limit.
    fn speed_ratio(&self, q: &Joints) -> f64 {
        (0..JOINTS)
            .map(|i| (q[i] - self.target[i]).abs() / (self.startup.limits[i].2 * self.dt))
            .fold(0.0, f64::max)
    }
}

/// The module a position-limit error names.
fn limit_module(e: &IkError) -> Option<ModuleId> {
    match e {
        IkError::Limit { module, .. } => ModuleId::new(*module),
        _ => None,
    }
}

impl World for CoraWorld {
    fn name(&self) -> &str {
        "cora"
    }

    fn sensors(&self) -> &[PortDecl] {
        &self.sensors
    }

    fn motors(&self) -> &[PortDecl] {
        &self.motors
    }

    fn sense(&mut self, out: &mut [f64]) {
        let p = &self.seen;
        let g = self.scenario.target;
        let d =
            ((p.grip[0] - g[0]).powi(2) + (p.grip[1] - g[1]).powi(2) + (p.grip[2] - g[2]).powi(2))
                .sqrt();
        let mut v = [0.0; port::N_SENSORS];
        v[port::THETA0..=port::THETA7].copy_from_slice(&self.fb);
        v[port::GRIP_X] = p.grip[0];
        v[port::GRIP_Y] = p.grip[1];
        v[port::GRIP_Z] = p.grip[2];
        v[port::HAND_PHI] = p.phi;
        v[port::HAND_THETA] = p.theta;
        v[port::HAND_ROLL] = p.roll;
        v[port::TARGET_X] = g[0];
        v[port::TARGET_Y] = g[1];
        v[port::TARGET_Z] = g[2];
        v[port::DISTANCE] = d;
        for (o, x) in out.iter_mut().zip(v) {
            *o = x;
        }
    }

    fn act(&mut self, motors: &[f64]) {
        if self.pending.is_some() || self.failed.is_some() {
            return;
        }
        let at = |i: usize| motors.get(i).copied().unwrap_or(f64::NAN);
        let driven: Vec<usize> = match self.mode {
            Mode::Hold => Vec::new(),
            Mode::Task { orientation } => (port::GRIP_X_CMD..=port::GRIP_Z_CMD)
                .chain(
                    (0..3)
                        .filter(|&k| orientation[k])
                        .map(|k| port::HAND_PHI_CMD + k),
                )
                .collect(),
            Mode::Joints { driven } => (0..JOINTS)
                .filter(|&k| driven[k])
                .map(|k| port::Q0_CMD + k)
                .collect(),
        };
        if let Some(&i) = driven.iter().find(|&&i| !at(i).is_finite()) {
            self.pending = Some((
                None,
                format!(
                    "NaN command on {} ({}) at t = {:.3} s",
                    port::MOTOR_NAMES[i],
                    at(i),
                    self.t
                ),
            ));
            return;
        }
        match self.mode {
            Mode::Hold => {}
            Mode::Task { orientation } => {
                let pick = |k: usize, held: f64| {
                    if orientation[k] {
                        at(port::HAND_PHI_CMD + k)
                    } else {
                        held
                    }
                };
                let start = self.scenario.start;
                let want = GripPose {
                    grip: [
                        at(port::GRIP_X_CMD),
                        at(port::GRIP_Y_CMD),
                        at(port::GRIP_Z_CMD),
                    ],
                    phi: pick(0, start.phi),
                    theta: pick(1, start.theta),
                    roll: pick(2, start.roll),
                };
                self.follow_task(want);
            }
            Mode::Joints { driven } => {
                let mut q = self.target;
                for i in 0..JOINTS {
                    if !driven[i] {
                        continue;
                    }
                    let want = at(port::Q0_CMD + i);
                    // The effective range: the tighter of the file's and the
                    // module's (start-up read both).
                    let (min, max, _, _) = self.startup.limits[i];
                    if !(min..=max).contains(&want) {
                        self.pending = Some((
                            ModuleId::new(self.robot.kinematics.ranges[i].module),
                            format!(
                                "{} = {want:.4} rad is outside joint {i}'s range [{min:.4}, {max:.4}] rad",
                                port::MOTOR_NAMES[port::Q0_CMD + i],
                            ),
                        ));
                        return;
                    }
                    let step = VELOCITY_MARGIN * self.startup.limits[i].2 * self.dt;
                    q[i] += (want - q[i]).clamp(-step, step);
                }
                self.target = q;
            }
        }
    }

    fn advance(&mut self, dt: f64) -> Result<(), WorldError> {
        if let Some(f) = &self.failed {
            return Err(WorldError::link(f.clone()));
        }
        if let Some((m, cause)) = self.pending.take() {
            let e = self.link.fault(m, cause);
            return Err(self.halt_with(e));
        }
        if (dt - self.dt).abs() > 1e-9 * self.dt.max(1.0) {
            return Err(WorldError::usage(format!(
                "the cora world streams one step per control period of {} s, not {dt} s",
                self.dt
            )));
        }
        if self.realtime
            && let Err(cause) = self.pace.period(dt, self.robot.link.deadline_slack)
        {
            let e = self.link.fault(None, cause);
            return Err(self.halt_with(e).deadline());
        }
        // The stream on a ramp toward the targets: under 98 % of every joint's
        // velocity and acceleration limits from the last period's velocity (the
        // link refuses more).
        let q = self.link.shape(&self.target, 0.98);
        let fb = match self.link.cycle(&q) {
            Ok(fb) => fb,
            Err(e) => return Err(self.halt_with(e)),
        };
        self.fb = fb;
        self.seen = self.fk(&fb);
        self.tick += dt;
        self.t += dt;
        if let Some(v) = &self.virtual_clock {
            v.advance_to(self.tick);
        }
        Ok(())
    }

    fn time(&self) -> f64 {
        self.t
    }

    fn duration(&self) -> Option<f64> {
        self.scenario.duration
    }

    fn drain_events(&mut self, out: &mut Vec<WorldEvent>) {
        out.append(&mut self.events);
    }

    fn stop(&mut self) -> Option<String> {
        self.link.finish();
        Some("every module halted (broadcast halt 0x100 [02])".to_owned())
    }

    fn truth_names(&self) -> Vec<&'static str> {
        port::truth::NAMES.to_vec()
    }

    fn truth(&self, out: &mut [f64]) {
        for (o, q) in out
            .iter_mut()
            .zip(self.link.commanded().unwrap_or(self.target))
        {
            *o = q;
        }
    }
}

impl Drop for CoraWorld {
    fn drop(&mut self) {
        self.link.finish();
    }
}

/// Open the robot-only world: `robot` is `cora` (the shipped `robots/cora.toml`)
/// or a robot file's path, `scenario` a scenario file's path (none: the default
/// start pose, the target there).
pub fn open(
    robot: &str,
    connection: &Connection,
    scenario: Option<&str>,
    plan: &Plan,
    dt: f64,
) -> Result<CoraWorld, WorldError> {
    let robot = Robot::open(robot).map_err(|d| WorldError::config(format!("robot file:\n{d}")))?;
    let scenario = match scenario {
        Some(p) => Scenario::open(p, &robot)?,
        None => Scenario::default(),
    };
    let bus = connect(&robot, connection).map_err(WorldError::link)?;
    CoraWorld::start(robot, scenario, plan, bus, dt, connection.realtime)
}

/// `--world cora` from the registry (the Python layer, a campaign): the shipped
/// robot on the simulated bus in lock-step, at the plan's dt.
pub fn open_sim(scenario: Option<&str>, plan: &Plan) -> Result<CoraWorld, WorldError> {
    let c = Connection {
        can: CanSpec::Sim,
        faults: Vec::new(),
        realtime: false,
    };
    open("cora", &c, scenario, plan, plan.dt)
}

#[cfg(test)]
mod tests;
