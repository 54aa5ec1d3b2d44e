//! `--robot cora`: the plane world with its racket driven through the arm.
//!
//! [`RobotWorld`] wraps the plane world. The plane provides the ball (physics,
//! camera, filters, prediction); the racket's task-space command (`racket.x_eef`,
//! `racket.y_eef`, `racket.phi_eef`) is clamped to the hitting region and followed
//! at the racket's speed limits exactly as the plane world does — and no faster
//! than the joints' velocity limits allow (the arm is slower than the plane's
//! ideal racket; a move is shortened until no joint needs more) — then goes through
//! the inverse kinematics (eqs. 4.13–4.19) to joint targets, which the
//! [`Link`] streams to the modules; the racket pose the plane sees comes from the
//! modules' acknowledged positions through the forward kinematics, carried one
//! period ahead by their last change (the acknowledge reports where the joint was
//! when the step began). Joint feedback is published as sensor ports
//! `cora.theta0` … `cora.theta7` (rad).
//!
//! Any fault ends [`advance`](crate::world::World::advance) with an error naming the
//! module and the cause, after the broadcast halt; a finished run halts the arm
//! too.

use std::sync::Arc;

use super::can::{BusLog, CanSpec, Transport};
use super::clock::{Pace, SharedClock, VirtualClock, WallClock};
use super::description::Robot;
use super::kinematics::{IkError, JOINTS, Joints, TaskPose, wrap};
use super::link::{Link, LinkError, Startup};
use super::powercube::ModuleId;
use super::sim::{Fault, SimModules, SimTransport};
use crate::world::event::RobotEvent;
use crate::world::plane::physics::RacketPose;
use crate::world::plane::{PlaneWorld, hand, port};
use crate::world::registry::WorldArgs;
use crate::world::{PortDecl, World, WorldError, WorldEvent};

/// How to reach the arm.
#[derive(Debug, Clone)]
pub struct Connection {
    /// The transport.
    pub can: CanSpec,
    /// Faults for the simulated modules (`--can sim` only).
    pub faults: Vec<Fault>,
    /// Pace on the wall clock (hardware needs it; `--can sim` may).
    pub realtime: bool,
}

/// A bus ready for a link: the transport, its clock, and for `--can sim` the
/// virtual clock and the bus log.
pub struct Bus {
    /// The transport.
    pub transport: Box<dyn Transport>,
    /// The clock the link waits on.
    pub clock: SharedClock,
    /// The virtual clock of a lock-step simulated bus.
    pub virtual_clock: Option<VirtualClock>,
    /// Frames on a simulated bus.
    pub log: Option<BusLog>,
}

/// Open the bus `c` names for `robot`.
pub fn connect(robot: &Robot, c: &Connection) -> Result<Bus, String> {
    match &c.can {
        CanSpec::Sim => {
            let modules = SimModules::for_robot(robot).with_faults(&c.faults)?;
            let (clock, virtual_clock): (SharedClock, _) = if c.realtime {
                (Arc::new(WallClock::new()), None)
            } else {
                let v = VirtualClock::new();
                (Arc::new(v.clone()), Some(v))
            };
            let t = SimTransport::new(modules, clock.clone(), robot.bitrate);
            let log = t.log();
            Ok(Bus {
                transport: Box::new(t),
                clock,
                virtual_clock,
                log: Some(log),
            })
        }
        CanSpec::SlcanPty => Err(
            "slcan:pty creates a pseudo-terminal to serve simulated modules on: use it with `dfc cora simulate`, and give the pty's path (slcan:/dev/pts/N) here".into(),
        ),
        spec => {
            if !c.faults.is_empty() {
                return Err("--faults injects faults into simulated modules: use it with --can sim or `dfc cora simulate`".into());
            }
            if !c.realtime {
                return Err(format!(
                    "{spec} is a real bus, which runs on the wall clock: add --realtime"
                ));
            }
            let t = super::can::open(spec, robot.bitrate).map_err(|e| e.to_string())?;
            Ok(Bus {
                transport: t,
                clock: Arc::new(WallClock::new()),
                virtual_clock: None,
                log: None,
            })
        }
    }
}

