//! Typed world events: what happened, with its numbers, as rapier's
//! `CollisionEvent` is a value and not a line of text.
//!
//! A world pushes a [`WorldEvent`] — a time and an [`EventKind`] — and every reader
//! takes the typed form: the campaign reads a hit's speeds off [`Hit`], traces store
//! the kind as JSON beside its text (`data`), `dfc events --json` prints it, the live
//! view sends it. The text people read is the kind's [`Display`](fmt::Display), the
//! same words the worlds have always written, so traces of earlier versions and the
//! golden files still agree with it.

use std::fmt;

use serde::{Deserialize, Serialize};

/// Something that happened in a world, at world time `t` (s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorldEvent {
    /// World time of the event, s.
    pub t: f64,
    /// What happened, with its data.
    pub kind: EventKind,
}

impl WorldEvent {
    /// An event of `kind` at `t`.
    pub fn new(t: f64, kind: impl Into<EventKind>) -> Self {
        Self {
            t,
            kind: kind.into(),
        }
    }
    /// Short event name: `launched`, `caught`, `hit`, `lost`, ...
    pub fn name(&self) -> &str {
        self.kind.name()
    }
    /// The human-readable detail (positions, speeds).
    pub fn detail(&self) -> String {
        self.kind.to_string()
    }
    /// The hit, when this is the plane's `hit`.
    pub fn hit(&self) -> Option<&Hit> {
        self.kind.hit()
    }
}

/// What happened, by the world it happened in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "world", rename_all = "snake_case")]
pub enum EventKind {
    /// The catching world (thesis ch. 3).
    Catching(CatchingEvent),
    /// The inclined plane of the hitting task (ch. 4).
    Plane(PlaneEvent),
    /// The CoRA arm's link.
    Robot(RobotEvent),
    /// An event of a world outside this crate (a replay, a user's world): a name
    /// and its text.
    Other {
        /// Event name.
        name: String,
        /// Free-form detail.
        detail: String,
    },
}

impl EventKind {
    /// The event's name, as traces and `dfc events` show it.
    pub fn name(&self) -> &str {
        match self {
            Self::Catching(e) => e.name(),
            Self::Plane(e) => e.name(),
            Self::Robot(e) => e.name(),
            Self::Other { name, .. } => name,
        }
    }
    /// The hit, when this is the plane's `hit`.
    pub fn hit(&self) -> Option<&Hit> {
        match self {
            Self::Plane(PlaneEvent::Hit(h)) => Some(h),
            _ => None,
        }
    }
}

impl fmt::Display for EventKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Catching(e) => e.fmt(f),
            Self::Plane(e) => e.fmt(f),
            Self::Robot(e) => e.fmt(f),
            Self::Other { detail, .. } => f.write_str(detail),
        }
    }
}

/// Events of the catching world. Positions in m, speeds in m/s.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
#[allow(missing_docs)] // each variant's doc names its fields and their units
pub enum CatchingEvent {
    /// The ball was thrown from `(x, z)`.
    Launched { x: f64, z: f64 },
    /// The vision system can predict a catch point (m) for the first time, or again.
    Detected { catch_point: f64 },
    /// The ball was sent straight up from height `z` at `speed`.
    Reflected { z: f64, speed: f64 },
    /// The ball was pushed sideways by `shift`; `to` is the new catch point, when the
    /// ball was still falling towards the basket.
    Deviated { shift: f64, to: Option<f64> },
    /// The ball crossed the basket height at `x`, over the basket at `basket_x`.
    Caught { x: f64, basket_x: f64 },
    /// The ball crossed the basket height at `x`, away from the basket at `basket_x`.
    Missed { x: f64, basket_x: f64 },
    /// The ball left the view at height `z` going up.
    Lost { z: f64 },
    /// `arm.x_cmd` asked for `cmd`, outside the reach `[lo, hi]`; the arm went to `x`.
    Unreachable { cmd: f64, x: f64, lo: f64, hi: f64 },
}

