//! World and scenario files of the inclined plane (`worlds/plane.toml`,
//! `worlds/plane/*.toml`).
//!
//! Every number of the world lives in these files; the code only checks them. Unknown
//! keys are errors (a typo must not silently fall back to a default), and every
//! check names the file and the key it is about.

use std::path::Path;

use serde::Deserialize;

use super::physics::RacketPose;
use crate::world::{WorldError, files};

/// A value that is either fixed or drawn uniformly from `[lo, hi]` at each launch.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum Draw {
    /// Always this value.
    Fixed(f64),
    /// Uniform in `[lo, hi]`.
    Uniform([f64; 2]),
}

impl Draw {
    /// `(lo, hi)`; equal for a fixed value.
    pub fn bounds(&self) -> (f64, f64) {
        match *self {
            Draw::Fixed(v) => (v, v),
            Draw::Uniform([a, b]) => (a, b),
        }
    }
}

/// `[physics]`: the rapier integration.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhysicsConfig {
    /// Physics sub-step rate, Hz.
    pub rate_hz: f64,
    /// rapier's `length_unit` (typical object size, m).
    pub length_unit: f64,
    /// Gravitational acceleration, m/s².
    pub gravity: f64,
    /// Integrate the ball in closed form on sub-steps where it cannot touch any
    /// surface, and call rapier only near one (default true; docs/plane.md,
    /// "Speed"). `false`: rapier steps every sub-step.
    #[serde(default = "yes")]
    pub free_flight: bool,
}

/// `[plane]`: geometry of the inclined plane, in the plane frame Σ_P (x along the
/// hitting line, origin at its centre; y up the slope, the hitting line at y = 0).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlaneGeometry {
    /// Inclination α, degrees.
    pub inclination_deg: f64,
    /// Width between the side borders, m.
    pub width: f64,
    /// Distance from the hitting line up to the top border, m.
    pub length: f64,
    /// Distance of the bottom edge below the hitting line, m.
    pub bottom: f64,
    /// Distance of the base line below the hitting line, m.
    pub base_line: f64,
    /// Width of the safety margin at each end of the hitting line, m.
    pub safety_margin: f64,
    /// Restitution of the side and top borders.
    pub border_restitution: f64,
}

/// `[ball]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BallConfig {
    /// Radius r_b, m.
    pub radius: f64,
    /// Mass m_b, kg.
    pub mass: f64,
    /// Restitution of the ball (with a border the larger of the two restitutions
    /// wins, with the racket the smaller).
    pub restitution: f64,
    /// Rolling-resistance coefficient `C_rr` of the ball on the plane: a force
    /// `C_rr·m·g·cos α` against the motion at the contact, which slows a rolling
    /// sphere's centre by `5/7·C_rr·g·cos α` (default 0: lossless rolling).
    #[serde(default)]
    pub rolling_resistance: f64,
}

/// `[racket]`: the kinematic racket driven by the motor ports.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RacketConfig {
    /// Diameter of the racket disk (its length seen from the top), m.
    pub diameter: f64,
    /// Thickness of the racket, m.
    pub thickness: f64,
    /// Restitution of the racket.
    pub restitution: f64,
    /// Distance from the wrist to the racket centre along the hand, m: the radius
    /// of the arc a stroke sweeps the racket through (`hand`, eqs. 4.13–4.18).
    /// 0 turns the racket about its own centre.
    #[serde(default)]
    pub lever: f64,
    /// Largest speed of the commanded racket position (the wrist), m/s.
    pub max_speed: f64,
    /// Largest turning rate, degrees per second.
    pub max_turn_rate_deg: f64,
    /// Pose at the start: x (m) on the base line, racket normal azimuth (degrees).
    pub start_x: f64,
    /// Start azimuth of the racket normal, degrees.
    pub start_phi_deg: f64,
}