/// The plane world with the racket driven through the CoRA arm.
pub struct RobotWorld {
    plane: PlaneWorld,
    link: Link,
    robot: Robot,
    virtual_clock: Option<VirtualClock>,
    realtime: bool,
    dt: f64,
    tick: f64,
    cmd: TaskPose,
    target: Joints,
    fb: Joints,
    fb_prev: Joints,
    pending: Option<(Option<ModuleId>, String)>,
    failed: Option<String>,
    pace: Pace,
    sensors: Vec<PortDecl>,
    motors: Vec<PortDecl>,
    events: Vec<WorldEvent>,
    /// What start-up found.
    pub startup: Startup,
    log: Option<BusLog>,
}

/// The joint sensors `--robot` adds to the plane world's: `cora.theta0` …
/// (rad), each naming its joint and module.
pub fn joint_sensors(robot: &Robot) -> Vec<PortDecl> {
    robot
        .joints
        .iter()
        .enumerate()
        .map(|(i, j)| {
            PortDecl::new(
                &format!("cora.theta{i}"),
                "rad",
                &format!(
                    "joint {i} ({}, module {}) as its last acknowledge reported",
                    j.name, j.module
                ),
            )
        })
        .collect()
}

/// Index of the first joint sensor (`cora.theta0`) in [`RobotWorld`]'s sensors.
pub const THETA0: usize = port::N_SENSORS;

impl RobotWorld {
    /// The plane's φ_init, rad (where the arm put the wrist, eq. 4.13).
    fn phi_init(&self) -> f64 {
        self.plane.config().stroke.phi_init_deg.to_radians()
    }

    /// The plane's wrist-to-racket lever, m.
    fn lever(&self) -> f64 {
        self.plane.config().racket.lever
    }

    /// The racket pose on the hand's arc for a command placed with the hand at
    /// φ_init (the plane world's own rule, `world::plane::hand`). (Left for the
    /// arm issue: the IK below keeps its hand along the racket normal, so the
    /// joints that reach this pose are not the wrist alone, as eq. 4.18 has it.)
    fn on_arc(&self, cmd: TaskPose) -> TaskPose {
        let [x, y] = hand::racket_centre([cmd.x, cmd.y], cmd.phi, self.phi_init(), self.lever());
        TaskPose { x, y, phi: cmd.phi }
    }

    /// Start the arm on `bus` (scan, reset, home, limits), move it to the plane's
    /// initial racket pose, and wrap `plane`. `dt` is the control period, s.
    /// SIGINT and SIGTERM halt the arm (the link watches them from here on).
    pub fn start(
        robot: Robot,
        plane: PlaneWorld,
        bus: Bus,
        dt: f64,
        realtime: bool,
    ) -> Result<Self, WorldError> {
        Self::start_with(robot, plane, bus, dt, realtime, true)
    }

    /// [`RobotWorld::start`] in lock-step on a simulated bus, for a caller that
    /// starts many (a campaign's sequences) and stops them itself: no signal
    /// handlers are registered, which would pile up one pair per start.
    pub fn start_lockstep(
        robot: Robot,
        plane: PlaneWorld,
        bus: Bus,
        dt: f64,
    ) -> Result<Self, WorldError> {
        Self::start_with(robot, plane, bus, dt, false, false)
    }