impl CatchingEvent {
    fn name(&self) -> &'static str {
        match self {
            Self::Launched { .. } => "launched",
            Self::Detected { .. } => "detected",
            Self::Reflected { .. } => "reflected",
            Self::Deviated { .. } => "deviated",
            Self::Caught { .. } => "caught",
            Self::Missed { .. } => "missed",
            Self::Lost { .. } => "lost",
            Self::Unreachable { .. } => "unreachable",
        }
    }
}

impl fmt::Display for CatchingEvent {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::Launched { x, z } => write!(f, "x = {x:.3} m, z = {z:.3} m"),
            Self::Detected { catch_point } => {
                write!(f, "catchable, catch point {catch_point:.3} m")
            }
            Self::Reflected { z, speed } => {
                write!(f, "at z = {z:.3} m, {speed:.2} m/s straight up")
            }
            Self::Deviated { shift, to } => write!(
                f,
                "catch point shifted by {shift:+.3} m to {:.3} m",
                to.unwrap_or(f64::NAN)
            ),
            Self::Caught { x, basket_x } | Self::Missed { x, basket_x } => {
                write!(f, "ball at x = {x:.3} m, basket at {basket_x:.3} m")
            }
            Self::Lost { z } => write!(f, "left the view at z = {z:.3} m"),
            Self::Unreachable { cmd, x, lo, hi } => write!(
                f,
                "arm.x_cmd = {cmd:.3} m clamped to {x:.3} m (reach [{lo:.3}, {hi:.3}] m)"
            ),
        }
    }
}

/// A surface of the plane the ball bounced off (not the racket: that is a [`Hit`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Border {
    /// The left border.
    Left,
    /// The right border.
    Right,
    /// The top border.
    Top,
    /// Obstacle number `i` of the world file (a reflecting one).
    Obstacle(usize),
}

impl fmt::Display for Border {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Left => f.write_str("left border"),
            Self::Right => f.write_str("right border"),
            Self::Top => f.write_str("top border"),
            Self::Obstacle(i) => write!(f, "obstacle {i}"),
        }
    }
}

/// The racket met the ball (thesis sec. 4.2.4, Table 4.1). Plane frame Σ_P: m,
/// m/s, degrees where the name says.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hit {
    /// Ball centre at the contact.
    pub x: f64,
    /// Ball centre at the contact.
    pub y: f64,
    /// Racket centre at the contact.
    pub racket_x: f64,
    /// Racket centre at the contact.
    pub racket_y: f64,
    /// Azimuth of the racket's face normal, °.
    pub racket_phi_deg: f64,
    /// Where the arm had placed the racket (the motor command, before the swing).
    pub placed_x: f64,
    /// Where the arm had placed the racket.
    pub placed_y: f64,
    /// Ball centre's offset from the racket centre along the face, mm (Table 4.1's
    /// ball ↔ racket deviation).
    pub deviation_mm: f64,
    /// The time-to-impact the world last predicted, carried to the hit, s: negative
    /// when the ball centre had passed s_d (the racket was late). `None` when the
    /// world had made no prediction for this ball.
    pub b_tim: Option<f64>,
    /// The racket face's speed along its normal at the contact point.
    pub face_speed: f64,
    /// Ball speed before the contact.
    pub speed_in: f64,
    /// Ball speed after the contact.
    pub speed_out: f64,
    /// Ball velocity before the contact.
    pub v_in: [f64; 2],
    /// Ball velocity after the contact.
    pub v_out: [f64; 2],
    /// The racket's turn rate φ̇ at the contact, °/s (negative: turning toward
    /// φ_init − ζ, the swing's way).
    #[serde(default)]
    pub turn_rate_deg: f64,
    /// The fastest forward turn (−φ̇, toward φ_init − ζ) since the hit or launch
    /// before, °/s: the swing's peak, so `−turn_rate_deg / peak_turn_rate_deg` is 1
    /// for a hit at peak speed (Fig. 4.19). Not in the text, which keeps the words
    /// of earlier versions.
    #[serde(default)]
    pub peak_turn_rate_deg: f64,
}

