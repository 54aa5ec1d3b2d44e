//! One hitting sequence: a fresh plane world and a fresh [`Simulation`], both
//! seeded with the sequence's seed, stepped until the ball is gone, the run fails
//! or the time cap is reached.
//!
//! The step is the one of `runtime::driver::run_lockstep` (sense → stale-sensor
//! policy → step → act → advance → events), so `--replay` of a sequence with a
//! trace recorder sees exactly what the campaign saw.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::plan::Plan;
use crate::plan::PlanError;
use crate::robot::can::CanSpec;
use crate::robot::description::Robot;
use crate::robot::world::{Connection, RobotWorld, connect};
use crate::runtime::Simulation;
use crate::runtime::bind::{BindError, Binding, bind};
use crate::runtime::driver::{LockStep, NoObserver, Observer};
use crate::thesis::scripted_hitter::ScriptedHitter;
use crate::world::event::PlaneEvent;
use crate::world::plane::{PlaneConfig, PlaneWorld};
use crate::world::{EventKind, World, WorldError, WorldEvent};

use super::results::{End, Hit, Sequence};
use super::seed::sequence_seed;

/// Plan step of the scripted hitter, s (the thesis's architectures run at 0.02 s).
pub const SCRIPTED_DT: f64 = 0.02;

/// What moves the racket.
#[derive(Debug, Clone, Copy)]
pub enum Controller<'a> {
    /// An architecture, bound to the plane world's ports.
    Plan(&'a Plan),
    /// The scripted hitter of `thesis::scripted_hitter` (a baseline, no dynamics).
    Scripted,
}

/// What every sequence of a campaign shares.
#[derive(Debug, Clone)]
pub struct Setup<'a> {
    /// The world every sequence starts from (sequence mode: no relaunch after a
    /// miss, re-injection after a loss in a safety margin).
    pub world: PlaneConfig,
    /// The controller.
    pub controller: Controller<'a>,
    /// Simulated-time cap per sequence, s.
    pub max_seconds: f64,
    /// Campaign seed `S`.
    pub seed: u64,
    /// The arm every sequence drives the racket through (`--robot`), on a
    /// simulated bus in lock-step.
    pub robot: Option<Robot>,
    binding: Option<Binding>,
}

/// One sequence's world: the plane, or the plane driven through the arm.
enum SequenceWorld {
    Plane(Box<PlaneWorld>),
    Arm(Box<RobotWorld>),
}

impl SequenceWorld {
    fn world(&mut self) -> &mut dyn World {
        match self {
            SequenceWorld::Plane(w) => w.as_mut(),
            SequenceWorld::Arm(w) => w.as_mut(),
        }
    }

    fn plane(&self) -> &PlaneWorld {
        match self {
            SequenceWorld::Plane(w) => w,
            SequenceWorld::Arm(w) => w.plane(),
        }
    }
}

/// The world of a campaign: the world file (the shipped one unless `world_file`),
/// an optional scenario on top, the inclination if given, and sequence mode:
/// `relaunch = false` (a miss ends the sequence), `margin_reinject = true` (a
/// ball lost in a safety margin is launched again within the sequence). The
/// launch ranges are the world file's (shipped: speed 0.6–0.8 m/s, angle
/// 95°–120°, sec. 4.3.1).
pub fn campaign_world(
    world_file: Option<&Path>,
    scenario: Option<&str>,
    inclination_deg: Option<f64>,
) -> Result<PlaneConfig, WorldError> {
    let mut cfg = PlaneConfig::load(world_file, scenario)?;
    if let Some(a) = inclination_deg {
        cfg.plane.inclination_deg = a;
    }
    cfg.launch.relaunch = false;
    cfg.launch.margin_reinject = true;
    cfg.validate(Path::new("--inclination"))?;
    Ok(cfg)
}