/// `[launch]`: how the ball is injected.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LaunchConfig {
    /// Launch speed, m/s.
    pub speed: Draw,
    /// Launch angle from the plane's x axis, degrees (90° = straight up the slope).
    pub angle_deg: Draw,
    /// Launch x, m.
    pub x: Draw,
    /// Launch y, m (above the hitting line).
    pub y: f64,
    /// Delay before the first launch and before each relaunch, s.
    pub delay: f64,
    /// Relaunch after the ball is lost.
    pub relaunch: bool,
    /// A ball lost after crossing the hitting line inside a safety margin is
    /// re-injected (a new launch `delay` s later, `reinjected` event instead of
    /// `lost`), also when `relaunch = false`: the sequence mode of sec. 4.3.1's
    /// statistics (default false).
    #[serde(default)]
    pub margin_reinject: bool,
}

/// `[camera]`: pinhole camera (A.1–A.6).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraConfig {
    /// Image width, pixels.
    pub width_px: u32,
    /// Image height, pixels.
    pub height_px: u32,
    /// Focal length times pixel density, `f·i_x = f·i_y`, pixels.
    pub focal_px: f64,
    /// Principal point `[o_x, o_y]`, pixels.
    pub principal_px: [f64; 2],
    /// Frames per second.
    pub frame_rate_hz: f64,
    /// Standard deviation of the detected ball centre, pixels (per axis).
    pub pixel_noise_px: f64,
    /// Time from a frame's exposure to its measurement reaching the filters, s
    /// (the filters use the frame's own time stamp; default 0).
    #[serde(default)]
    pub latency: f64,
    /// Probability that a frame yields no measurement (default 0).
    #[serde(default)]
    pub drop_rate: f64,
    /// Pan ψ_p, degrees.
    pub pan_deg: f64,
    /// Tilt ψ_t (down from the horizontal), degrees.
    pub tilt_deg: f64,
    /// Camera centre in the world frame Σ_W (robot base), m.
    pub position: [f64; 3],
    /// Offset ℓ of the plane origin in the world frame, m (A.3).
    pub plane_offset: [f64; 3],
}

/// `[kalman]`: tuning of the two filters (Table A.1).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KalmanConfig {
    /// σ_a,x, m/s².
    pub sigma_a_x: f64,
    /// σ_a,y, m/s².
    pub sigma_a_y: f64,
    /// σ_z,x, m.
    pub sigma_z_x: f64,
    /// σ_z,y, m.
    pub sigma_z_y: f64,
    /// L_x, m² (A.24).
    pub p0_x: f64,
    /// L_y, m² (A.27).
    pub p0_y: f64,
    /// Measurements after a reset before predictions are published.
    pub min_frames: u32,
    /// Time without a measurement after which the track is dropped, s.
    pub lost_after: f64,
    /// Validation gate: a frame whose normalised innovation (χ², 2 degrees of
    /// freedom, summed over both axes) exceeds this is off the filter's course.
    #[serde(default = "KalmanConfig::default_gate")]
    pub gate: f64,
    /// Consecutive frames off course after which the ball is taken to have changed
    /// course (a border, an obstacle): the filters restart from those frames.
    #[serde(default = "KalmanConfig::default_gate_frames")]
    pub gate_frames: u32,
}

/// Most frames `kalman.gate_frames` may ask for (the world keeps them in a fixed buffer).
pub const MAX_GATE_FRAMES: u32 = 8;

impl KalmanConfig {
    /// χ²₂ at p = 0.001 (choice: a frame on course is taken for a change of course
    /// once in a thousand frames, and `gate_frames` of them in a row almost never).
    pub const fn default_gate() -> f64 {
        13.82
    }

    /// (choice) Two frames: one noisy or mis-detected frame is not a change of course.
    pub const fn default_gate_frames() -> u32 {
        2
    }
}

/// `[predict]`: hitting-point prediction (sec. 4.1.2).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PredictConfig {
    /// Length L of the heading segment s_h, m.
    pub heading_length: f64,
}

