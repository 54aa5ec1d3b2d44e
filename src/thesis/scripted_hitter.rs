//! A scripted hitter (a controller, not a world, and no neural dynamics): the task movements of sec. 4.1.1 as a
//! small state machine over the plane world's sensor ports, to exercise the world,
//! the vision and the stroke rule together.
//!
//! - **Track**: on the base line, `x_eef` follows the ball's estimated x, the hand
//!   rests at φ_init.
//! - **Approach** (entered when `b_reachable = 1`): the racket goes to `(x_hp, 0)` on
//!   the hitting line; once `0 < b_tim < t_thr` the hand swings toward φ_des, at a rate
//!   that covers the remaining angle in the remaining time (the linear premise of the
//!   cycle-time rule 4.21/3.3). Back to Track after `b_reachable = −1` for
//!   `release_steps` consecutive steps (a hit resets the prediction).

use crate::world::event::PlaneEvent;
use crate::world::plane::{PlaneWorld, port};
use crate::world::{EventKind, World, WorldError, WorldEvent};

/// Phase of the scripted hitter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Waiting on the base line.
    Track,
    /// Moving to the hitting point and swinging.
    Approach,
}

/// The scripted hitter's state and parameters.
#[derive(Debug, Clone)]
pub struct ScriptedHitter {
    /// Current phase.
    pub phase: Phase,
    /// y of the base line, m.
    pub base_y: f64,
    /// φ_init, rad.
    pub phi_init: f64,
    /// Steps of `b_reachable = −1` before returning to the base line.
    pub release_steps: u32,
    /// The ball reaches the racket face this long before `b_tim = 0` (the face sits
    /// half a racket thickness above the line), s.
    pub lead: f64,
    unreachable_for: u32,
    swinging: bool,
    cmd: [f64; 3],
}

impl ScriptedHitter {
    /// A hitter resting at `(x0, base_y)` with the hand at `phi_init`.
    pub fn new(x0: f64, base_y: f64, phi_init: f64) -> Self {
        Self {
            phase: Phase::Track,
            base_y,
            phi_init,
            release_steps: 3,
            lead: 0.01,
            unreachable_for: 0,
            swinging: false,
            cmd: [x0, base_y, phi_init],
        }
    }

    /// One plan step: read the sensors, return the motor commands
    /// `[x_eef, y_eef, phi_eef]`.
    pub fn step(&mut self, s: &[f64], dt: f64) -> [f64; 3] {
        let reachable = s[port::B_REACHABLE] > 0.0;
        match self.phase {
            Phase::Track => {
                if reachable {
                    self.phase = Phase::Approach;
                    self.unreachable_for = 0;
                    self.swinging = false;
                }
            }
            Phase::Approach => {
                if reachable {
                    self.unreachable_for = 0;
                } else {
                    self.unreachable_for += 1;
                    if self.unreachable_for >= self.release_steps {
                        self.phase = Phase::Track;
                        self.swinging = false;
                    }
                }
            }
        }
        match self.phase {
            Phase::Track => {
                if s[port::BALL_X].is_finite() {
                    self.cmd[0] = s[port::BALL_X];
                }
                self.cmd[1] = self.base_y;
                self.cmd[2] = self.phi_init;
            }
            Phase::Approach => {
                if reachable {
                    self.cmd[0] = s[port::X_HP];
                }
                self.cmd[1] = 0.0;
                let b_tim = s[port::B_TIM];
                if reachable && b_tim > 0.0 && b_tim < s[port::T_THR].max(dt) {
                    self.swinging = true;
                }
                if self.swinging && reachable {
                    let left = (b_tim - self.lead).max(dt);
                    let target = s[port::PHI_DES];
                    self.cmd[2] += (target - self.cmd[2]) * (dt / left).min(1.0);
                }
            }
        }
        self.cmd
    }
}

/// One recorded plan step of a [`play`] run.
#[derive(Debug, Clone)]
pub struct Sample {
    /// World time, s.
    pub t: f64,
    /// Sensor values, in port order.
    pub sensors: Vec<f64>,
    /// Names of the ground-truth values ([`World::truth_names`]).
    pub truth_names: Vec<&'static str>,
    /// Ground truth from [`World::truth`], in `truth_names` order.
    pub truth: Vec<f64>,
}

impl Sample {
    /// What `world` senses and knows now.
    pub fn now(world: &mut dyn World) -> Sample {
        let mut sensors = vec![0.0; world.sensors().len()];
        world.sense(&mut sensors);
        let mut truth = vec![0.0; world.truth_names().len()];
        world.truth(&mut truth);
        Sample {
            t: world.time(),
            sensors,
            truth_names: world.truth_names(),
            truth,
        }
    }

    /// A truth value by name (NaN when absent).
    pub fn truth(&self, name: &str) -> f64 {
        self.truth_names
            .iter()
            .position(|n| *n == name)
            .map_or(f64::NAN, |i| self.truth[i])
    }
}

/// The outcome of a [`play`] run.
#[derive(Debug, Clone, Default)]
pub struct Play {
    /// Every world event, in order.
    pub events: Vec<WorldEvent>,
    /// One sample per plan step.
    pub samples: Vec<Sample>,
}

impl Play {
    /// The hit events.
    pub fn hits(&self) -> impl Iterator<Item = &WorldEvent> {
        self.events
            .iter()
            .filter(|e| matches!(e.kind, EventKind::Plane(PlaneEvent::Hit(_))))
    }
}

/// Drive `world` with a [`ScriptedHitter`] at plan step `dt` for up to `t_max`
/// seconds, stopping early after the first `lost` event when `stop_on_loss`.
pub fn play(
    world: &mut PlaneWorld,
    dt: f64,
    t_max: f64,
    stop_on_loss: bool,
) -> Result<Play, WorldError> {
    let cfg = world.config();
    let mut hitter = ScriptedHitter::new(
        cfg.racket.start_x,
        -cfg.plane.base_line,
        cfg.stroke.phi_init_deg.to_radians(),
    );
    let mut out = Play::default();
    let mut ev = Vec::new();
    while world.time() < t_max - 1e-9 {
        let sample = Sample::now(world);
        let m = hitter.step(&sample.sensors, dt);
        out.samples.push(sample);
        world.act(&m);
        world.advance(dt)?;
        world.drain_events(&mut ev);
        let lost = ev
            .iter()
            .any(|e| matches!(e.kind, EventKind::Plane(PlaneEvent::Lost { .. })));
        out.events.append(&mut ev);
        if lost && stop_on_loss {
            break;
        }
    }
    Ok(out)
}
