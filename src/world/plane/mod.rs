//! The inclined-plane world of the hitting task (thesis sec. 4.1–4.2.4, appendix
//! A.1–A.2): rapier physics, a pinhole camera, two Kalman filters, the hitting-point
//! prediction and the stroke rule.
//!
//! Frames and conventions (the thesis draws them but does not number them):
//! - **Plane frame Σ_P**: x along the hitting line with the origin at its centre, y up
//!   the slope with the hitting line at y = 0, so `y − r_b` in (4.12) is the distance
//!   to the line; the base line lies at `y = −base_line`, the bottom edge (where the
//!   ball is lost) at `y = −bottom`. The hitting region is the line minus
//!   `safety_margin` at each end.
//! - **Racket**: the motor ports command its centre `(x_eef, y_eef)` in Σ_P as the
//!   arm places it with the hand at φ_init, and the azimuth `phi_eef` of its face
//!   normal (90° faces straight up the slope). The hand turns about the wrist that
//!   position and φ_init give (eqs. 4.13–4.14, 4.18; [`hand`]), so a swing sweeps
//!   the racket centre through an arc of radius `racket.lever`: the face moves into
//!   the ball at `lever·|φ̇|`. The arm's joint-space inverse kinematics belong to
//!   the robot, not to this world. Commands are clamped to the hitting region in x
//!   and to `[−bottom, 0]` in y, and followed at most at `max_speed` /
//!   `max_turn_rate_deg`; a NaN command keeps the previous one.
//! - **Rates**: `advance(dt)` runs `dt · rate_hz` physics sub-steps (rounded on the
//!   absolute step count, so no drift), grabs a camera frame each `1/frame_rate_hz`,
//!   and runs the filters on every frame. Sensor values are the filter estimate carried
//!   forward by the motion model to the time of `sense`, so a 50 Hz plan sees smooth
//!   values from a 30 Hz camera.
//! - **Reset**: after a hit and when the ball leaves the plane the filters return to
//!   `x̂₀ = 0, P₀ = L·I`; the prediction is published again once `min_frames`
//!   measurements have come in (a freshly started filter has no velocity yet, and a
//!   prediction from it would be a false `b_reachable = 1`). The hit is known from the
//!   physics; a camera-only system would detect the reversal of `v_y`.
//!
//! Sensor ports (see [`port`] for the indices): `ball.x_hp` (m), `ball.b_reachable`
//! (±1), `ball.b_tim` (s), `ball.x`, `ball.y` (m), `ball.vx`, `ball.vy` (m/s),
//! `ball.tracked` (±1), `racket.x`, `racket.y` (m), `racket.phi` (rad),
//! `stroke.phi_des` (rad), `stroke.t_thr` (s). Ball estimates are NaN while the ball
//! is not tracked; the perceptual parameters then hold their reset values.
//! Motor ports: `racket.x_eef`, `racket.y_eef` (m), `racket.phi_eef` (rad).

pub mod camera;
pub mod config;
pub mod hand;
pub mod kalman;
pub mod physics;
pub mod predict;
pub mod stroke;

use std::path::Path;

use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::world::event::{Border, Hit, PlaneEvent};
use crate::world::{PortDecl, World, WorldError, WorldEvent};

use camera::Camera;
pub use config::PlaneConfig;
use kalman::AxisFilter;
use physics::{Physics, RacketPose, Surface};
use predict::{HitGeometry, Prediction};