/// `[stroke]`: the stroke rule (sec. 4.2.4).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StrokeConfig {
    /// φ_init, degrees.
    pub phi_init_deg: f64,
    /// Movement range ζ of φ_eef, degrees.
    pub zeta_deg: f64,
    /// Pre-selected cycle time T'_hit, s (4.22).
    pub t_hit_prime: f64,
    /// Point in the plane frame the ball is sent toward after a hit, m.
    pub aim: [f64; 2],
}

/// An obstacle's effect, which names its events.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObstacleKind {
    /// Sends the ball back up (`reflected` events).
    Reflect,
    /// Changes the ball's course (`deviated` events).
    Deviate,
}

/// A circle obstacle.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CircleShape {
    /// Centre in the plane frame, m.
    pub center: [f64; 2],
    /// Radius, m.
    pub radius: f64,
}

/// `[[obstacle]]` of a scenario: a static wall segment or a post.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleConfig {
    /// Its effect.
    pub kind: ObstacleKind,
    /// A wall from `segment[0]` to `segment[1]` (plane frame, m).
    pub segment: Option<[[f64; 2]; 2]>,
    /// Half thickness of a wall, m.
    #[serde(default = "default_half_thickness")]
    pub half_thickness: f64,
    /// A round post.
    pub circle: Option<CircleShape>,
    /// Restitution (default 1).
    #[serde(default = "one")]
    pub restitution: f64,
}

fn yes() -> bool {
    true
}
fn default_half_thickness() -> f64 {
    0.005
}
fn one() -> f64 {
    1.0
}

/// The world file `worlds/plane.toml`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlaneConfig {
    /// `[physics]`.
    pub physics: PhysicsConfig,
    /// `[plane]`.
    pub plane: PlaneGeometry,
    /// `[ball]`.
    pub ball: BallConfig,
    /// `[racket]`.
    pub racket: RacketConfig,
    /// `[launch]`.
    pub launch: LaunchConfig,
    /// `[camera]`.
    pub camera: CameraConfig,
    /// `[kalman]`.
    pub kalman: KalmanConfig,
    /// `[predict]`.
    pub predict: PredictConfig,
    /// `[stroke]`.
    pub stroke: StrokeConfig,
    /// Obstacles (normally from a scenario file).
    #[serde(default, rename = "obstacle")]
    pub obstacles: Vec<ObstacleConfig>,
    /// How long a run lasts, s, when nobody says (`dfc run` without
    /// `--duration`); normally from a scenario file.
    #[serde(default)]
    pub duration: Option<f64>,
}

/// A scenario file `worlds/plane/NAME.toml`: overrides on top of the world file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// One line saying what the scenario shows.
    pub description: Option<String>,
    /// Inclination override, degrees.
    pub inclination_deg: Option<f64>,
    /// Launch override (the whole table).
    pub launch: Option<LaunchConfig>,
    /// How long the scenario takes to play out, s (`dfc run` runs this long
    /// unless told `--duration`).
    pub duration: Option<f64>,
    /// Restitution of the racket for this scenario (a weak hit: `reactivate`).
    pub racket_restitution: Option<f64>,
    /// Obstacles.
    #[serde(default, rename = "obstacle")]
    pub obstacles: Vec<ObstacleConfig>,
}

fn parse<T: serde::de::DeserializeOwned>(path: &Path, text: &str) -> Result<T, WorldError> {
    // The message names keys and lines, not the Rust types behind them.
    toml::from_str(text).map_err(|e| {
        WorldError::config(format!("{}: {}", path.display(), files::toml_message(&e)))
            .with_source(e)
    })
}