/// Why a campaign cannot start; each carries the error underneath as its source.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// The time cap is not a positive number.
    #[error("--max-seconds must be a positive number of seconds, got {0}")]
    MaxSeconds(f64),
    /// The world file or scenario was refused.
    #[error("{0}")]
    World(#[from] WorldError),
    /// The architecture's ports do not fit the plane world's.
    #[error("{0}")]
    Bind(#[from] BindError),
    /// The plan cannot be simulated.
    #[error("{0}")]
    Plan(#[from] PlanError),
}

impl<'a> Setup<'a> {
    /// Check the pieces once (world, binding, plan) so that a bad setup is one
    /// error, not a failed sequence each.
    pub fn new(
        world: PlaneConfig,
        controller: Controller<'a>,
        max_seconds: f64,
        seed: u64,
    ) -> Result<Setup<'a>, SetupError> {
        if !(max_seconds.is_finite() && max_seconds > 0.0) {
            return Err(SetupError::MaxSeconds(max_seconds));
        }
        let w = PlaneWorld::new(world.clone(), seed)?;
        let binding = match controller {
            Controller::Plan(plan) => {
                let b = bind(plan, &w)?;
                Simulation::new(plan, seed)?;
                Some(b)
            }
            Controller::Scripted => None,
        };
        Ok(Setup {
            world,
            controller,
            max_seconds,
            seed,
            robot: None,
            binding,
        })
    }

    /// Drive every sequence's racket through `robot` (inverse kinematics, the
    /// CAN link and the simulated modules, in lock-step with the plane). Checked
    /// once here: the arm starts and reaches the initial pose, and the
    /// architecture binds to the robot world's ports (its `cora.theta*` sensors
    /// too).
    pub fn with_robot(mut self, robot: Robot) -> Result<Setup<'a>, SetupError> {
        let Controller::Plan(plan) = self.controller else {
            return Err(SetupError::World(WorldError::usage(
                "--robot drives an architecture's racket through the arm: not with --scripted",
            )));
        };
        self.robot = Some(robot);
        let mut w = self.open_world(self.seed)?;
        self.binding = Some(bind(plan, w.world())?);
        Ok(self)
    }

    fn open_world(&self, seed: u64) -> Result<SequenceWorld, WorldError> {
        let plane = PlaneWorld::new(self.world.clone(), seed)?;
        let Some(robot) = &self.robot else {
            return Ok(SequenceWorld::Plane(Box::new(plane)));
        };
        let c = Connection {
            can: CanSpec::Sim,
            faults: Vec::new(),
            realtime: false,
        };
        let bus = connect(robot, &c).map_err(WorldError::link)?;
        let w = RobotWorld::start_lockstep(robot.clone(), plane, bus, self.dt())?;
        Ok(SequenceWorld::Arm(Box::new(w)))
    }

    /// The plan step, s.
    pub fn dt(&self) -> f64 {
        match self.controller {
            Controller::Plan(p) => p.dt,
            Controller::Scripted => SCRIPTED_DT,
        }
    }

    /// Run sequence `index`; `None` when `stop` was raised before it finished.
    pub fn run(&self, index: u64, stop: &AtomicBool) -> Option<Sequence> {
        self.run_observed(index, stop, &mut NoObserver)
    }

    /// [`Setup::run`] with an observer of every step (a trace recorder for
    /// `--replay`; the scripted hitter has no simulation to observe).
    pub fn run_observed(
        &self,
        index: u64,
        stop: &AtomicBool,
        obs: &mut dyn Observer,
    ) -> Option<Sequence> {
        let seed = sequence_seed(self.seed, index);
        let mut out = Sequence {
            index,
            seed,
            hits: 0,
            end: End::TimeCap,
            t_end: 0.0,
            steps: 0,
            reinjections: 0,
            error: None,
            hit: Vec::new(),
        };
        let mut world = match self.open_world(seed) {
            Ok(w) => w,
            Err(e) => {
                out.end = End::Failed;
                out.error = Some(format!("world: {e}"));
                return Some(out);
            }
        };
        let r = match (self.controller, &self.binding, &mut world) {
            (Controller::Plan(plan), Some(b), w) => {
                self.drive_plan(plan, b, w.world(), &mut out, stop, obs)
            }
            (_, _, SequenceWorld::Plane(w)) => self.drive_scripted(w, &mut out, stop),
            (_, _, SequenceWorld::Arm(_)) => {
                Err("the scripted hitter plays without the arm".into())
            }
        };
        match r {
            Ok(Flow::Done) => {}
            Ok(Flow::Interrupted) => return None,
            Err(e) => {
                out.end = End::Failed;
                out.error = Some(e);
            }
        }
        out.t_end = world.world().time();
        out.reinjections = world.plane().reinjections();
        Some(out)
    }

    fn max_steps(&self) -> u64 {
        (self.max_seconds / self.dt()).round().max(1.0) as u64
    }

    fn drive_plan(
        &self,
        plan: &Plan,
        b: &Binding,
        world: &mut dyn World,
        out: &mut Sequence,
        stop: &AtomicBool,
        obs: &mut dyn Observer,
    ) -> Result<Flow, String> {
        let mut sim = Simulation::new(plan, out.seed).map_err(|e| e.to_string())?;
        let mut io = LockStep::new(&sim, world);
        for k in 0..self.max_steps() {
            if k % 64 == 0 && stop.load(Ordering::Relaxed) {
                return Ok(Flow::Interrupted);
            }
            let events = io
                .step(&mut sim, world, b, obs)
                .map_err(|e| e.to_string())?;
            out.steps += 1;
            if take_events(events, out) {
                return Ok(Flow::Done);
            }
        }
        Ok(Flow::Done)
    }

    fn drive_scripted(
        &self,
        world: &mut PlaneWorld,
        out: &mut Sequence,
        stop: &AtomicBool,
    ) -> Result<Flow, String> {
        let cfg = world.config();
        let mut hitter = ScriptedHitter::new(
            cfg.racket.start_x,
            -cfg.plane.base_line,
            cfg.stroke.phi_init_deg.to_radians(),
        );
        let dt = self.dt();
        let mut s = vec![0.0; world.sensors().len()];
        let mut events = Vec::new();
        for k in 0..self.max_steps() {
            if k % 64 == 0 && stop.load(Ordering::Relaxed) {
                return Ok(Flow::Interrupted);
            }
            world.sense(&mut s);
            let m = hitter.step(&s, dt);
            world.act(&m);
            world
                .advance(dt)
                .map_err(|e| format!("world error at t = {} s: {e}", world.time()))?;
            out.steps += 1;
            events.clear();
            world.drain_events(&mut events);
            if take_events(&events, out) {
                return Ok(Flow::Done);
            }
        }
        Ok(Flow::Done)
    }
}