    fn start_with(
        robot: Robot,
        mut plane: PlaneWorld,
        bus: Bus,
        dt: f64,
        realtime: bool,
        watch: bool,
    ) -> Result<Self, WorldError> {
        let alpha = plane.config().plane.inclination_deg.to_radians();
        let robot = if robot.inclination_given {
            let a = robot.kinematics.plane.inclination;
            if (a - alpha).abs() > 1e-9 {
                return Err(WorldError::config(format!(
                    "{} puts the plane at {:.2}° but the plane world is inclined {:.2}°: make them agree (or leave [plane] inclination_deg out)",
                    robot.path,
                    a.to_degrees(),
                    alpha.to_degrees()
                )));
            }
            robot
        } else {
            robot.with_inclination(alpha)
        };
        let Bus {
            transport,
            clock,
            virtual_clock,
            log,
        } = bus;
        let mut link = Link::new(transport, clock.clone(), robot.clone(), dt);
        if watch && let Err(e) = link.watch_signals() {
            return Err(WorldError::link(e));
        }
        let fail = |e: LinkError| WorldError::link(format!("cora start-up: {e}")).with_source(e);
        let startup = link.startup().map_err(fail)?;
        let r = plane.racket();
        let cmd = TaskPose {
            x: r.x,
            y: r.y,
            phi: r.phi,
        };
        let target = robot
            .kinematics
            .ik(cmd, Some(&startup.positions))
            .map_err(|e| {
                link.halt_all();
                WorldError::link(format!(
                    "cora start-up: the plane's initial racket pose ({:.3}, {:.3}) m, {:.1}°: {e}; halted every module (0x100 [02])",
                    cmd.x,
                    cmd.y,
                    cmd.phi.to_degrees()
                ))
            })?;
        link.approach(&target).map_err(fail)?;
        plane.drive_by_arm();
        let fb = link.feedback();
        let mut sensors = plane.sensors().to_vec();
        sensors.extend(joint_sensors(&robot));
        let motors = plane.motors().to_vec();
        let events = vec![WorldEvent::new(
            0.0,
            RobotEvent::Ready {
                modules: robot.joints.len(),
                seconds: startup.seconds,
            },
        )];
        let tick = clock.now();
        Ok(Self {
            plane,
            link,
            robot,
            virtual_clock,
            realtime,
            dt,
            tick,
            cmd,
            target,
            fb,
            fb_prev: fb,
            pending: None,
            failed: None,
            pace: Pace::default(),
            sensors,
            motors,
            events,
            startup,
            log,
        })
    }

    /// The link (counters, feedback).
    pub fn link(&self) -> &Link {
        &self.link
    }

    /// The link, to stop it from outside (tests: the interrupt flag).
    pub fn link_mut(&mut self) -> &mut Link {
        &mut self.link
    }

    /// The frames on a simulated bus.
    pub fn bus_log(&self) -> Option<BusLog> {
        self.log.clone()
    }

    /// The plane world inside.
    pub fn plane(&self) -> &PlaneWorld {
        &self.plane
    }

    /// The current joint targets, rad.
    pub fn targets(&self) -> Joints {
        self.target
    }

    fn stop(&mut self, e: LinkError) -> WorldError {
        let msg = format!("cora: {e}");
        self.events.push(WorldEvent::new(
            self.plane.time(),
            RobotEvent::Halted {
                message: msg.clone(),
            },
        ));
        self.failed = Some(msg.clone());
        WorldError::link(msg).with_source(e)
    }
}

impl World for RobotWorld {
    fn name(&self) -> &str {
        "plane"
    }

    fn sensors(&self) -> &[PortDecl] {
        &self.sensors
    }

    fn motors(&self) -> &[PortDecl] {
        &self.motors
    }

    fn sense(&mut self, out: &mut [f64]) {
        let n = port::N_SENSORS.min(out.len());
        self.plane.sense(&mut out[..n]);
        for (o, q) in out.iter_mut().skip(THETA0).zip(self.fb) {
            *o = q;
        }
    }