impl PlaneConfig {
    /// The racket's command rule, one for the plane's own racket and for the arm
    /// that drives it (`robot::world`): a non-finite command keeps `old`'s value,
    /// x is clamped to the hitting region and y to `[−bottom, 0]`.
    pub fn clamp_command(&self, motors: &[f64], old: RacketPose) -> RacketPose {
        use super::port;
        let g = &self.plane;
        let lim = g.width / 2.0 - g.safety_margin;
        let get = |i: usize, old: f64| {
            motors
                .get(i)
                .copied()
                .filter(|v| v.is_finite())
                .unwrap_or(old)
        };
        RacketPose {
            x: get(port::X_EEF, old.x).clamp(-lim, lim),
            y: get(port::Y_EEF, old.y).clamp(-g.bottom, 0.0),
            phi: get(port::PHI_EEF, old.phi),
        }
    }

    /// `from` moved toward `goal` for `dt` seconds: the centre at most at
    /// `racket.max_speed`, φ at most at `racket.max_turn_rate_deg` (the racket's
    /// follow rule, one for both drivers).
    pub fn follow(&self, from: RacketPose, goal: RacketPose, dt: f64) -> RacketPose {
        let r = &self.racket;
        let (dx, dy) = (goal.x - from.x, goal.y - from.y);
        let d = dx.hypot(dy);
        let max = r.max_speed * dt;
        let f = if d > max { max / d } else { 1.0 };
        let max_phi = r.max_turn_rate_deg.to_radians() * dt;
        RacketPose {
            x: from.x + dx * f,
            y: from.y + dy * f,
            phi: from.phi + (goal.phi - from.phi).clamp(-max_phi, max_phi),
        }
    }

    /// Parse a world file's text (`origin` names it in errors) and check it.
    pub fn from_toml(origin: &Path, text: &str) -> Result<Self, WorldError> {
        let cfg: PlaneConfig = parse(origin, text)?;
        cfg.validate(origin)?;
        Ok(cfg)
    }

    /// Read and check a world file (a user's own, else the shipped one), then
    /// apply a scenario (a name, or a path to a `.toml` file; see
    /// [`files`](crate::world::files)).
    pub fn load(world_file: Option<&Path>, scenario: Option<&str>) -> Result<Self, WorldError> {
        let world = files::PLANE.world(world_file)?;
        let origin = Path::new(&world.origin);
        let mut cfg = Self::from_toml(origin, &world.text)?;
        if let Some(s) = scenario {
            let sc = files::PLANE.scenario(s, world_file)?;
            let origin = Path::new(&sc.origin);
            cfg.apply(parse(origin, &sc.text)?);
            cfg.validate(origin)?;
        }
        Ok(cfg)
    }

    /// Apply a scenario's overrides.
    pub fn apply(&mut self, sc: ScenarioFile) {
        if let Some(a) = sc.inclination_deg {
            self.plane.inclination_deg = a;
        }
        if let Some(l) = sc.launch {
            self.launch = l;
        }
        if let Some(d) = sc.duration {
            self.duration = Some(d);
        }
        if let Some(e) = sc.racket_restitution {
            self.racket.restitution = e;
        }
        self.obstacles.extend(sc.obstacles);
    }