/// Events of the inclined plane. Positions in Σ_P, m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
#[allow(missing_docs)] // each variant's doc names its fields and their units
pub enum PlaneEvent {
    /// A ball was put on the plane at `(x, y)` with `speed` (m/s) towards
    /// `angle_deg` (° from the x axis).
    Launched {
        x: f64,
        y: f64,
        speed: f64,
        angle_deg: f64,
    },
    /// The racket hit the ball.
    Hit(Hit),
    /// The ball bounced off a border or a reflecting obstacle at `(x, y)`.
    Reflected { surface: Border, x: f64, y: f64 },
    /// The ball was turned by deviating obstacle number `obstacle` at `(x, y)`.
    Deviated { obstacle: usize, x: f64, y: f64 },
    /// The ball crossed the hitting line at `x_cross`, inside a safety margin, and
    /// left the plane at `x`; a new one comes (the sequence goes on).
    Reinjected { x: f64, x_cross: f64 },
    /// The ball left the plane at `x`; `x_cross` is where it crossed the hitting line
    /// when it did (a miss), `None` when it never reached the line.
    Lost { x: f64, x_cross: Option<f64> },
}

impl PlaneEvent {
    fn name(&self) -> &'static str {
        match self {
            Self::Launched { .. } => "launched",
            Self::Hit(_) => "hit",
            Self::Reflected { .. } => "reflected",
            Self::Deviated { .. } => "deviated",
            Self::Reinjected { .. } => "reinjected",
            Self::Lost { .. } => "lost",
        }
    }
}

impl fmt::Display for PlaneEvent {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Launched {
                x,
                y,
                speed,
                angle_deg,
            } => write!(
                f,
                "x={x:.3} y={y:.3} speed={speed:.3} angle_deg={angle_deg:.1}"
            ),
            Self::Hit(h) => h.fmt(f),
            Self::Reflected { surface, x, y } => write!(f, "{surface} x={x:.3} y={y:.3}"),
            Self::Deviated { obstacle, x, y } => {
                write!(f, "obstacle {obstacle} x={x:.3} y={y:.3}")
            }
            Self::Reinjected { x, x_cross } => {
                write!(f, "x={x:.4} x_cross={x_cross:.4} (lost in a safety margin)")
            }
            Self::Lost { x, x_cross } => {
                write!(f, "x={x:.3}")?;
                if let Some(xc) = x_cross {
                    write!(f, " x_cross={xc:.4}")?;
                }
                Ok(())
            }
        }
    }
}

impl fmt::Display for Hit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "x={:.4} y={:.4} racket_x={:.4} racket_y={:.4} racket_phi_deg={:.2} \
             placed_x={:.4} placed_y={:.4} deviation_mm={:.2}",
            self.x,
            self.y,
            self.racket_x,
            self.racket_y,
            self.racket_phi_deg,
            self.placed_x,
            self.placed_y,
            self.deviation_mm
        )?;
        if let Some(b) = self.b_tim {
            write!(f, " b_tim={b:.4}")?;
        }
        write!(
            f,
            " face_speed={:.3} speed_in={:.3} speed_out={:.3} \
             vx_in={:.3} vy_in={:.3} vx_out={:.3} vy_out={:.3}",
            self.face_speed,
            self.speed_in,
            self.speed_out,
            self.v_in[0],
            self.v_in[1],
            self.v_out[0],
            self.v_out[1]
        )
    }
}

/// Events of the CoRA arm's link.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
#[allow(missing_docs)] // each variant's doc names its fields and their units
pub enum RobotEvent {
    /// `modules` modules were homed and checked in `seconds` (s) and stand at the
    /// start pose.
    Ready { modules: usize, seconds: f64 },
    /// The link stopped the arm; `message` says why.
    Halted { message: String },
}