    fn act(&mut self, motors: &[f64]) {
        if self.pending.is_some() || self.failed.is_some() {
            return;
        }
        for (i, name) in port::MOTOR_NAMES.iter().enumerate() {
            let v = motors.get(i).copied().unwrap_or(f64::NAN);
            if !v.is_finite() {
                self.pending = Some((None, format!("NaN target on {name} ({v})")));
                return;
            }
        }
        // The racket's own rule (the plane's, applied here once: the plane follows
        // the arm's racket as it comes): clamp to the hitting region, follow at
        // the racket's speed and turn-rate limits.
        let cfg = self.plane.config();
        let cmd = RacketPose {
            x: self.cmd.x,
            y: self.cmd.y,
            phi: self.cmd.phi,
        };
        let want = cfg.clamp_command(motors, cmd);
        let n = cfg.follow(cmd, want, self.dt);
        let next = TaskPose {
            x: n.x,
            y: n.y,
            phi: n.phi,
        };
        // The arm is slower than that racket: shorten the move until no joint needs
        // more than its velocity limit (the link would halt on it), else hold.
        let mut s = 1.0;
        for _ in 0..8 {
            let cand = TaskPose {
                x: self.cmd.x + s * (next.x - self.cmd.x),
                y: self.cmd.y + s * (next.y - self.cmd.y),
                phi: self.cmd.phi + s * (next.phi - self.cmd.phi),
            };
            // The racket on the hand's arc (eqs. 4.13–4.18, world::plane::hand): the
            // commanded centre is where the racket is with the hand at φ_init.
            let on_arc = self.on_arc(cand);
            let q = match self.robot.kinematics.ik(on_arc, Some(&self.target)) {
                Ok(q) => q,
                Err(e) => {
                    let module = match &e {
                        IkError::Limit { module, .. } => ModuleId::new(*module),
                        _ => None,
                    };
                    self.pending = Some((
                        module,
                        format!(
                            "no joint solution for the racket at ({:.3}, {:.3}) m, {:.1}°: {e}",
                            cand.x,
                            cand.y,
                            cand.phi.to_degrees()
                        ),
                    ));
                    return;
                }
            };
            let ratio = (0..JOINTS)
                .map(|i| (q[i] - self.target[i]).abs() / (self.startup.limits[i].2 * self.dt))
                .fold(0.0, f64::max);
            if ratio <= 0.98 {
                self.cmd = cand;
                self.target = q;
                return;
            }
            s *= 0.95 / ratio;
        }
        // No move fits this period: hold.
    }

    fn advance(&mut self, dt: f64) -> Result<(), WorldError> {
        if let Some(f) = &self.failed {
            return Err(WorldError::link(f.clone()));
        }
        if let Some((m, cause)) = self.pending.take() {
            let e = self.link.fault(m, cause);
            return Err(self.stop(e));
        }
        if self.realtime
            && let Err(cause) = self.pace.period(dt, self.robot.link.deadline_slack)
        {
            let e = self.link.fault(None, cause);
            return Err(self.stop(e).deadline());
        }
        // The stream on a ramp toward the targets: under 98 % of every joint's
        // velocity and acceleration limits from the last period's velocity (the
        // link refuses more).
        let q = self.link.shape(&self.target, 0.98);
        let fb = match self.link.cycle(&q) {
            Ok(fb) => fb,
            Err(e) => return Err(self.stop(e)),
        };
        self.fb_prev = self.fb;
        self.fb = fb;
        self.tick += dt;
        if let Some(v) = &self.virtual_clock {
            v.advance_to(self.tick);
        }
        // The racket the plane sees: forward kinematics of the feedback carried one
        // period ahead.
        let mut ahead = [0.0; JOINTS];
        for i in 0..JOINTS {
            ahead[i] = fb[i] + (fb[i] - self.fb_prev[i]);
        }
        let (pose, _) = self.robot.kinematics.task_pose(&ahead);
        let phi = self.cmd.phi + wrap(pose.phi - self.cmd.phi);
        // Hand the plane the command that puts its racket where the arm's is.
        let [x, y] = hand::command_for([pose.x, pose.y], phi, self.phi_init(), self.lever());
        self.plane.act(&[x, y, phi]);
        self.plane.advance(dt)
    }

    fn time(&self) -> f64 {
        self.plane.time()
    }

    fn duration(&self) -> Option<f64> {
        self.plane.duration()
    }

    fn drain_events(&mut self, out: &mut Vec<WorldEvent>) {
        out.append(&mut self.events);
        self.plane.drain_events(out);
    }

    fn stop(&mut self) -> Option<String> {
        // A fault has halted the chain already; otherwise halt it now.
        self.link.finish();
        Some("every module halted (broadcast halt 0x100 [02])".to_owned())
    }

    fn truth_names(&self) -> Vec<&'static str> {
        let mut v = self.plane.truth_names();
        v.extend(TARGET_NAMES);
        v
    }

    fn truth(&self, out: &mut [f64]) {
        let n = out.len() - self.target.len();
        self.plane.truth(&mut out[..n]);
        out[n..].copy_from_slice(&self.link.commanded().unwrap_or(self.target));
    }
}

/// Names of the joint targets among the truth values.
const TARGET_NAMES: [&str; JOINTS] = [
    "cora.target0",
    "cora.target1",
    "cora.target2",
    "cora.target3",
    "cora.target4",
    "cora.target5",
    "cora.target6",
    "cora.target7",
];

