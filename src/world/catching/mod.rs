//! The simulated catching world of thesis sec. 3.4: a two-DoF planar arm carrying a
//! basket along `x`, a ball falling freely from 2 m, and an algorithmic visual system.
//!
//! Frame: `x` horizontal, `z` up, origin at the arm's shoulder (both in metres). The
//! basket moves along the line `z = arm.basket_z`; the architecture commands its `x`
//! (motor `arm.x_cmd`), the world converts it into joint angles by inverse
//! kinematics, and reports the real end-effector `x` from forward kinematics of the
//! joint angles (sensor `arm.x`). All numbers live in `worlds/catching.toml` (world)
//! and `worlds/catching/<scenario>.toml` (scenarios); none are in this file.
//!
//! Choices where the thesis is silent, each tested in `tests/it/catching_world.rs`:
//! - **Timeline.** The ball is released at rest at `t = 0` from `ball.release_z`
//!   = 2 m above the shoulder. The thesis catches it at `t ≈ 0.675 s`; a free fall of
//!   0.675 s covers `½ g t² = 2.235 m`, so the basket runs 0.235 m below the
//!   shoulder (`basket_z = −0.235`), which gives a catch at 0.6750 s with
//!   `g = 9.81 m/s²`.
//! - **Detection.** The visual system needs `vision.detection_latency` = 0.225 s to
//!   pick the ball up (the thesis's first detection). Before that, and whenever the
//!   ball is not falling inside the catching region `vision.region` = [0.2, 0.6] m,
//!   `ball.catchable` is −1: nothing to catch. It is 1 while the ball is tracked,
//!   falling (`v_z < 0`) and predicted to cross the basket height inside the region;
//!   −1 once it is caught, missed, moving up or lost.
//! - **Readings without a ball.** Sensors never read NaN (the runtime would treat a
//!   long NaN as a failed sensor): without a prediction `ball.catch_point` holds the
//!   last prediction (the base station before the first) and `ball.tim` is 0.
//! - **Prediction.** `ball.catch_point` is where the ballistic path crosses the
//!   basket height, `ball.tim` (the thesis's `b_tim`) the time until then — exact for
//!   the simulated ball, plus optional Gaussian noise (`vision.*_noise`, seeded).
//! - **Catch and miss.** When the ball crosses the basket height going down, it is
//!   caught if it is within `arm.catch_tolerance` (the basket's half width) of the
//!   basket, and then rides in the basket; otherwise it is missed and falls on to
//!   the floor (`ball.floor_z`), where it leaves the world.
//! - **Reflection** (scenarios `reflect`, `reactivate`): at `reflect.at` the ball's
//!   velocity becomes `reflect.speed` straight up. In `reflect` it is fast enough to
//!   leave the view (`vision.view_top`), and a ball that leaves the view is lost for
//!   good; in `reactivate` it turns below the view top and falls again.
//! - **Deviation** (scenario `deviate`): at `deviate.at` the ball gains the
//!   horizontal speed that shifts its catch point by `deviate.shift`.
//! - **Arm.** Elbow-up inverse kinematics (the elbow above the shoulder–hand line);
//!   the joints follow their IK targets with a first-order lag `arm.servo_tau`
//!   (0: ideally). A command outside the reachable stretch of the basket line (in
//!   front of the shoulder, between `|l1 − l2|` and `l1 + l2` from it) is clamped to
//!   it, and reported once per excursion as an `unreachable` event; a non-finite
//!   command is ignored (the last command holds).
//! - **Integration.** The ball's flight is exact between internal sub-steps of at
//!   most `world.substep`; crossings are interpolated inside a sub-step, timed
//!   perturbations happen at the first sub-step boundary at or after their time.

use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

mod config;
mod kinematics;

pub use config::{
    ArmParams, BallParams, Deviate, General, Reflect, Scenario, VisionParams, WorldParams,
    from_toml,
};
pub use kinematics::Kinematics;

use super::event::CatchingEvent;
use super::{PortDecl, World, WorldError, WorldEvent, files};