/// The sensor and motor ports: indices, names, units and docs, each written once.
pub mod port {
    port_table! {
        /// The sensor ports' declarations, in index order.
        sensors, N_SENSORS, SENSOR_NAMES {
            /// Hitting point x, m.
            X_HP = "ball.x_hp", "m",
                "predicted hitting point along the hitting line (4.10); 0 when none";
            /// Reachability ±1.
            B_REACHABLE = "ball.b_reachable", "1",
                "+1 when x_hp is inside the hitting region, else -1 (4.11)";
            /// Time-to-impact, s.
            B_TIM = "ball.b_tim", "s",
                "time-to-impact at the hitting line (4.12); -1 when none";
            /// Ball x estimate, m.
            BALL_X = "ball.x", "m",
                "Kalman estimate of the ball x (plane frame); NaN when not tracked";
            /// Ball y estimate, m.
            BALL_Y = "ball.y", "m",
                "Kalman estimate of the ball y (plane frame); NaN when not tracked";
            /// Ball vx estimate, m/s.
            BALL_VX = "ball.vx", "m/s",
                "Kalman estimate of the ball x velocity; NaN when not tracked";
            /// Ball vy estimate, m/s.
            BALL_VY = "ball.vy", "m/s",
                "Kalman estimate of the ball y velocity; NaN when not tracked";
            /// Ball tracked ±1.
            TRACKED = "ball.tracked", "1", "+1 while the filters track the ball, else -1";
            /// Racket x, m.
            RACKET_X = "racket.x", "m", "racket centre x (plane frame)";
            /// Racket y, m.
            RACKET_Y = "racket.y", "m", "racket centre y (plane frame)";
            /// Racket normal azimuth, rad.
            RACKET_PHI = "racket.phi", "rad",
                "azimuth of the racket normal (pi/2: facing up the slope)";
            /// Desired racket orientation, rad.
            PHI_DES = "stroke.phi_des", "rad",
                "racket orientation sending the ball to the aim point (4.20), clamped to the swing range [phi_init - zeta, phi_init]; phi_init when none";
            /// Swing time threshold, s.
            T_THR = "stroke.t_thr", "s",
                "swing time from phi_init to phi_des (4.24), the hit threshold";
        }
    }
    port_table! {
        /// The motor ports' declarations, in index order.
        motors, N_MOTORS, MOTOR_NAMES {
            /// Motor: racket x, m.
            X_EEF = "racket.x_eef", "m", "commanded racket centre x";
            /// Motor: racket y, m.
            Y_EEF = "racket.y_eef", "m", "commanded racket centre y";
            /// Motor: racket normal azimuth, rad.
            PHI_EEF = "racket.phi_eef", "rad", "commanded azimuth of the racket normal";
        }
    }
    /// Ground truth and diagnostics recorded beside the ports ([`World::truth`](crate::world::World::truth)).
    pub mod truth {
        port_table! {
            /// The truth values' declarations, in index order.
            decls, N, NAMES {
                /// Ball centre x, m.
                BALL_X = "truth.ball.x", "m", "ball centre x (plane frame)";
                /// Ball centre y, m.
                BALL_Y = "truth.ball.y", "m", "ball centre y (plane frame)";
                /// Ball velocity x, m/s.
                BALL_VX = "truth.ball.vx", "m/s", "ball velocity x";
                /// Ball velocity y, m/s.
                BALL_VY = "truth.ball.vy", "m/s", "ball velocity y";
                /// Where the ball crosses the hitting line in free flight, m.
                X_CROSS = "truth.ball.x_cross", "m",
                    "where the ball would cross the hitting line in free flight";
                /// When it does, s from now.
                T_CROSS = "truth.ball.t_cross", "s", "time until that crossing";
                /// Last camera measurement x, m.
                X_MEAS = "vision.x_meas", "m", "the last camera measurement, x";
                /// Last camera measurement y, m.
                Y_MEAS = "vision.y_meas", "m", "the last camera measurement, y";
                /// Time of the last measurement, s.
                T_MEAS = "vision.t_meas", "s", "world time of the last measurement";
                /// Hits so far.
                HITS = "truth.hits", "1", "hits so far";
                /// Racket centre x, m.
                RACKET_X = "truth.racket.x", "m", "racket centre x";
                /// Racket centre y, m.
                RACKET_Y = "truth.racket.y", "m", "racket centre y";
                /// Racket normal azimuth, rad.
                RACKET_PHI = "truth.racket.phi", "rad", "racket normal azimuth";
                /// The racket centre's speed along its normal, m/s.
                RACKET_NORMAL_SPEED = "truth.racket.normal_speed", "m/s",
                    "the racket centre's velocity along the face normal";
            }
        }
    }
}

/// Open the plane world from the shipped world file and an optional scenario (a
/// name or a path), seeded.
pub fn open(scenario: Option<&str>, seed: u64) -> Result<PlaneWorld, WorldError> {
    open_with(None, scenario, seed)
}