enum Flow {
    Done,
    Interrupted,
}

/// Read a step's world events into `out`; `true` when the sequence is over.
fn take_events(events: &[WorldEvent], out: &mut Sequence) -> bool {
    let mut over = false;
    for e in events {
        let EventKind::Plane(p) = &e.kind else {
            continue;
        };
        match p {
            PlaneEvent::Hit(h) => {
                out.hit.push(Hit {
                    t: e.t,
                    x: h.x,
                    racket_x: h.racket_x,
                    racket_y: h.racket_y,
                    deviation_mm: h.deviation_mm,
                    b_tim: h.b_tim,
                    face_speed: h.face_speed,
                    speed_in: h.speed_in,
                    speed_out: h.speed_out,
                    racket_phi_deg: h.racket_phi_deg,
                    turn_fraction: if h.peak_turn_rate_deg > 0.0 {
                        (-h.turn_rate_deg).max(0.0) / h.peak_turn_rate_deg
                    } else {
                        0.0
                    },
                });
                out.hits += 1;
            }
            &PlaneEvent::Lost { x_cross, .. } if !over => {
                out.end = if x_cross.is_some() {
                    End::Miss
                } else {
                    End::Lost
                };
                over = true;
            }
            _ => {}
        }
    }
    over
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_campaign_world_is_in_sequence_mode() {
        let w = campaign_world(None, None, Some(10.0)).unwrap();
        assert!(!w.launch.relaunch && w.launch.margin_reinject);
        assert_eq!(w.plane.inclination_deg, 10.0);
        assert!(campaign_world(None, None, Some(90.0)).is_err());
    }

    #[test]
    fn scripted_sequences_are_reproducible() {
        let w = campaign_world(None, None, Some(10.0)).unwrap();
        let s = Setup::new(w, Controller::Scripted, 8.0, 3).unwrap();
        let stop = AtomicBool::new(false);
        let a = s.run(1, &stop).unwrap();
        let b = s.run(1, &stop).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.seed, sequence_seed(3, 1));
        assert!(a.hits > 0, "{a:?}");
        assert_ne!(a, s.run(2, &stop).unwrap());
        stop.store(true, Ordering::Relaxed);
        assert!(s.run(1, &stop).is_none());
    }
}