/// The sensor and motor ports and the truth values: indices, names, units and
/// docs, each written once (`port_table!`).
pub mod port {
    port_table! {
        /// The sensor ports' declarations, in index order.
        sensors, N_SENSORS, SENSOR_NAMES {
            /// Predicted catch point, m.
            CATCH_POINT = "ball.catch_point", "m",
                "predicted x where the ball crosses the basket height";
            /// Time-to-impact b_tim, s.
            TIM = "ball.tim", "s",
                "time-to-impact b_tim: time until the ball crosses the basket height (0: none)";
            /// b_catchable ±1.
            CATCHABLE = "ball.catchable", "1",
                "b_catchable: 1 while the ball falls into the catching region, else -1";
            /// End-effector x, m.
            ARM_X = "arm.x", "m",
                "end-effector x from forward kinematics of the joint angles";
        }
    }
    port_table! {
        /// The motor ports' declarations, in index order.
        motors, N_MOTORS, MOTOR_NAMES {
            /// Motor: basket x command, m.
            X_CMD = "arm.x_cmd", "m",
                "task-space basket x command, converted into joint angles by inverse kinematics";
        }
    }
    /// Ground truth recorded beside the ports ([`World::truth`](crate::world::World::truth)).
    pub mod truth {
        port_table! {
            /// The truth values' declarations, in index order.
            decls, N, NAMES {
                /// Ball x, m.
                BALL_X = "ball.x", "m", "ball x (shoulder frame)";
                /// Ball z, m.
                BALL_Z = "ball.z", "m", "ball height above the shoulder";
                /// Shoulder angle, rad.
                Q1 = "arm.q1", "rad", "shoulder joint angle";
                /// Elbow angle, rad.
                Q2 = "arm.q2", "rad", "elbow joint angle";
            }
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum BallPhase {
    /// In flight (possibly already missed, then falling to the floor).
    Flying,
    /// In the basket.
    Caught,
    /// Out of the world: on the floor after a miss, or out of view.
    Gone,
}

/// The catching world (see the module doc).
#[derive(Debug, Clone)]
pub struct CatchingWorld {
    params: WorldParams,
    scenario: Scenario,
    kin: Kinematics,
    sensors: Vec<PortDecl>,
    motors: Vec<PortDecl>,
    t: f64,
    // Ball.
    bx: f64,
    bz: f64,
    bvx: f64,
    bvz: f64,
    phase: BallPhase,
    missed: bool,
    reflected: bool,
    deviated: bool,
    catchable: bool,
    // Arm.
    q: [f64; 2],
    q_cmd: [f64; 2],
    clamped: bool,
    last_catch_point: f64,
    events: Vec<WorldEvent>,
    rng: ChaCha8Rng,
}

/// Open the catching world from the shipped world file and a scenario: a name
/// (default `success`) or a path to a scenario file.
pub fn open(scenario: Option<&str>, seed: u64) -> Result<CatchingWorld, WorldError> {
    open_with(None, scenario, seed)
}

/// [`open`] with a world file of one's own (`None`: the shipped one).
pub fn open_with(
    world_file: Option<&Path>,
    scenario: Option<&str>,
    seed: u64,
) -> Result<CatchingWorld, WorldError> {
    let world = files::CATCHING.world(world_file)?;
    let scen = files::CATCHING.scenario(scenario.unwrap_or("success"), world_file)?;
    from_toml(&world.text, &scen.text, &scen.name, seed).map_err(|e| {
        WorldError::config(format!("{} / {}: {}", world.origin, scen.origin, e.message))
    })
}

fn check(ok: bool, what: &str) -> Result<(), WorldError> {
    if ok {
        Ok(())
    } else {
        Err(WorldError::config(what.to_owned()))
    }
}

impl CatchingWorld {
    /// Build a world at `t = 0` with the ball just released (event `launched`).
    pub fn new(params: WorldParams, scenario: Scenario, seed: u64) -> Result<Self, WorldError> {
        let p = &params;
        let finite = [
            p.world.g,
            p.world.substep,
            p.arm.links[0],
            p.arm.links[1],
            p.arm.basket_z,
            p.arm.base_x,
            p.arm.catch_tolerance,
            p.arm.servo_tau,
            p.vision.region[0],
            p.vision.region[1],
            p.vision.detection_latency,
            p.vision.view_top,
            p.vision.catch_point_noise,
            p.vision.tim_noise,
            p.ball.release_z,
            p.ball.floor_z,
            scenario.ball_x,
            scenario.duration,
        ];
        check(
            finite.iter().all(|v| v.is_finite()),
            "every parameter must be a finite number",
        )?;
        check(p.world.g > 0.0, "world.g must be positive")?;
        check(p.world.substep > 0.0, "world.substep must be positive")?;
        check(
            p.arm.links.iter().all(|&l| l > 0.0),
            "arm.links must be positive",
        )?;
        check(
            p.arm.catch_tolerance > 0.0,
            "arm.catch_tolerance must be positive",
        )?;
        check(p.arm.servo_tau >= 0.0, "arm.servo_tau must not be negative")?;
        check(
            p.vision.region[0] < p.vision.region[1],
            "vision.region must be [min, max] with min < max",
        )?;
        check(
            p.vision.detection_latency >= 0.0,
            "vision.detection_latency must not be negative",
        )?;
        check(
            p.vision.catch_point_noise >= 0.0 && p.vision.tim_noise >= 0.0,
            "vision noise must not be negative",
        )?;
        check(
            p.ball.floor_z < p.arm.basket_z && p.arm.basket_z < p.ball.release_z,
            "heights must satisfy ball.floor_z < arm.basket_z < ball.release_z",
        )?;
        check(
            p.ball.release_z < p.vision.view_top,
            "the ball must be released inside the view (ball.release_z < vision.view_top)",
        )?;
        check(
            scenario.duration > 0.0,
            "scenario duration must be positive",
        )?;
        if let Some(r) = scenario.reflect {
            check(
                r.at.is_finite() && r.speed.is_finite() && r.at >= 0.0 && r.speed > 0.0,
                "reflect: 'at' must be ≥ 0 and 'speed' positive",
            )?;
        }
        if let Some(d) = scenario.deviate {
            check(
                d.at.is_finite() && d.shift.is_finite() && d.at >= 0.0,
                "deviate: 'at' must be ≥ 0 and 'shift' finite",
            )?;
        }
        let kin = Kinematics {
            l1: p.arm.links[0],
            l2: p.arm.links[1],
            basket_z: p.arm.basket_z,
        };
        let q = kin.ik(p.arm.base_x).ok_or_else(|| {
            let (lo, hi) = kin.reach();
            WorldError::config(format!(
                "arm.base_x = {} m is out of reach (reachable: [{lo:.3}, {hi:.3}] m)",
                p.arm.base_x
            ))
        })?;
        let (sensors, motors) = (port::sensors(), port::motors());
        let mut w = Self {
            kin,
            sensors,
            motors,
            t: 0.0,
            bx: scenario.ball_x,
            bz: params.ball.release_z,
            bvx: 0.0,
            bvz: 0.0,
            phase: BallPhase::Flying,
            missed: false,
            reflected: false,
            deviated: false,
            catchable: false,
            q,
            q_cmd: q,
            clamped: false,
            last_catch_point: params.arm.base_x,
            events: Vec::new(),
            rng: ChaCha8Rng::seed_from_u64(seed),
            params,
            scenario,
        };
        let (x, z) = (w.bx, w.bz);
        w.event(0.0, CatchingEvent::Launched { x, z });
        w.catchable = w.is_catchable();
        Ok(w)
    }

    /// The scenario in use.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The world parameters in use.
    pub fn params(&self) -> &WorldParams {
        &self.params
    }

    /// The arm's kinematics.
    pub fn kinematics(&self) -> Kinematics {
        self.kin
    }

    /// Current joint angles, rad.
    pub fn joints(&self) -> [f64; 2] {
        self.q
    }

    /// Ball position `(x, z)`, m.
    pub fn ball(&self) -> (f64, f64) {
        (self.bx, self.bz)
    }

    fn event(&mut self, t: f64, e: CatchingEvent) {
        self.events.push(WorldEvent::new(t, e));
    }

    /// Time until the ball crosses the basket height going down (`None` if it is
    /// not in flight or already below).
    fn time_to_impact(&self) -> Option<f64> {
        if self.phase != BallPhase::Flying || self.missed {
            return None;
        }
        let g = self.params.world.g;
        let dz = self.bz - self.params.arm.basket_z;
        // dz + vz t − ½ g t² = 0, the positive root.
        let disc = self.bvz * self.bvz + 2.0 * g * dz;
        if dz < 0.0 || disc < 0.0 {
            return None;
        }
        Some((self.bvz + disc.sqrt()) / g)
    }

    fn tracked(&self) -> bool {
        self.t >= self.params.vision.detection_latency
            && self.phase == BallPhase::Flying
            && !self.missed
    }

    /// Noise-free prediction `(catch point, time to impact)` while tracked.
    fn prediction(&self) -> Option<(f64, f64)> {
        if !self.tracked() {
            return None;
        }
        self.time_to_impact()
            .map(|tim| (self.bx + self.bvx * tim, tim))
    }

    fn is_catchable(&self) -> bool {
        let [lo, hi] = self.params.vision.region;
        self.bvz < 0.0
            && self
                .prediction()
                .is_some_and(|(cp, _)| (lo..=hi).contains(&cp))
    }

    fn basket(&self) -> (f64, f64) {
        self.kin.fk(self.q)
    }

    fn substep(&mut self, h: f64) {
        let g = self.params.world.g;
        // Arm: first-order joint servo toward the IK target.
        let tau = self.params.arm.servo_tau;
        let k = if tau > 0.0 {
            1.0 - (-h / tau).exp()
        } else {
            1.0
        };
        for i in 0..2 {
            self.q[i] += k * (self.q_cmd[i] - self.q[i]);
        }
        match self.phase {
            BallPhase::Caught => {
                let (x, z) = self.basket();
                self.bx = x;
                self.bz = z;
            }
            BallPhase::Gone => {}
            BallPhase::Flying => self.fly(h, g),
        }
        self.t += h;
    }

    fn fly(&mut self, h: f64, g: f64) {
        if let Some(r) = self.scenario.reflect
            && !self.reflected
            && self.t >= r.at - 1e-12
        {
            self.reflected = true;
            self.bvx = 0.0;
            self.bvz = r.speed;
            let t = self.t;
            let z = self.bz;
            self.event(t, CatchingEvent::Reflected { z, speed: r.speed });
        }
        if let Some(d) = self.scenario.deviate
            && !self.deviated
            && self.t >= d.at - 1e-12
        {
            self.deviated = true;
            let mut to = None;
            if let Some(tim) = self.time_to_impact().filter(|&t| t > 0.0) {
                self.bvx += d.shift / tim;
                to = Some(self.bx + self.bvx * tim);
            }
            let t = self.t;
            let shift = d.shift;
            self.event(t, CatchingEvent::Deviated { shift, to });
        }
        let (x0, z0) = (self.bx, self.bz);
        self.bx += self.bvx * h;
        self.bz += self.bvz * h - 0.5 * g * h * h;
        self.bvz -= g * h;
        let bz_line = self.params.arm.basket_z;
        if !self.missed && z0 > bz_line && self.bz <= bz_line {
            // Crossing the basket height: interpolate where and when.
            let f = (z0 - bz_line) / (z0 - self.bz);
            let xc = x0 + f * (self.bx - x0);
            let tc = self.t + f * h;
            let (ax, _) = self.basket();
            if (xc - ax).abs() <= self.params.arm.catch_tolerance {
                self.phase = BallPhase::Caught;
                self.bvx = 0.0;
                self.bvz = 0.0;
                let (x, z) = self.basket();
                self.bx = x;
                self.bz = z;
                self.event(
                    tc,
                    CatchingEvent::Caught {
                        x: xc,
                        basket_x: ax,
                    },
                );
            } else {
                self.missed = true;
                self.event(
                    tc,
                    CatchingEvent::Missed {
                        x: xc,
                        basket_x: ax,
                    },
                );
            }
        }
        if self.phase == BallPhase::Flying {
            if self.missed && self.bz <= self.params.ball.floor_z {
                self.phase = BallPhase::Gone;
            } else if !self.missed && self.bz > self.params.vision.view_top && self.bvz > 0.0 {
                self.phase = BallPhase::Gone;
                let t = self.t + h;
                let z = self.bz;
                self.event(t, CatchingEvent::Lost { z });
            }
        }
    }
}

impl World for CatchingWorld {
    fn name(&self) -> &str {
        "catching"
    }

    fn sensors(&self) -> &[PortDecl] {
        &self.sensors
    }

    fn motors(&self) -> &[PortDecl] {
        &self.motors
    }

    fn sense(&mut self, out: &mut [f64]) {
        let (arm_x, _) = self.basket();
        let (cp, tim) = match self.prediction() {
            Some((cp, tim)) => {
                let v = &self.params.vision;
                let (n_cp, n_tim) = (v.catch_point_noise, v.tim_noise);
                let e_cp: f64 = StandardNormal.sample(&mut self.rng);
                let e_tim: f64 = StandardNormal.sample(&mut self.rng);
                let cp = cp + n_cp * e_cp;
                self.last_catch_point = cp;
                (cp, (tim + n_tim * e_tim).max(0.0))
            }
            None => (self.last_catch_point, 0.0),
        };
        let mut v = [f64::NAN; port::N_SENSORS];
        v[port::CATCH_POINT] = cp;
        v[port::TIM] = tim;
        v[port::CATCHABLE] = if self.catchable { 1.0 } else { -1.0 };
        v[port::ARM_X] = arm_x;
        for (o, v) in out.iter_mut().zip(v) {
            *o = v;
        }
    }

    fn act(&mut self, motors: &[f64]) {
        let Some(&cmd) = motors.get(port::X_CMD) else {
            return;
        };
        if !cmd.is_finite() {
            return;
        }
        let (lo, hi) = self.kin.reach();
        let x = cmd.clamp(lo, hi);
        let clamped = x != cmd;
        if clamped && !self.clamped {
            let t = self.t;
            self.event(t, CatchingEvent::Unreachable { cmd, x, lo, hi });
        }
        self.clamped = clamped;
        if let Some(q) = self.kin.ik(x) {
            self.q_cmd = q;
        }
    }

    fn advance(&mut self, dt: f64) -> Result<(), WorldError> {
        if !dt.is_finite() || dt <= 0.0 {
            return Err(WorldError::usage(format!(
                "catching world: time step must be positive and finite, got {dt}"
            )));
        }
        let n = (dt / self.params.world.substep).ceil().max(1.0);
        if n > 1e7 {
            return Err(WorldError::usage(format!(
                "catching world: time step {dt} s needs {n} sub-steps"
            )));
        }
        let h = dt / n;
        for _ in 0..n as u64 {
            self.substep(h);
            let now = self.is_catchable();
            if now && !self.catchable {
                let t = self.t;
                let cp = self.prediction().map_or(f64::NAN, |p| p.0);
                self.event(t, CatchingEvent::Detected { catch_point: cp });
            }
            self.catchable = now;
        }
        Ok(())
    }

    fn time(&self) -> f64 {
        self.t
    }

    fn duration(&self) -> Option<f64> {
        Some(self.scenario.duration)
    }

    fn drain_events(&mut self, out: &mut Vec<WorldEvent>) {
        out.append(&mut self.events);
    }

    fn truth_names(&self) -> Vec<&'static str> {
        port::truth::NAMES.to_vec()
    }

    fn truth(&self, out: &mut [f64]) {
        use port::truth as k;
        out[k::BALL_X] = self.bx;
        out[k::BALL_Z] = self.bz;
        out[k::Q1] = self.q[0];
        out[k::Q2] = self.q[1];
    }
}