/// [`open`] with a world file of one's own (`None`: the shipped one).
pub fn open_with(
    world_file: Option<&Path>,
    scenario: Option<&str>,
    seed: u64,
) -> Result<PlaneWorld, WorldError> {
    PlaneWorld::new(PlaneConfig::load(world_file, scenario)?, seed)
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum BallState {
    Waiting { launch_at: f64 },
    InPlay,
    Gone,
}

/// The inclined-plane world.
pub struct PlaneWorld {
    cfg: PlaneConfig,
    physics: Physics,
    camera: Camera,
    h: f64,
    steps: u64,
    t: f64,
    /// Sum of the `dt`s asked for; sub-steps run up to the nearest boundary, so many
    /// small steps add up instead of each rounding to nothing.
    t_req: f64,
    launch_rng: ChaCha8Rng,
    noise_rng: ChaCha8Rng,
    pixel_noise: Normal<f64>,
    fx: AxisFilter,
    fy: AxisFilter,
    filter_t: f64,
    frames_since_reset: u32,
    /// Frames in a row outside the filters' validation gate (`kalman.gate`), with
    /// their time stamps: the ball may have changed course.
    off_course: [(f64, [f64; 2]); config::MAX_GATE_FRAMES as usize],
    n_off_course: usize,
    last_meas_t: f64,
    last_meas: [f64; 2],
    next_frame: u64,
    /// Frames taken and not yet delivered (`camera.latency`): time stamp and the
    /// back-projected centre.
    in_flight: std::collections::VecDeque<(f64, [f64; 2])>,
    /// The racket as the physics sees it (centre after the hand's turn).
    racket: RacketPose,
    /// Velocity of the racket centre (m/s) and turn rate (rad/s) over the last
    /// sub-step.
    racket_vel: ([f64; 2], f64),
    /// The fastest forward turn of the racket (−φ̇, toward φ_init − ζ, rad/s) since
    /// the last hit or launch: the swing's peak, against which a hit's turn rate is
    /// measured (Fig. 4.19). The turn back to φ_init does not count.
    swing_peak: f64,
    /// The commanded pose as followed under the speed limits (centre as placed at
    /// φ_init, and φ).
    drive: RacketPose,
    cmd: RacketPose,
    /// An arm drives the racket ([`PlaneWorld::drive_by_arm`]): commands are the
    /// arm's racket, followed as they come, the limits applied by the arm.
    arm_driven: bool,
    /// The command is ramped from `ramp_from` (the followed pose when it came) over
    /// the sub-steps `ramp.0..ramp.1` of the `advance` that follows it: the arm's
    /// servo interpolates each plan step's set-point over the control period, as
    /// the CoRA link's timed steps do, instead of jumping on the first sub-step.
    ramp_from: RacketPose,
    ramp: (u64, u64),
    phi_init: f64,
    ball: BallState,
    geom: HitGeometry,
    a_y: f64,
    last_contact: Option<(Surface, f64)>,
    /// x where the true ball centre last crossed `s_d` (y = r_b) going down, since
    /// the last launch or hit.
    x_cross: Option<f64>,
    /// The last prediction with a hitting point since the last launch or hit:
    /// (time, b_tim), so a hit after the ball centre passed s_d still gets a signed
    /// time-to-impact (negative: the racket was late).
    last_pred: Option<(f64, f64)>,
    hits: u64,
    reinjections: u64,
    events: Vec<WorldEvent>,
    sensors: Vec<PortDecl>,
    motors: Vec<PortDecl>,
}

impl PlaneWorld {
    /// Build a world from a checked configuration.
    pub fn new(cfg: PlaneConfig, seed: u64) -> Result<Self, WorldError> {
        cfg.validate(Path::new("<plane config>"))?;
        let g = &cfg.plane;
        let alpha = g.inclination_deg.to_radians();
        let a_y = predict::rolling_acceleration(
            cfg.physics.gravity,
            alpha,
            cfg.ball.mass,
            cfg.ball.radius,
        );
        let h = 1.0 / cfg.physics.rate_hz;
        let camera = Camera::new(&cfg.camera, alpha);
        let hw = g.width / 2.0;
        for (x, y) in [
            (-hw, -g.bottom),
            (hw, -g.bottom),
            (-hw, g.length),
            (hw, g.length),
        ] {
            let seen = camera
                .project(Vector3::new(x, y, cfg.ball.radius))
                .is_some_and(|(u, v)| camera.in_image(u, v));
            if !seen {
                return Err(WorldError::config(format!(
                    "the camera does not see the plane corner ({x}, {y}) m: check \
                     [camera] position/tilt_deg/focal_px against [plane]"
                )));
            }
        }
        let pixel_noise = Normal::new(0.0, cfg.camera.pixel_noise_px).map_err(|e| {
            WorldError::config(format!("camera.pixel_noise_px: {e}")).with_source(e)
        })?;
        let k = &cfg.kalman;
        let racket = RacketPose {
            x: cfg.racket.start_x,
            y: -g.base_line,
            phi: cfg.racket.start_phi_deg.to_radians(),
        };
        let geom = HitGeometry {
            radius: cfg.ball.radius,
            line: (-hw, hw),
            region: (-hw + g.safety_margin, hw - g.safety_margin),
            heading_length: cfg.predict.heading_length,
            a_y: -a_y,
        };
        let mut noise_rng = ChaCha8Rng::seed_from_u64(seed);
        noise_rng.set_stream(1);
        let (sensors, motors) = (port::sensors(), port::motors());
        Ok(Self {
            physics: Physics::new(&cfg, a_y, h),
            camera,
            h,
            steps: 0,
            t: 0.0,
            t_req: 0.0,
            launch_rng: ChaCha8Rng::seed_from_u64(seed),
            noise_rng,
            pixel_noise,
            fx: AxisFilter::new(k.sigma_a_x, k.sigma_z_x, k.p0_x),
            fy: AxisFilter::new(k.sigma_a_y, k.sigma_z_y, k.p0_y),
            filter_t: 0.0,
            frames_since_reset: 0,
            off_course: [(0.0, [0.0; 2]); config::MAX_GATE_FRAMES as usize],
            n_off_course: 0,
            last_meas_t: f64::NEG_INFINITY,
            last_meas: [f64::NAN; 2],
            next_frame: 0,
            // A few frames are in flight at once (latency / frame period); sized
            // for the shipped camera so that the queue does not grow during a run.
            in_flight: std::collections::VecDeque::with_capacity(16),
            racket,
            racket_vel: ([0.0; 2], 0.0),
            swing_peak: 0.0,
            drive: racket,
            cmd: racket,
            arm_driven: false,
            ramp_from: racket,
            ramp: (0, 0),
            phi_init: cfg.stroke.phi_init_deg.to_radians(),
            ball: BallState::Waiting {
                launch_at: cfg.launch.delay,
            },
            geom,
            a_y,
            last_contact: None,
            x_cross: None,
            last_pred: None,
            hits: 0,
            reinjections: 0,
            events: Vec::new(),
            sensors,
            motors,
            cfg,
        })
    }

    /// The configuration the world runs.
    pub fn config(&self) -> &PlaneConfig {
        &self.cfg
    }

    /// Rolling acceleration down the slope (4.5), m/s² (positive).
    pub fn rolling_acceleration(&self) -> f64 {
        self.a_y
    }

    /// Number of hits so far.
    pub fn hits(&self) -> u64 {
        self.hits
    }

    /// Number of re-injections after a ball was lost in a safety margin
    /// (`launch.margin_reinject`).
    pub fn reinjections(&self) -> u64 {
        self.reinjections
    }

    /// Physics sub-steps so far: `[stepped by rapier, in free flight or without a
    /// ball]` (see `physics`, "Free flight").
    pub fn physics_step_counts(&self) -> [u64; 2] {
        self.physics.step_counts()
    }

    /// Whether the ball is on the plane.
    pub fn ball_in_play(&self) -> bool {
        self.ball == BallState::InPlay
    }

    /// The camera model.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// True ball centre and velocity (plane frame); NaN when not in play.
    pub fn ball_truth(&self) -> ([f64; 2], [f64; 2]) {
        if self.ball_in_play() {
            self.physics.ball()
        } else {
            ([f64::NAN; 2], [f64::NAN; 2])
        }
    }

    /// From now on an arm drives the racket (`robot::world`): each command is the
    /// arm's racket (placed at φ_init, as the motor ports say) and is followed as it
    /// comes, ramped over the sub-steps; the arm applies the racket's command and
    /// follow rule ([`PlaneConfig::clamp_command`], [`PlaneConfig::follow`]) to what
    /// it is asked, once.
    pub fn drive_by_arm(&mut self) {
        self.arm_driven = true;
    }

    /// The current racket pose.
    pub fn racket(&self) -> RacketPose {
        self.racket
    }

    /// The hitting geometry (line, region, signed acceleration).
    pub fn hit_geometry(&self) -> HitGeometry {
        self.geom
    }

    /// Put the ball on the plane now, overriding the launch schedule.
    pub fn launch_now(&mut self, x: f64, y: f64, speed: f64, angle: f64) {
        self.launch_at(x, y, speed, angle);
    }

    fn tracked(&self) -> bool {
        self.ball_in_play()
            && self.frames_since_reset >= self.cfg.kalman.min_frames
            && self.t - self.last_meas_t <= self.cfg.kalman.lost_after
    }

    /// The filter estimate carried to the current time: `(x, y, vx, vy)`.
    fn estimate(&self) -> Option<[f64; 4]> {
        if !self.tracked() {
            return None;
        }
        let tau = self.t - self.filter_t;
        let (x, vx) = self.fx.ahead(tau, 0.0);
        let (y, vy) = self.fy.ahead(tau, -self.a_y);
        Some([x, y, vx, vy])
    }

    /// The perceptual parameters now.
    pub fn prediction(&self) -> Prediction {
        match self.estimate() {
            Some([x, y, vx, vy]) => predict::predict(&self.geom, x, y, vx, vy),
            None => Prediction::NONE,
        }
    }

    fn emit(&mut self, e: PlaneEvent) {
        self.events.push(WorldEvent::new(self.t, e));
    }

    fn launch_at(&mut self, x: f64, y: f64, speed: f64, angle: f64) {
        self.physics
            .place_ball([x, y], [speed * angle.cos(), speed * angle.sin()]);
        self.ball = BallState::InPlay;
        self.x_cross = None;
        self.last_pred = None;
        self.swing_peak = 0.0;
        self.reset_filters();
        self.emit(PlaneEvent::Launched {
            x,
            y,
            speed,
            angle_deg: angle.to_degrees(),
        });
    }

    fn launch(&mut self) {
        let l = self.cfg.launch.clone();
        let mut draw = |d: config::Draw| {
            let (lo, hi) = d.bounds();
            if hi > lo {
                self.launch_rng.random_range(lo..=hi)
            } else {
                lo
            }
        };
        let speed = draw(l.speed);
        let angle = draw(l.angle_deg).to_radians();
        let x = draw(l.x);
        self.launch_at(x, l.y, speed, angle);
    }

    fn reset_filters(&mut self) {
        self.fx.reset();
        self.fy.reset();
        self.frames_since_reset = 0;
        self.n_off_course = 0;
        self.filter_t = self.t;
    }

    fn move_racket(&mut self) {
        let r = &self.cfg.racket;
        // This sub-step's point on the ramp toward the command.
        let (a, b) = self.ramp;
        let f = if b > a {
            ((self.steps + 1).saturating_sub(a) as f64 / (b - a) as f64).min(1.0)
        } else {
            1.0
        };
        let (from, to) = (self.ramp_from, self.cmd);
        let goal = RacketPose {
            x: from.x + f * (to.x - from.x),
            y: from.y + f * (to.y - from.y),
            phi: from.phi + f * (to.phi - from.phi),
        };
        // An arm that drives the racket has applied the limits to its command
        // already (`robot::world`), and its racket is where the arm's is.
        self.drive = if self.arm_driven {
            goal
        } else {
            self.cfg.follow(self.drive, goal, self.h)
        };
        let before = self.racket;
        let [x, y] = hand::racket_centre(
            [self.drive.x, self.drive.y],
            self.drive.phi,
            self.phi_init,
            r.lever,
        );
        self.racket = RacketPose {
            x,
            y,
            phi: self.drive.phi,
        };
        self.racket_vel = (
            [(x - before.x) / self.h, (y - before.y) / self.h],
            (self.racket.phi - before.phi) / self.h,
        );
        self.swing_peak = self.swing_peak.max(-self.racket_vel.1);
    }

    /// Speed along the racket's normal of its point `q` over the last sub-step: the
    /// centre's velocity plus the turn, `(v_c + ω × (q − c))·n̂`.
    fn normal_speed_at(&self, q: [f64; 2]) -> f64 {
        let r = self.racket;
        let n = [r.phi.cos(), r.phi.sin()];
        let rel = [q[0] - r.x, q[1] - r.y];
        let ([vx, vy], w) = self.racket_vel;
        (vx - w * rel[1]) * n[0] + (vy + w * rel[0]) * n[1]
    }

    /// Speed of the racket face along its normal where the ball at `p` touches it.
    fn face_speed(&self, p: [f64; 2]) -> f64 {
        let (n, rb) = (
            [self.racket.phi.cos(), self.racket.phi.sin()],
            self.cfg.ball.radius,
        );
        self.normal_speed_at([p[0] - rb * n[0], p[1] - rb * n[1]])
    }

    /// Expose a frame: the detected centre, with pixel noise, back-projected onto
    /// the plane, queued until `camera.latency` has passed. A dropped frame (drawn
    /// from the noise stream with probability `camera.drop_rate`) yields nothing.
    fn camera_frame(&mut self) {
        let (p, _) = self.physics.ball();
        let r_b = self.cfg.ball.radius;
        let Some((u, v)) = self.camera.project(Vector3::new(p[0], p[1], r_b)) else {
            return;
        };
        let u = u + self.pixel_noise.sample(&mut self.noise_rng);
        let v = v + self.pixel_noise.sample(&mut self.noise_rng);
        let c = &self.cfg.camera;
        if c.drop_rate > 0.0 && self.noise_rng.random::<f64>() < c.drop_rate {
            return;
        }
        if !self.camera.in_image(u, v) {
            return;
        }
        let Some(q) = self.camera.back_project(u, v, r_b) else {
            return;
        };
        self.in_flight.push_back((self.t, [q.x, q.y]));
    }

    /// Hand the filters every queued frame whose latency has passed, each at its
    /// own time stamp.
    fn deliver_frames(&mut self) {
        let latency = self.cfg.camera.latency;
        while let Some(&(t, [x, y])) = self.in_flight.front() {
            if t + latency > self.t + 1e-9 {
                break;
            }
            self.in_flight.pop_front();
            if t < self.filter_t - 1e-9 {
                // Exposed before the filters' last reset (a hit): it shows the ball
                // on its old course.
                continue;
            }
            self.last_meas_t = self.t;
            self.last_meas = [x, y];
            self.filter_frame(t, [x, y]);
        }
    }

    /// One frame into the filters: the time update to its stamp, then the
    /// measurement update — unless the frame falls outside the validation gate.
    ///
    /// (choice) The thesis's filters (sec. 4.1.2, Table A.1) model a ball rolling
    /// freely and are reset only at a hit. A border or an obstacle changes the
    /// ball's course at once, and with σ_a,x = 0.15 m/s² the filters take most of a
    /// second to believe it: in `deviate` the predicted hitting point was still
    /// 7 cm short 0.7 s after the deflection, and the racket met the ball 6 cm off
    /// centre. The standard remedy of tracking (a χ² validation gate on the
    /// innovation, Bar-Shalom et al., *Estimation with Applications to Tracking and
    /// Navigation*, sec. 11.2): a frame off course is held back; `gate_frames` of
    /// them in a row mean the course changed, and the filters restart from those
    /// frames as after a launch. A single off frame is dropped.
    fn filter_frame(&mut self, t: f64, z: [f64; 2]) {
        let before = (self.fx.clone(), self.fy.clone(), self.filter_t);
        self.predict_to(t);
        let k = &self.cfg.kalman;
        let tracked = self.frames_since_reset >= k.min_frames;
        let nis = self.fx.innovation(z[0]) + self.fy.innovation(z[1]);
        if tracked && (nis > k.gate || nis.is_nan()) {
            self.off_course[self.n_off_course] = (t, z);
            self.n_off_course += 1;
            if self.n_off_course < k.gate_frames as usize {
                // Held back: the filters stay where they were.
                (self.fx, self.fy, self.filter_t) = before;
                return;
            }
            let (held, n) = (self.off_course, self.n_off_course);
            self.reset_filters();
            self.filter_t = held[0].0;
            for &(t, z) in &held[..n] {
                self.predict_to(t);
                self.update(z);
            }
            return;
        }
        self.n_off_course = 0;
        self.update(z);
    }

    /// Time update of both filters to the frame's stamp `t`.
    fn predict_to(&mut self, t: f64) {
        let dt = t - self.filter_t;
        if dt > 0.0 {
            self.fx.predict(dt, 0.0);
            self.fy.predict(dt, -self.a_y); // u_{k,y} = −a_y (4.2, 4.5)
        }
        self.filter_t = t;
    }

    /// Measurement update of both filters with a frame at `filter_t`.
    fn update(&mut self, z: [f64; 2]) {
        self.fx.update(z[0]);
        self.fy.update(z[1]);
        self.frames_since_reset = self.frames_since_reset.saturating_add(1);
    }

    fn substep(&mut self) {
        if let BallState::Waiting { launch_at } = self.ball
            && self.t >= launch_at - 1e-9
        {
            self.launch();
        }
        self.move_racket();
        let (p0, v0) = self.physics.ball();
        self.physics.step(self.racket);
        self.steps += 1;
        self.t = self.steps as f64 * self.h;
        if self.ball_in_play() {
            let (p, v1) = self.physics.ball();
            let r_b = self.cfg.ball.radius;
            if p0[1] >= r_b && p[1] < r_b {
                let f = (p0[1] - r_b) / (p0[1] - p[1]);
                self.x_cross = Some(p0[0] + f * (p[0] - p0[0]));
            }
            self.detect_contact(p, v0, v1);
            if p[1] < -self.cfg.plane.bottom {
                self.lose_ball(p);
            }
        }
        let period = 1.0 / self.cfg.camera.frame_rate_hz;
        if self.t >= self.next_frame as f64 * period - 1e-9 {
            self.next_frame = (self.t / period + 1e-9).floor() as u64 + 1;
            if self.ball_in_play() {
                self.camera_frame();
            }
        }
        self.deliver_frames();
    }

    fn detect_contact(&mut self, p: [f64; 2], v0: [f64; 2], v1: [f64; 2]) {
        let dvx = v1[0] - v0[0];
        let dvy = v1[1] - v0[1] + self.a_y * self.h;
        if dvx * dvx + dvy * dvy < 0.02 * 0.02 {
            return;
        }
        let (surface, gap) = self.physics.nearest_surface(p, self.racket);
        if gap > 0.01 {
            return;
        }
        if let Some((s, t)) = self.last_contact
            && s == surface
            && self.t - t < 0.05
        {
            return;
        }
        self.last_contact = Some((surface, self.t));
        let [x, y] = p;
        match surface {
            Surface::Racket => {
                let n = [self.racket.phi.cos(), self.racket.phi.sin()];
                let before = v0[0] * n[0] + v0[1] * n[1];
                let after = v1[0] * n[0] + v1[1] * n[1];
                if before < 0.0 && after > 0.0 {
                    self.hits += 1;
                    // The time-to-impact the world last predicted, carried to the
                    // hit: signed, negative when the ball centre had passed s_d.
                    let now = self.prediction();
                    let b_tim = if now.has_hit_point() {
                        Some(now.b_tim)
                    } else {
                        self.last_pred.map(|(t, b)| b - (self.t - t))
                    };
                    // Offset of the ball centre from the racket centre along the
                    // racket face (Table 4.1's ball ↔ racket deviation).
                    let r = self.racket;
                    let along = (p[0] - r.x) * -r.phi.sin() + (p[1] - r.y) * r.phi.cos();
                    let speed = |v: [f64; 2]| (v[0] * v[0] + v[1] * v[1]).sqrt();
                    let hit = Hit {
                        x: p[0],
                        y: p[1],
                        racket_x: r.x,
                        racket_y: r.y,
                        racket_phi_deg: r.phi.to_degrees(),
                        placed_x: self.drive.x,
                        placed_y: self.drive.y,
                        deviation_mm: along * 1000.0,
                        b_tim,
                        face_speed: self.face_speed(p),
                        speed_in: speed(v0),
                        speed_out: speed(v1),
                        v_in: v0,
                        v_out: v1,
                        turn_rate_deg: self.racket_vel.1.to_degrees(),
                        peak_turn_rate_deg: self.swing_peak.to_degrees(),
                    };
                    self.emit(PlaneEvent::Hit(hit));
                    self.x_cross = None;
                    self.last_pred = None;
                    self.swing_peak = 0.0;
                    self.reset_filters();
                }
            }
            Surface::LeftBorder => self.emit(PlaneEvent::Reflected {
                surface: Border::Left,
                x,
                y,
            }),
            Surface::RightBorder => self.emit(PlaneEvent::Reflected {
                surface: Border::Right,
                x,
                y,
            }),
            Surface::TopBorder => self.emit(PlaneEvent::Reflected {
                surface: Border::Top,
                x,
                y,
            }),
            Surface::Obstacle(i, config::ObstacleKind::Reflect) => {
                self.emit(PlaneEvent::Reflected {
                    surface: Border::Obstacle(i),
                    x,
                    y,
                });
            }
            Surface::Obstacle(obstacle, config::ObstacleKind::Deviate) => {
                self.emit(PlaneEvent::Deviated { obstacle, x, y });
            }
        }
    }

    fn lose_ball(&mut self, p: [f64; 2]) {
        let (lo, hi) = self.geom.region;
        let in_margin = self.x_cross.filter(|x| *x < lo || *x > hi);
        let reinject = match in_margin {
            Some(x) if self.cfg.launch.margin_reinject => {
                self.reinjections += 1;
                self.emit(PlaneEvent::Reinjected {
                    x: p[0],
                    x_cross: x,
                });
                true
            }
            _ => {
                self.emit(PlaneEvent::Lost {
                    x: p[0],
                    x_cross: self.x_cross,
                });
                false
            }
        };
        self.physics.remove_ball();
        self.in_flight.clear();
        self.last_pred = None;
        self.reset_filters();
        self.last_meas_t = f64::NEG_INFINITY;
        self.ball = if self.cfg.launch.relaunch || reinject {
            BallState::Waiting {
                launch_at: self.t + self.cfg.launch.delay,
            }
        } else {
            BallState::Gone
        };
    }
}

impl World for PlaneWorld {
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
        let est = self.estimate();
        let pred = match est {
            Some([x, y, vx, vy]) => predict::predict(&self.geom, x, y, vx, vy),
            None => Prediction::NONE,
        };
        if pred.has_hit_point() {
            self.last_pred = Some((self.t, pred.b_tim));
        }
        let s = &self.cfg.stroke;
        let phi_init = self.phi_init;
        let zeta = s.zeta_deg.to_radians();
        let phi_des = if pred.has_hit_point() {
            stroke::aim_orientation(pred.v_in, [pred.x_hp, self.geom.radius], s.aim)
                .map_or(phi_init, |p| stroke::within_swing(p, phi_init, zeta))
        } else {
            phi_init
        };
        let t_thr = stroke::swing_time(phi_des, phi_init, zeta, s.t_hit_prime);
        let [bx, by, bvx, bvy] = est.unwrap_or([f64::NAN; 4]);
        let mut v = [f64::NAN; port::N_SENSORS];
        v[port::X_HP] = pred.x_hp;
        v[port::B_REACHABLE] = pred.b_reachable;
        v[port::B_TIM] = pred.b_tim;
        v[port::BALL_X] = bx;
        v[port::BALL_Y] = by;
        v[port::BALL_VX] = bvx;
        v[port::BALL_VY] = bvy;
        v[port::TRACKED] = if est.is_some() { 1.0 } else { -1.0 };
        v[port::RACKET_X] = self.racket.x;
        v[port::RACKET_Y] = self.racket.y;
        v[port::RACKET_PHI] = self.racket.phi;
        v[port::PHI_DES] = phi_des;
        v[port::T_THR] = t_thr;
        for (o, v) in out.iter_mut().zip(v) {
            *o = v;
        }
    }

    fn act(&mut self, motors: &[f64]) {
        self.cmd = if self.arm_driven {
            RacketPose {
                x: motors[port::X_EEF],
                y: motors[port::Y_EEF],
                phi: motors[port::PHI_EEF],
            }
        } else {
            self.cfg.clamp_command(motors, self.cmd)
        };
    }

    fn advance(&mut self, dt: f64) -> Result<(), WorldError> {
        if !(dt.is_finite() && dt > 0.0 && dt <= 10.0) {
            return Err(WorldError::usage(format!(
                "plane world: advance(dt) needs 0 < dt <= 10 s, got {dt}"
            )));
        }
        self.t_req += dt;
        let target = (self.t_req / self.h).round() as u64;
        self.ramp_from = self.drive;
        self.ramp = (self.steps, target);
        while self.steps < target {
            self.substep();
        }
        Ok(())
    }

    fn time(&self) -> f64 {
        self.t
    }

    fn duration(&self) -> Option<f64> {
        self.cfg.duration
    }

    fn drain_events(&mut self, out: &mut Vec<WorldEvent>) {
        out.append(&mut self.events);
    }

    fn truth_names(&self) -> Vec<&'static str> {
        port::truth::NAMES.to_vec()
    }

    fn truth(&self, out: &mut [f64]) {
        let (p, v) = self.ball_truth();
        let crossing = predict::time_to_impact(p[1], v[1], -self.a_y, self.cfg.ball.radius);
        let x_cross = crossing.map_or(f64::NAN, |t| p[0] + v[0] * t);
        use port::truth as k;
        out[k::BALL_X] = p[0];
        out[k::BALL_Y] = p[1];
        out[k::BALL_VX] = v[0];
        out[k::BALL_VY] = v[1];
        out[k::X_CROSS] = x_cross;
        out[k::T_CROSS] = crossing.unwrap_or(f64::NAN);
        out[k::X_MEAS] = self.last_meas[0];
        out[k::Y_MEAS] = self.last_meas[1];
        out[k::T_MEAS] = self.last_meas_t;
        out[k::HITS] = self.hits as f64;
        out[k::RACKET_X] = self.racket.x;
        out[k::RACKET_Y] = self.racket.y;
        out[k::RACKET_PHI] = self.racket.phi;
        // The centre's velocity along the face normal: what drives the ball.
        out[k::RACKET_NORMAL_SPEED] = self.normal_speed_at([self.racket.x, self.racket.y]);
    }
}