impl Drop for RobotWorld {
    fn drop(&mut self) {
        self.link.finish();
    }
}

/// Open `--robot ROBOT --can SPEC` around the plane world for `dfc run`: `robot` is
/// `cora` (the shipped `robots/cora.toml`) or a robot file's path.
pub fn open(
    robot: &str,
    connection: &Connection,
    world: &WorldArgs<'_>,
    dt: f64,
) -> Result<RobotWorld, WorldError> {
    let robot = Robot::open(robot).map_err(|d| WorldError::config(format!("robot file:\n{d}")))?;
    let plane = crate::world::plane::open_with(world.file, world.scenario, world.seed)?;
    let bus = connect(&robot, connection).map_err(WorldError::link)?;
    RobotWorld::start(robot, plane, bus, dt, connection.realtime)
}

/// The `--robot`, `--can` and `--faults` options of `dfc run`.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct RobotArgs {
    /// The robot: `cora` (robots/cora.toml) or a robot file. With --world plane it
    /// drives the racket; --world cora is the arm alone (default robot: cora).
    #[arg(long, value_name = "ROBOT")]
    pub robot: Option<String>,
    /// The robot's bus: sim (default: simulated modules of this run's own, fresh
    /// at start-up), socketcan:IFACE or slcan:DEVICE (e.g. the pty of a running
    /// `dfc cora simulate`).
    #[arg(long, value_name = "SPEC")]
    pub can: Option<String>,
    /// Faults of the simulated modules (--can sim): a TOML file or MODULE:KIND[@S|#N],…
    #[arg(long, value_name = "F")]
    pub faults: Option<String>,
}

impl RobotArgs {
    /// The robot world when `--robot` was given or the world is `cora` (`None`
    /// otherwise: the registry opens the world).
    ///
    /// `--world null --robot R` is refused rather than taken as `--world cora`:
    /// the null world's contract is "exactly the architecture's ports, scripted
    /// by a scenario of sensor tracks", the arm's ports are the robot's and its
    /// scenarios a start pose and a target; one name for both would make either
    /// scenario format wrong half the time.
    pub fn open(
        &self,
        world: &str,
        args: &WorldArgs<'_>,
        plan: &crate::plan::Plan,
        realtime: bool,
    ) -> Option<Result<Box<dyn World>, WorldError>> {
        if self.robot.is_none() && world != "cora" {
            return (self.can.is_some() || self.faults.is_some()).then(|| {
                Err(WorldError::usage(
                    "--can and --faults choose the robot's bus: add --robot cora (the plane's racket through the arm) or use --world cora (the arm alone)",
                ))
            });
        }
        let robot = self.robot.as_deref().unwrap_or("cora");
        Some((|| {
            let connection = || -> Result<Connection, WorldError> {
                let can = CanSpec::parse(self.can.as_deref().unwrap_or("sim"))
                    .map_err(WorldError::usage)?;
                let faults = match &self.faults {
                    Some(f) => super::sim::parse_faults(f).map_err(WorldError::usage)?,
                    None => Vec::new(),
                };
                Ok(Connection {
                    can,
                    faults,
                    realtime,
                })
            };
            let w: Box<dyn World> = match world {
                "plane" => Box::new(open(robot, &connection()?, args, plan.dt)?),
                "cora" => {
                    if args.file.is_some() {
                        return Err(WorldError::usage(
                            "the cora world has no world file: the robot file (--robot) describes it",
                        ));
                    }
                    Box::new(crate::world::cora::open(
                        robot,
                        &connection()?,
                        args.scenario,
                        plan,
                        plan.dt,
                    )?)
                }
                "null" => {
                    return Err(WorldError::usage(format!(
                        "--robot {robot} with --world null: the null world offers exactly the architecture's ports and has no arm; the arm alone is --world cora (--robot {robot} for another robot file), whose motors are the grip point (grip.x_cmd, grip.y_cmd, grip.z_cmd), the hand's angles (hand.*_cmd) or the joints (cora.theta*_cmd)"
                    )));
                }
                _ => {
                    return Err(WorldError::usage(format!(
                        "--robot drives the plane world's racket (--world plane) or is the arm alone (--world cora), not the {world} world"
                    )));
                }
            };
            Ok(w)
        })())
    }
}