    /// Check every value; the first violation is returned, naming `origin` and the key.
    pub fn validate(&self, origin: &Path) -> Result<(), WorldError> {
        let o = origin.display();
        let bad = |key: &str, why: &str| Err(WorldError::config(format!("{o}: `{key}` {why}")));
        let pos = |key: &str, v: f64| -> Result<(), WorldError> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                bad(key, &format!("must be a positive number, got {v}"))
            }
        };
        let nonneg = |key: &str, v: f64| -> Result<(), WorldError> {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                bad(key, &format!("must be a non-negative number, got {v}"))
            }
        };
        let unit = |key: &str, v: f64| -> Result<(), WorldError> {
            if (0.0..=1.0).contains(&v) {
                Ok(())
            } else {
                bad(key, &format!("must lie in [0, 1], got {v}"))
            }
        };
        let p = &self.physics;
        pos("physics.rate_hz", p.rate_hz)?;
        if p.rate_hz > 1.0e5 {
            return bad("physics.rate_hz", "is absurd (above 100 kHz)");
        }
        pos("physics.length_unit", p.length_unit)?;
        pos("physics.gravity", p.gravity)?;
        let g = &self.plane;
        if !(g.inclination_deg > 0.0 && g.inclination_deg < 60.0) {
            return bad(
                "plane.inclination_deg",
                &format!(
                    "must lie in (0, 60) degrees for rolling without slip, got {}",
                    g.inclination_deg
                ),
            );
        }
        pos("plane.width", g.width)?;
        pos("plane.length", g.length)?;
        pos("plane.bottom", g.bottom)?;
        nonneg("plane.base_line", g.base_line)?;
        if g.base_line >= g.bottom {
            return bad("plane.base_line", "must lie above the bottom edge");
        }
        nonneg("plane.safety_margin", g.safety_margin)?;
        if 2.0 * g.safety_margin >= g.width {
            return bad(
                "plane.safety_margin",
                "leaves no hitting region (2 × margin ≥ width)",
            );
        }
        unit("plane.border_restitution", g.border_restitution)?;
        let b = &self.ball;
        pos("ball.radius", b.radius)?;
        pos("ball.mass", b.mass)?;
        unit("ball.restitution", b.restitution)?;
        nonneg("ball.rolling_resistance", b.rolling_resistance)?;
        let tan_alpha = g.inclination_deg.to_radians().tan();
        if b.rolling_resistance >= tan_alpha {
            return bad(
                "ball.rolling_resistance",
                &format!(
                    "must be below tan(inclination) = {tan_alpha:.3}, else the ball \
                     stops on the slope, got {}",
                    b.rolling_resistance
                ),
            );
        }
        if 2.0 * b.radius >= g.width.min(g.length) {
            return bad("ball.radius", "is too large for the plane");
        }
        let r = &self.racket;
        pos("racket.diameter", r.diameter)?;
        pos("racket.thickness", r.thickness)?;
        unit("racket.restitution", r.restitution)?;
        nonneg("racket.lever", r.lever)?;
        if r.lever > 2.0 {
            return bad("racket.lever", "is absurd (more than 2 m from the wrist)");
        }
        pos("racket.max_speed", r.max_speed)?;
        pos("racket.max_turn_rate_deg", r.max_turn_rate_deg)?;
        if !r.start_x.is_finite() || r.start_x.abs() > g.width / 2.0 {
            return bad("racket.start_x", "must lie on the plane");
        }
        if !r.start_phi_deg.is_finite() {
            return bad("racket.start_phi_deg", "must be a number");
        }
        let l = &self.launch;
        let range = |key: &str, d: Draw, lo: f64, hi: f64| -> Result<(), WorldError> {
            let (a, b) = d.bounds();
            if !(a.is_finite() && b.is_finite()) || a > b {
                return bad(
                    key,
                    &format!("must be a number or [lo, hi] with lo ≤ hi, got {d:?}"),
                );
            }
            if a < lo || b > hi {
                return bad(key, &format!("must lie in [{lo}, {hi}], got {d:?}"));
            }
            Ok(())
        };
        range("launch.speed", l.speed, 0.0, 10.0)?;
        if l.speed.bounds().0 <= 0.0 {
            return bad("launch.speed", "must be positive");
        }
        range("launch.angle_deg", l.angle_deg, 0.0, 180.0)?;
        let half = g.width / 2.0 - b.radius;
        range("launch.x", l.x, -half, half)?;
        if !(l.y.is_finite() && l.y > b.radius && l.y < g.length - b.radius) {
            return bad(
                "launch.y",
                "must put the ball above the hitting line, on the plane",
            );
        }
        nonneg("launch.delay", l.delay)?;
        let c = &self.camera;
        if c.width_px == 0 || c.height_px == 0 || c.width_px > 100_000 || c.height_px > 100_000 {
            return bad(
                "camera.width_px/height_px",
                "must be between 1 and 100000 pixels",
            );
        }
        pos("camera.focal_px", c.focal_px)?;
        pos("camera.frame_rate_hz", c.frame_rate_hz)?;
        // A frame is taken on a physics sub-step: a faster camera takes no more.
        if c.frame_rate_hz > self.physics.rate_hz {
            return bad(
                "camera.frame_rate_hz",
                "must not exceed physics.rate_hz (a frame is taken on a physics sub-step)",
            );
        }
        nonneg("camera.pixel_noise_px", c.pixel_noise_px)?;
        nonneg("camera.latency", c.latency)?;
        if c.latency > 1.0 {
            return bad("camera.latency", "is absurd (more than 1 s)");
        }
        if !(0.0..1.0).contains(&c.drop_rate) {
            return bad(
                "camera.drop_rate",
                &format!("must lie in [0, 1), got {}", c.drop_rate),
            );
        }
        for (key, v) in [
            ("camera.principal_px", c.principal_px.as_slice()),
            ("camera.position", c.position.as_slice()),
            ("camera.plane_offset", c.plane_offset.as_slice()),
        ] {
            if v.iter().any(|x| !x.is_finite()) {
                return bad(key, "must hold finite numbers");
            }
        }
        if !(c.pan_deg.is_finite() && c.tilt_deg.is_finite()) {
            return bad("camera.pan_deg/tilt_deg", "must be numbers");
        }
        let k = &self.kalman;
        pos("kalman.sigma_a_x", k.sigma_a_x)?;
        pos("kalman.sigma_a_y", k.sigma_a_y)?;
        pos("kalman.sigma_z_x", k.sigma_z_x)?;
        pos("kalman.sigma_z_y", k.sigma_z_y)?;
        pos("kalman.p0_x", k.p0_x)?;
        pos("kalman.p0_y", k.p0_y)?;
        if k.min_frames == 0 {
            return bad("kalman.min_frames", "must be at least 1");
        }
        pos("kalman.lost_after", k.lost_after)?;
        pos("kalman.gate", k.gate)?;
        if k.gate_frames == 0 || k.gate_frames > MAX_GATE_FRAMES {
            return bad(
                "kalman.gate_frames",
                &format!("must be 1 to {MAX_GATE_FRAMES}"),
            );
        }
        pos("predict.heading_length", self.predict.heading_length)?;
        let s = &self.stroke;
        if !s.phi_init_deg.is_finite() {
            return bad("stroke.phi_init_deg", "must be a number");
        }
        pos("stroke.zeta_deg", s.zeta_deg)?;
        pos("stroke.t_hit_prime", s.t_hit_prime)?;
        if s.aim.iter().any(|x| !x.is_finite()) || s.aim[1] <= b.radius {
            return bad("stroke.aim", "must be a point above the hitting line");
        }
        if let Some(d) = self.duration
            && !(d.is_finite() && d > 0.0 && d <= 1.0e6)
        {
            return bad(
                "duration",
                &format!("must be a positive number of seconds, got {d}"),
            );
        }
        for (i, ob) in self.obstacles.iter().enumerate() {
            let key = format!("obstacle[{i}]");
            match (&ob.segment, &ob.circle) {
                (Some(seg), None) => {
                    if seg.iter().flatten().any(|v| !v.is_finite()) {
                        return bad(&key, "has a non-finite segment end");
                    }
                    let d =
                        ((seg[1][0] - seg[0][0]).powi(2) + (seg[1][1] - seg[0][1]).powi(2)).sqrt();
                    if d < 1e-3 {
                        return bad(&key, "segment is shorter than 1 mm");
                    }
                    pos(&format!("{key}.half_thickness"), ob.half_thickness)?;
                }
                (None, Some(c)) => {
                    if c.center.iter().any(|v| !v.is_finite()) {
                        return bad(&key, "has a non-finite circle centre");
                    }
                    pos(&format!("{key}.circle.radius"), c.radius)?;
                }
                _ => return bad(&key, "needs exactly one of `segment` or `circle`"),
            }
            unit(&format!("{key}.restitution"), ob.restitution)?;
        }
        Ok(())
    }
}