impl RobotEvent {
    fn name(&self) -> &'static str {
        match self {
            Self::Ready { .. } => "cora.ready",
            Self::Halted { .. } => "cora.halted",
        }
    }
}

impl fmt::Display for RobotEvent {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Ready { modules, seconds } => write!(
                f,
                "{modules} modules homed and checked in {seconds:.2} s, at the start pose"
            ),
            Self::Halted { message } => f.write_str(message),
        }
    }
}

impl From<CatchingEvent> for EventKind {
    fn from(e: CatchingEvent) -> Self {
        Self::Catching(e)
    }
}

impl From<PlaneEvent> for EventKind {
    fn from(e: PlaneEvent) -> Self {
        Self::Plane(e)
    }
}

impl From<RobotEvent> for EventKind {
    fn from(e: RobotEvent) -> Self {
        Self::Robot(e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hit() -> Hit {
        Hit {
            x: 0.01234,
            y: 0.0301,
            racket_x: 0.0102,
            racket_y: 0.0,
            racket_phi_deg: 88.123,
            placed_x: 0.011,
            placed_y: -0.002,
            deviation_mm: 2.345,
            b_tim: Some(-0.0125),
            face_speed: 0.1234,
            speed_in: 0.7161,
            speed_out: 0.6012,
            v_in: [0.1, -0.7],
            v_out: [0.09, 0.59],
            turn_rate_deg: -20.0,
            peak_turn_rate_deg: 25.0,
        }
    }

    #[test]
    fn the_text_is_the_words_the_worlds_wrote() {
        let e = WorldEvent::new(1.0, PlaneEvent::Hit(hit()));
        assert_eq!(e.name(), "hit");
        assert_eq!(
            e.detail(),
            "x=0.0123 y=0.0301 racket_x=0.0102 racket_y=0.0000 racket_phi_deg=88.12 \
             placed_x=0.0110 placed_y=-0.0020 deviation_mm=2.35 b_tim=-0.0125 \
             face_speed=0.123 speed_in=0.716 speed_out=0.601 \
             vx_in=0.100 vy_in=-0.700 vx_out=0.090 vy_out=0.590"
        );
        let lost = PlaneEvent::Lost {
            x: 0.1,
            x_cross: None,
        };
        assert_eq!(lost.to_string(), "x=0.100");
        let r = PlaneEvent::Reflected {
            surface: Border::Obstacle(2),
            x: 0.1,
            y: 0.2,
        };
        assert_eq!(r.to_string(), "obstacle 2 x=0.100 y=0.200");
        let d = CatchingEvent::Deviated {
            shift: 0.1,
            to: None,
        };
        assert_eq!(d.to_string(), "catch point shifted by +0.100 m to NaN m");
    }

    #[test]
    fn kinds_survive_json_and_name_their_world() {
        let kinds: Vec<EventKind> = vec![
            PlaneEvent::Hit(hit()).into(),
            PlaneEvent::Lost {
                x: 0.1,
                x_cross: Some(0.2),
            }
            .into(),
            PlaneEvent::Reflected {
                surface: Border::Left,
                x: -0.3,
                y: 0.1,
            }
            .into(),
            CatchingEvent::Caught {
                x: 0.5,
                basket_x: 0.49,
            }
            .into(),
            RobotEvent::Halted {
                message: "cora: no answer".into(),
            }
            .into(),
            EventKind::Other {
                name: "ping".into(),
                detail: "v = 3 m/s".into(),
            },
        ];
        for k in kinds {
            let json = serde_json::to_string(&k).unwrap();
            assert!(json.starts_with("{\"world\":"), "{json}");
            let back: EventKind = serde_json::from_str(&json).unwrap();
            assert_eq!(back, k, "{json}");
        }
        let json = serde_json::to_string(&EventKind::from(PlaneEvent::Hit(hit()))).unwrap();
        assert!(json.starts_with("{\"world\":\"plane\",\"event\":\"hit\",\"x\":"));
    }
}
