//! Simulated PowerCube modules that answer the frames real ones answer, with
//! injectable faults.
//!
//! Each module has a CubeState word and a servo: commands move a set-point (FSTEP:
//! to a position in a time; FVEL: at a velocity; FRAMP: at TargetVel and
//! TargetAcc; all within MaxVel, MaxAcc and the position limits) along a ramp
//! (trapezoidal) profile: its speed changes by at most the acceleration, and a
//! motion to a position brakes in time to stop there (`v ≤ √(2 a d)`, RAMP_ACC,
//! RAMP_STEADY and RAMP_DEC in the state word); the joint follows the set-point
//! with a first-order lag; the gap is the following error (DeltaPos), and beyond
//! MaxDeltaPos the module sets TOW_ERROR and ERROR and halts, as a real one does.
//! Home takes `homing_time` (not homed → homing → HOME_OK at 0 rad); motion before
//! homing, while halted or in error is ignored (the ack says NOT_OK). With
//! SYNC_MOTION set, a step waits for the broadcast StartMotion (FULLBUFFER until
//! then). A step arriving during a step replaces it from the current set-point
//! (the streaming PowerCubeCtrl relies on; not confirmed on the hardware).
//!
//! Faults ([`Fault`]), each at a time or after a number of motion commands:
//! `no-answer` (the module works on but sends nothing), `error` (ERROR: reset
//! clears it), `power-fault` (POWERFAULT and ERROR: only a power cycle clears it),
//! `following-error` (the joint blocks; TOW_ERROR once the set-point moves on by
//! MaxDeltaPos) and `missing` (the module is not on the bus).
//!
//! [`SimTransport`] puts the modules on an in-process bus with a clock (virtual in
//! lock-step runs: every frame takes its bit time at the bitrate); [`serve`] answers
//! them over any transport, e.g. an [`SlcanAdapter`](super::can::slcan::SlcanAdapter)
//! on a pseudo-terminal.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

use serde::Deserialize;

use super::can::{BusLog, CanFrame, Logged, Transport, TransportError, frame_bits};
use super::clock::Clock;
use super::description::Robot;
use super::powercube::{
    Broadcast, Command, CubeState, Dio, Message, ModuleId, Motion, Param, ParamValue, Reply, Value,
    decode, encode, wire,
};

/// What goes wrong.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FaultKind {
    /// The module stops answering (it still obeys).
    NoAnswer,
    /// ERROR is set (a reset clears it).
    Error,
    /// POWERFAULT and ERROR (no reset clears them).
    PowerFault,
    /// The joint blocks: the following error grows until TOW_ERROR.
    FollowingError,
    /// The module is not on the bus.
    Missing,
}

impl FaultKind {
    /// The name on the command line and in fault files.
    pub fn name(self) -> &'static str {
        match self {
            Self::NoAnswer => "no-answer",
            Self::Error => "error",
            Self::PowerFault => "power-fault",
            Self::FollowingError => "following-error",
            Self::Missing => "missing",
        }
    }
    fn parse(s: &str) -> Option<Self> {
        [
            Self::NoAnswer,
            Self::Error,
            Self::PowerFault,
            Self::FollowingError,
            Self::Missing,
        ]
        .into_iter()
        .find(|k| k.name() == s)
    }
}

/// One injected fault.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fault {
    /// Module id.
    pub module: u8,
    /// What goes wrong.
    pub kind: FaultKind,
    /// From this time on the bus clock, s (default 0: from power-on).
    #[serde(default)]
    pub at: f64,
    /// Or: from the n-th motion command the module receives.
    #[serde(default)]
    pub after_motions: Option<u64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FaultFile {
    #[serde(default)]
    fault: Vec<Fault>,
}

/// Read faults: a TOML file (`[[fault]] module = 15, kind = "no-answer", at = 1.5`)
/// or a list `MODULE:KIND[@SECONDS|#MOTIONS],…` (e.g. `15:no-answer@1.5,7:error#20`).
pub fn parse_faults(s: &str) -> Result<Vec<Fault>, String> {
    if s.ends_with(".toml") {
        let text = crate::files::read_text(
            std::path::Path::new(s),
            crate::files::MAX_TEXT_BYTES,
            "fault files",
        )
        .map_err(|e| format!("fault file: {e}"))?;
        let f: FaultFile = toml::from_str(&text).map_err(|e| format!("{s}: {e}"))?;
        if let Some(bad) = f.fault.iter().find(|f| !(f.at.is_finite() && f.at >= 0.0)) {
            return Err(format!(
                "{s}: module {}: at = {} is not a time in seconds (finite, 0 or more)",
                bad.module, bad.at
            ));
        }
        return Ok(f.fault);
    }
    let kinds = "no-answer, error, power-fault, following-error, missing";
    s.split(',')
        .filter(|p| !p.trim().is_empty())
        .map(|p| {
            let p = p.trim();
            let (m, rest) = p
                .split_once(':')
                .ok_or_else(|| format!("`{p}`: write MODULE:KIND[@SECONDS|#MOTIONS]"))?;
            let module: u8 = m
                .parse()
                .map_err(|_| format!("`{p}`: `{m}` is not a module id"))?;
            let (kind, at, after) = if let Some((k, t)) = rest.split_once('@') {
                let t: f64 = t
                    .parse()
                    .ok()
                    .filter(|t: &f64| t.is_finite() && *t >= 0.0)
                    .ok_or_else(|| {
                        format!("`{p}`: `{t}` is not a time in seconds (finite, 0 or more)")
                    })?;
                (k, t, None)
            } else if let Some((k, n)) = rest.split_once('#') {
                let n: u64 = n
                    .parse()
                    .map_err(|_| format!("`{p}`: `{n}` is not a number of motions"))?;
                (k, 0.0, Some(n))
            } else {
                (rest, 0.0, None)
            };
            let kind = FaultKind::parse(kind)
                .ok_or_else(|| format!("`{p}`: unknown fault `{kind}` (known: {kinds})"))?;
            Ok(Fault {
                module,
                kind,
                at,
                after_motions: after,
            })
        })
        .collect()
}

/// The fastest speed `v` from which a set-point `d` away, braking by `ah` per
/// sub-step `h`, stops exactly there: the speeds `v, v − ah, …` down to a last one
/// in `(0, ah]` cover `d`. The sub-step form of `√(2 a d)` (the continuous one
/// overshoots by up to one sub-step's braking).
pub(crate) fn brake_speed(d: f64, ah: f64, h: f64) -> f64 {
    if !(d > 0.0 && ah > 0.0) {
        return 0.0;
    }
    // With m + 1 speeds: d = h ((m + 1) v − ah m (m + 1) / 2), m ah ≤ v ≤ (m + 1) ah.
    let g = (0.25 + 2.0 * d / (ah * h)).sqrt() - 0.5;
    let m0 = g.floor();
    for m in [m0 - 1.0, m0, m0 + 1.0] {
        if m < 0.0 {
            continue;
        }
        let v = d / (h * (m + 1.0)) + ah * m / 2.0;
        if v >= m * ah - 1e-12 && v <= (m + 1.0) * ah + 1e-12 {
            return v;
        }
    }
    g * ah
}

/// A module's own parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModuleParams {
    /// MinPos, rad.
    pub min_pos: f32,
    /// MaxPos, rad.
    pub max_pos: f32,
    /// MaxVel, rad/s.
    pub max_vel: f32,
    /// MaxAcc, rad/s².
    pub max_acc: f32,
    /// MaxDeltaPos, rad.
    pub max_delta_pos: f32,
    /// Homing duration, s.
    pub homing_time: f64,
    /// Servo lag time constant, s.
    pub servo_tau: f64,
    /// Encoder resolution: the step of every reported position, rad.
    pub encoder: f64,
    /// Position at power-on, rad.
    pub start_pos: f64,
}

impl Default for ModuleParams {
    fn default() -> Self {
        Self {
            min_pos: -std::f32::consts::PI,
            max_pos: std::f32::consts::PI,
            max_vel: 5.0,
            max_acc: 10.0,
            max_delta_pos: 0.1,
            homing_time: 1.0,
            servo_tau: 0.004,
            encoder: 1e-4,
            start_pos: 0.0,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Drive {
    Idle,
    /// To a position at an acceleration and a pace.
    Step {
        to: f64,
        acc: f64,
        pace: Pace,
    },
    Vel(f64),
    Homing {
        from: f64,
        t0: f64,
    },
}

/// How fast a step goes.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Pace {
    /// At this speed (FRAMP: TargetVel).
    Speed(f64),
    /// Within this time left (FSTEP): the rest of the way over the rest of the
    /// time, and MaxVel once the time is up (after a detour, say).
    Within(f64),
}

/// The ramp-phase bits of the state word.
const RAMP_PHASES: u32 = wire::state::RAMP_ACC | wire::state::RAMP_STEADY | wire::state::RAMP_DEC;

/// One simulated module.
#[derive(Debug, Clone)]
pub struct SimModule {
    id: ModuleId,
    /// Its parameters.
    pub params: ModuleParams,
    state: u32,
    config: u32,
    pos: f64,
    setpoint: f64,
    vel: f64,
    drive: Drive,
    pending: Option<Drive>,
    target_vel: f64,
    target_acc: f64,
    home_offset: f32,
    dio: u32,
    motions: u64,
    last_watchdog: f64,
    blocked: bool,
    silent: bool,
    absent: bool,
}

impl SimModule {
    /// A module at address `id`, not homed.
    pub fn new(id: ModuleId, params: ModuleParams) -> Self {
        Self {
            id,
            params,
            state: 0,
            config: 0,
            pos: params.start_pos,
            setpoint: params.start_pos,
            vel: 0.0,
            drive: Drive::Idle,
            pending: None,
            target_vel: 0.5,
            target_acc: 1.0,
            home_offset: 0.0,
            dio: 0,
            motions: 0,
            last_watchdog: 0.0,
            blocked: false,
            silent: false,
            absent: false,
        }
    }
    /// Its address.
    pub fn id(&self) -> ModuleId {
        self.id
    }
    /// The CubeState word.
    pub fn state(&self) -> CubeState {
        CubeState(self.state)
    }
    /// The joint's actual position, rad.
    pub fn position(&self) -> f64 {
        self.pos
    }
    /// The encoder count of the joint's position (PosCount), saturating at the
    /// i32 range.
    pub fn ticks(&self) -> i32 {
        let r = self.params.encoder;
        if !(r > 0.0 && r.is_finite()) {
            return (self.pos * 1e4).round() as i32;
        }
        (self.pos / r).round() as i32
    }
    /// The position the module reports (ActPos, the acknowledges): the joint's
    /// position to its encoder's resolution.
    pub fn reported(&self) -> f64 {
        let r = self.params.encoder;
        if !(r > 0.0 && r.is_finite()) {
            return self.pos;
        }
        (self.pos / r).round() * r
    }
    /// Motion commands received.
    pub fn motions(&self) -> u64 {
        self.motions
    }

    fn stops(&mut self) -> bool {
        self.state & (CubeState::FAULTS | wire::state::HALTED) != 0
    }

    fn stop(&mut self) {
        self.drive = Drive::Idle;
        self.pending = None;
        self.setpoint = self.pos;
        self.vel = 0.0;
        self.state &= !(wire::state::MOTION
            | wire::state::INPROGRESS
            | wire::state::FULLBUFFER
            | RAMP_PHASES);
    }

    fn fail(&mut self, bits: u32) {
        self.state |= wire::state::ERROR | bits;
        self.stop();
    }

    fn halt(&mut self) {
        self.state |= wire::state::HALTED;
        self.stop();
    }

    fn reset(&mut self) {
        // Everything but a power fault clears.
        let keep = self.state
            & (wire::state::HOME_OK | wire::state::POWERFAULT | wire::state::POW_SETUP_ERR);
        self.state = keep;
        if keep & wire::state::POWERFAULT != 0 {
            self.state |= wire::state::ERROR;
        }
        self.stop();
    }

    fn home(&mut self, now: f64) {
        if self.stops() {
            return;
        }
        self.state &= !wire::state::HOME_OK;
        self.state |= wire::state::MOTION;
        self.drive = Drive::Homing {
            from: self.pos,
            t0: now,
        };
    }

    /// Move the joint on to `now` (in 1 ms sub-steps).
    fn advance(&mut self, from: f64, now: f64) {
        let mut t = from;
        while t < now - 1e-12 {
            let h = (now - t).min(0.001);
            t += h;
            self.substep(t, h);
        }
    }

    fn substep(&mut self, t: f64, h: f64) {
        let p = self.params;
        if self.config & wire::config::WATCHDOG_ENABLE != 0
            && t - self.last_watchdog > 0.1
            && self.state & wire::state::COMM_ERROR == 0
        {
            self.fail(wire::state::COMM_ERROR);
        }
        let (lo, hi) = (f64::from(p.min_pos), f64::from(p.max_pos));
        match self.drive {
            Drive::Idle => {}
            Drive::Homing { from, t0 } => {
                let s = ((t - t0) / p.homing_time).clamp(0.0, 1.0);
                self.setpoint = from + (f64::from(self.home_offset) - from) * s;
                if s >= 1.0 {
                    self.drive = Drive::Idle;
                    self.state |= wire::state::HOME_OK;
                    self.state &= !wire::state::MOTION;
                    self.pos = self.setpoint;
                }
            }
            Drive::Step { to, acc, pace } => {
                let d = to - self.setpoint;
                let vel = match pace {
                    Pace::Speed(v) => v,
                    Pace::Within(l) => {
                        self.drive = Drive::Step {
                            to,
                            acc,
                            pace: Pace::Within(l - h),
                        };
                        if l > h { d.abs() / l } else { f64::INFINITY }
                    }
                };
                // The fastest speed from which the set-point still stops at `to`.
                let want = d.signum()
                    * vel
                        .min(f64::from(p.max_vel))
                        .min(brake_speed(d.abs(), acc * h, h));
                let before = self.vel;
                self.vel += (want - self.vel).clamp(-acc * h, acc * h);
                self.ramp_phase(before);
                // Arrived: this sub-step reaches `to` moving toward it, which the
                // braking above makes slow (at most 2 acc h).
                if self.vel * d >= 0.0 && d.abs() <= (self.vel * h).abs().max(1e-12) {
                    self.setpoint = to;
                    self.drive = Drive::Idle;
                    self.vel = 0.0;
                    self.state &= !(wire::state::MOTION | wire::state::INPROGRESS | RAMP_PHASES);
                    self.state |= wire::state::RAMP_END;
                } else {
                    self.setpoint += self.vel * h;
                }
            }
            Drive::Vel(v) => {
                let v = v.clamp(-f64::from(p.max_vel), f64::from(p.max_vel));
                let acc = f64::from(p.max_acc);
                let before = self.vel;
                self.vel += (v - self.vel).clamp(-acc * h, acc * h);
                self.ramp_phase(before);
                self.setpoint = (self.setpoint + self.vel * h).clamp(lo, hi);
                if self.setpoint <= lo || self.setpoint >= hi {
                    self.drive = Drive::Idle;
                    self.vel = 0.0;
                    self.state &= !wire::state::MOTION;
                }
            }
        }
        if !self.blocked {
            self.pos += (self.setpoint - self.pos) * (1.0 - (-h / p.servo_tau).exp());
        }
        if (self.setpoint - self.pos).abs() > f64::from(p.max_delta_pos)
            && self.state & wire::state::TOW_ERROR == 0
        {
            self.fail(wire::state::TOW_ERROR);
        }
        if (self.pos < lo - 0.01 || self.pos > hi + 0.01)
            && self.state & wire::state::BEYOND_SOFT == 0
            && self.state & wire::state::HOME_OK != 0
        {
            self.fail(wire::state::BEYOND_SOFT);
        }
    }

    /// RAMP_ACC, RAMP_STEADY or RAMP_DEC by how the set-point's speed changed.
    fn ramp_phase(&mut self, before: f64) {
        use wire::state::{RAMP_ACC, RAMP_DEC, RAMP_STEADY};
        self.state &= !RAMP_PHASES;
        let (a, b) = (before.abs(), self.vel.abs());
        self.state |= if b > a + 1e-12 {
            RAMP_ACC
        } else if b < a - 1e-12 {
            RAMP_DEC
        } else {
            RAMP_STEADY
        };
    }

    fn param(&self, p: Param) -> Value {
        let f = |v: f64| Value::F32(v as f32);
        match p {
            Param::DefCubeSerial => Value::U32(10_000 + u32::from(self.id.get())),
            Param::DefConfig => Value::U32(0),
            Param::DefVersion => Value::U16(0x3518),
            Param::DefAddress => Value::U8(self.id.get()),
            Param::DefCanBaud => Value::U8(wire::baud::B1M),
            Param::PosCount => Value::I32(self.ticks()),
            Param::Dio => Value::U32(self.dio),
            Param::CubeState => Value::U32(self.state),
            Param::Config => Value::U32(self.config),
            Param::IncRatio => f(1.0 / self.params.encoder),
            Param::ActPos => f(self.reported()),
            Param::DeltaPos => f(self.setpoint - self.reported()),
            Param::MaxDeltaPos => Value::F32(self.params.max_delta_pos),
            Param::ActVel => f(self.vel),
            Param::IPolVel => f(self.vel),
            Param::MinPos => Value::F32(self.params.min_pos),
            Param::MaxPos => Value::F32(self.params.max_pos),
            Param::MaxVel => Value::F32(self.params.max_vel),
            Param::MaxAcc => Value::F32(self.params.max_acc),
            Param::MaxCur => Value::F32(4.0),
            Param::Cur => f(self.vel.abs() * 0.2),
            Param::TargetVel => f(self.target_vel),
            Param::TargetAcc => f(self.target_acc),
            Param::Setup => Value::U32(0),
            Param::HomeOffset => Value::F32(self.home_offset),
            Param::PosStateDio => Value::PosStateDio {
                pos: self.reported() as f32,
                state: self.state().short(),
                dio: Dio((self.dio & 0xFF) as u8),
            },
        }
    }

    fn set(&mut self, pv: ParamValue) {
        let v = pv.value();
        let fv = v.as_f64();
        let ok = fv.is_finite();
        match pv.param() {
            Param::Config => self.config = v.as_u32().unwrap_or(self.config),
            Param::Dio => self.dio = v.as_u32().unwrap_or(self.dio),
            Param::MinPos if ok => self.params.min_pos = fv as f32,
            Param::MaxPos if ok => self.params.max_pos = fv as f32,
            Param::MaxVel if ok && fv > 0.0 => self.params.max_vel = fv as f32,
            Param::MaxAcc if ok && fv > 0.0 => self.params.max_acc = fv as f32,
            Param::MaxDeltaPos if ok && fv > 0.0 => self.params.max_delta_pos = fv as f32,
            Param::TargetVel if ok => self.target_vel = fv.abs(),
            Param::TargetAcc if ok => self.target_acc = fv.abs(),
            Param::HomeOffset if ok => self.home_offset = fv as f32,
            // Read-only or unmodelled: acknowledged, ignored.
            _ => {}
        }
    }

    fn motion(&mut self, m: Motion) {
        self.motions += 1;
        if self.stops() || self.state & wire::state::HOME_OK == 0 {
            return;
        }
        let (lo, hi) = (
            f64::from(self.params.min_pos),
            f64::from(self.params.max_pos),
        );
        let drive = match m {
            Motion::FStep { pos, ms } if pos.is_finite() => {
                let to = f64::from(pos).clamp(lo, hi);
                let dur = f64::from(ms.max(1)) / 1000.0;
                Drive::Step {
                    to,
                    acc: f64::from(self.params.max_acc),
                    pace: Pace::Within(dur),
                }
            }
            Motion::FRamp { pos } if pos.is_finite() => Drive::Step {
                to: f64::from(pos).clamp(lo, hi),
                acc: self.target_acc.min(f64::from(self.params.max_acc)),
                pace: Pace::Speed(self.target_vel),
            },
            Motion::FVel { vel } if vel.is_finite() => Drive::Vel(f64::from(vel)),
            // Current and tick modes are not modelled: the module stands still.
            _ => Drive::Idle,
        };
        if self.config & wire::config::SYNC_MOTION != 0 && drive != Drive::Idle {
            self.pending = Some(drive);
            self.state |= wire::state::FULLBUFFER;
        } else {
            self.start(drive);
        }
    }

    fn start(&mut self, d: Drive) {
        self.drive = d;
        self.state &= !(wire::state::FULLBUFFER | wire::state::RAMP_END);
        if d != Drive::Idle {
            self.state |= wire::state::MOTION;
            if matches!(d, Drive::Step { .. }) {
                self.state |= wire::state::INPROGRESS;
            }
        }
    }

    /// Answer a command; `None` for no reply.
    fn command(&mut self, c: Command, now: f64) -> Option<Reply> {
        Some(match c {
            Command::Reset => {
                self.reset();
                Reply::Reset
            }
            Command::Home => {
                self.home(now);
                Reply::Home
            }
            Command::Halt => {
                self.halt();
                Reply::Halt
            }
            Command::RecalcPid => Reply::RecalcPid,
            Command::SaveParams => Reply::SaveParams,
            Command::Set(pv) => {
                self.set(pv);
                Reply::SetAck(pv.param())
            }
            Command::Get(p) => Reply::Value(ParamValue::new(p, self.param(p))?),
            Command::Move { motion, ack } => {
                self.motion(motion);
                if self.config & wire::config::DISABLE_ACK != 0 {
                    return None;
                }
                let kind = motion.kind();
                if ack {
                    Reply::MotionState {
                        kind,
                        pos: self.reported() as f32,
                        state: self.state().short(),
                        dio: Dio((self.dio & 0xFF) as u8),
                    }
                } else {
                    Reply::MotionAck(kind)
                }
            }
        })
    }
}

/// Something the simulated modules did, for tests and `dfc cora simulate`.
#[derive(Debug, Clone, PartialEq)]
pub struct SimEvent {
    /// Time on the bus clock, s.
    pub t: f64,
    /// The module.
    pub module: u8,
    /// What happened, e.g. `fault following-error active`, `state ERROR|TOW_ERROR`.
    pub what: String,
}

/// The modules on one bus, with their faults.
#[derive(Debug, Clone)]
pub struct SimModules {
    modules: Vec<SimModule>,
    faults: Vec<(Fault, bool)>,
    t: f64,
    events: Vec<SimEvent>,
}

impl SimModules {
    /// Modules at these addresses with these parameters.
    pub fn new(modules: impl IntoIterator<Item = (ModuleId, ModuleParams)>) -> Self {
        Self {
            modules: modules
                .into_iter()
                .map(|(id, p)| SimModule::new(id, p))
                .collect(),
            faults: Vec::new(),
            t: 0.0,
            events: Vec::new(),
        }
    }

    /// The robot's modules, each with the robot file's limits as its own and a
    /// start position a little off home.
    pub fn for_robot(robot: &Robot) -> Self {
        Self::new(robot.joints.iter().enumerate().map(|(i, j)| {
            (
                j.module,
                ModuleParams {
                    min_pos: j.min as f32,
                    max_pos: j.max as f32,
                    max_vel: j.velocity as f32,
                    max_acc: j.acceleration as f32,
                    max_delta_pos: j.following_error as f32,
                    servo_tau: j.servo_lag,
                    encoder: j.encoder,
                    start_pos: 0.02 * (i as f64 - 3.5),
                    ..ModuleParams::default()
                },
            )
        }))
    }

    /// Add faults; an unknown module is an error.
    pub fn with_faults(mut self, faults: &[Fault]) -> Result<Self, String> {
        for f in faults {
            self.inject(*f)?;
        }
        Ok(self)
    }

    /// Add one fault, also while running (its time counts from power-on).
    pub fn inject(&mut self, f: Fault) -> Result<(), String> {
        if !self.modules.iter().any(|m| m.id.get() == f.module) {
            return Err(format!(
                "fault on module {}: no such module (modules: {})",
                f.module,
                self.modules
                    .iter()
                    .map(|m| m.id.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        self.faults.push((f, false));
        Ok(())
    }

    /// The modules.
    pub fn modules(&self) -> &[SimModule] {
        &self.modules
    }

    /// What happened so far.
    pub fn events(&self) -> &[SimEvent] {
        &self.events
    }

    /// Move every module on to `now`.
    pub fn advance_to(&mut self, now: f64) {
        if now <= self.t {
            return;
        }
        let from = self.t;
        let before: Vec<u32> = self.modules.iter().map(|m| m.state).collect();
        self.activate(from);
        for m in &mut self.modules {
            if !m.absent {
                m.advance(from, now);
            }
        }
        self.t = now;
        self.activate(now);
        self.note_states(&before);
    }

    fn note_states(&mut self, before: &[u32]) {
        let bad = CubeState::FAULTS;
        for (m, &b) in self.modules.iter().zip(before) {
            if m.state & bad != b & bad && m.state & bad != 0 {
                self.events.push(SimEvent {
                    t: self.t,
                    module: m.id.get(),
                    what: format!("state {}", CubeState(m.state & bad)),
                });
            }
        }
    }

    fn activate(&mut self, now: f64) {
        for (f, active) in &mut self.faults {
            if *active {
                continue;
            }
            let Some(m) = self.modules.iter_mut().find(|m| m.id.get() == f.module) else {
                continue;
            };
            let due = match f.after_motions {
                Some(n) => m.motions >= n,
                None => now >= f.at,
            };
            if !due {
                continue;
            }
            *active = true;
            match f.kind {
                FaultKind::NoAnswer => m.silent = true,
                FaultKind::Missing => m.absent = true,
                FaultKind::Error => m.fail(0),
                FaultKind::PowerFault => m.fail(wire::state::POWERFAULT),
                FaultKind::FollowingError => m.blocked = true,
            }
            self.events.push(SimEvent {
                t: now,
                module: f.module,
                what: format!("fault {} active", f.kind.name()),
            });
        }
    }

    /// Answer one frame from the master at time `now`: the replies, in order.
    pub fn handle(&mut self, frame: &CanFrame, now: f64) -> Vec<CanFrame> {
        self.advance_to(now);
        let before: Vec<u32> = self.modules.iter().map(|m| m.state).collect();
        let mut out = Vec::new();
        match decode(frame) {
            Ok(Message::Broadcast(b)) => {
                for m in self.modules.iter_mut().filter(|m| !m.absent) {
                    match b {
                        Broadcast::ResetAll => m.reset(),
                        Broadcast::HomeAll => m.home(now),
                        Broadcast::HaltAll => m.halt(),
                        Broadcast::WatchdogRefresh => {
                            m.last_watchdog = now;
                        }
                        Broadcast::StartMotion => {
                            if let Some(d) = m.pending.take() {
                                m.start(d);
                            }
                        }
                        Broadcast::SetBaud(_) | Broadcast::SavePos => {}
                    }
                }
            }
            Ok(Message::Command(id, c)) => {
                if let Some(i) = self.modules.iter().position(|m| m.id == id && !m.absent) {
                    if matches!(c, Command::Move { .. }) {
                        // A fault due at this motion acts before the module answers.
                        self.modules[i].motions += 1;
                        self.activate(now);
                        self.modules[i].motions -= 1;
                    }
                    let m = &mut self.modules[i];
                    if let Some(r) = m.command(c, now)
                        && !m.silent
                        && !m.absent
                    {
                        out.push(encode(&Message::Reply(id, r)));
                    }
                }
            }
            // Replies, state frames and garbage: nothing a module answers.
            _ => {}
        }
        self.note_states(&before);
        out
    }
}

/// The simulated modules on an in-process bus: what the link sends reaches them at
/// once and their replies queue up. Time comes from `clock`; on a virtual clock
/// each frame takes its bit time at `bitrate`, and a read that times out takes its
/// timeout.
pub struct SimTransport {
    modules: Arc<Mutex<SimModules>>,
    clock: Arc<dyn Clock>,
    queue: VecDeque<CanFrame>,
    bitrate: f64,
    log: BusLog,
}

impl SimTransport {
    /// A bus of `modules` at `bitrate` bit/s.
    pub fn new(modules: SimModules, clock: Arc<dyn Clock>, bitrate: u32) -> Self {
        Self {
            modules: Arc::new(Mutex::new(modules)),
            clock,
            queue: VecDeque::new(),
            bitrate: f64::from(bitrate.max(1)),
            log: BusLog::default(),
        }
    }

    /// The modules (shared: inspect them while the link owns the transport).
    pub fn modules(&self) -> Arc<Mutex<SimModules>> {
        self.modules.clone()
    }

    /// Every frame on the bus, timed on the clock.
    pub fn log(&self) -> BusLog {
        self.log.clone()
    }

    fn wire_time(&self, f: &CanFrame) {
        if self.clock.is_virtual() {
            let d = f64::from(frame_bits(f.len())) / self.bitrate;
            self.clock.sleep(Duration::from_secs_f64(d));
        }
    }
}

impl Transport for SimTransport {
    fn send(&mut self, frame: &CanFrame) -> Result<(), TransportError> {
        self.wire_time(frame);
        let now = self.clock.now();
        self.log.push(Logged {
            t: now,
            from_master: true,
            frame: *frame,
        });
        let replies = self
            .modules
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .handle(frame, now);
        self.queue.extend(replies);
        Ok(())
    }

    fn recv(&mut self, timeout: Duration) -> Result<Option<CanFrame>, TransportError> {
        match self.queue.pop_front() {
            Some(f) => {
                self.wire_time(&f);
                self.log.push(Logged {
                    t: self.clock.now(),
                    from_master: false,
                    frame: f,
                });
                Ok(Some(f))
            }
            None => {
                self.clock.sleep(timeout);
                let now = self.clock.now();
                self.modules
                    .lock()
                    .unwrap_or_else(PoisonError::into_inner)
                    .advance_to(now);
                Ok(None)
            }
        }
    }

    fn name(&self) -> String {
        "sim".into()
    }
}

/// Answer the master over `port` until `stop` is set or the port fails; the
/// modules move on the wall clock `clock`. Events are printed to `log` as they
/// happen when given.
pub fn serve(
    port: &mut dyn Transport,
    modules: &mut SimModules,
    clock: &dyn Clock,
    stop: &AtomicBool,
    mut log: Option<&mut dyn FnMut(&SimEvent)>,
) -> Result<u64, TransportError> {
    let mut frames = 0u64;
    let mut shown = 0;
    while !stop.load(Ordering::Relaxed) {
        let got = port.recv(Duration::from_millis(2))?;
        let now = clock.now();
        match got {
            Some(f) => {
                frames += 1;
                for r in modules.handle(&f, now) {
                    port.send(&r)?;
                }
            }
            None => modules.advance_to(now),
        }
        if let Some(l) = log.as_mut() {
            for e in &modules.events()[shown..] {
                l(e);
            }
        }
        shown = modules.events().len();
    }
    Ok(frames)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::clock::VirtualClock;

    fn one() -> (SimTransport, VirtualClock) {
        let c = VirtualClock::new();
        let m = SimModules::new([(ModuleId::new(3).unwrap(), ModuleParams::default())]);
        (SimTransport::new(m, Arc::new(c.clone()), 1_000_000), c)
    }

    fn ask(t: &mut SimTransport, c: Command) -> Option<Reply> {
        t.send(&encode(&Message::Command(ModuleId::new(3).unwrap(), c)))
            .unwrap();
        match t
            .recv(Duration::from_millis(5))
            .unwrap()
            .map(|f| decode(&f))
        {
            Some(Ok(Message::Reply(_, r))) => Some(r),
            _ => None,
        }
    }

    fn state(t: &mut SimTransport) -> CubeState {
        match ask(t, Command::Get(Param::CubeState)) {
            Some(Reply::Value(v)) => CubeState(v.value().as_u32().unwrap()),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn home_then_step_with_the_extended_ack() {
        let (mut t, c) = one();
        assert!(!state(&mut t).has(CubeState::HOME_OK));
        assert_eq!(ask(&mut t, Command::Home), Some(Reply::Home));
        c.advance(0.5);
        assert!(!state(&mut t).has(CubeState::HOME_OK), "homing takes 1 s");
        c.advance(0.6);
        assert!(state(&mut t).has(CubeState::HOME_OK));
        let step = Command::Move {
            motion: Motion::FStep { pos: 0.5, ms: 100 },
            ack: true,
        };
        match ask(&mut t, step) {
            Some(Reply::MotionState { state, pos, .. }) => {
                assert!(!state.has(wire::short::NOT_OK), "{state}");
                assert!(pos.abs() < 1e-3);
            }
            other => panic!("{other:?}"),
        }
        // 0.5 rad in 100 ms would need 10 rad/s and 200 rad/s²; at MaxAcc 10 rad/s²
        // the ramp takes 2·√(0.5/10) = 0.45 s.
        c.advance(0.3);
        match ask(&mut t, Command::Get(Param::ActPos)) {
            Some(Reply::Value(v)) => assert!(v.value().as_f64() < 0.45, "{v:?}"),
            other => panic!("{other:?}"),
        }
        c.advance(0.3);
        match ask(&mut t, Command::Get(Param::ActPos)) {
            Some(Reply::Value(v)) => assert!((v.value().as_f64() - 0.5).abs() < 1e-3),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn reported_positions_are_quantised_to_the_encoder_resolution() {
        let enc = 1e-3;
        let c = VirtualClock::new();
        let p = ModuleParams {
            encoder: enc,
            ..ModuleParams::default()
        };
        let m = SimModules::new([(ModuleId::new(3).unwrap(), p)]);
        let mut t = SimTransport::new(m, Arc::new(c.clone()), 1_000_000);
        ask(&mut t, Command::Home);
        c.advance(1.1);
        let step = Command::Move {
            motion: Motion::FStep {
                pos: 0.123_456,
                ms: 100,
            },
            ack: true,
        };
        let mut seen = Vec::new();
        for k in 0..40 {
            // Mid-ramp and at rest: every reported position is a whole number of
            // encoder steps, within half a step of the joint.
            let ack = ask(&mut t, step);
            c.advance(0.0137);
            let Some(Reply::MotionState { pos, .. }) = ack else {
                panic!("{ack:?}")
            };
            let actual = match ask(&mut t, Command::Get(Param::ActPos)) {
                Some(Reply::Value(v)) => v.value().as_f64(),
                other => panic!("{other:?}"),
            };
            let ticks = match ask(&mut t, Command::Get(Param::PosCount)) {
                Some(Reply::Value(v)) => v.value().as_f64(),
                other => panic!("{other:?}"),
            };
            // (The replies went over the wire, a few microseconds apart: compare the
            // module's own report with its joint at one instant.)
            let (joint, reported, count) = {
                let ms = t.modules();
                let ms = ms.lock().unwrap();
                let m = &ms.modules()[0];
                (m.position(), m.reported(), m.ticks())
            };
            for x in [f64::from(pos), actual, reported] {
                let n = x / enc;
                assert!(
                    (n - n.round()).abs() < 1e-3,
                    "{x} is not a multiple of {enc} (k = {k})"
                );
            }
            assert!(
                (reported - joint).abs() <= enc / 2.0 + 1e-12,
                "{reported} vs {joint}"
            );
            assert_eq!(f64::from(count), (joint / enc).round());
            assert!((ticks - actual / enc).abs() <= 1.5, "{ticks} vs {actual}");
            seen.push(actual);
        }
        // It moved (not stuck on one count) and settled on the step nearest the target.
        assert!(
            seen.windows(2).filter(|w| w[0] != w[1]).count() > 5,
            "{seen:?}"
        );
        assert!((seen[seen.len() - 1] - 0.123).abs() < 1e-6, "{seen:?}");
    }

    #[test]
    fn motion_before_homing_is_refused_and_a_too_fast_step_trips_nothing() {
        let (mut t, c) = one();
        let step = Command::Move {
            motion: Motion::FStep { pos: 1.0, ms: 10 },
            ack: true,
        };
        match ask(&mut t, step) {
            Some(Reply::MotionState { state, .. }) => assert!(state.has(wire::short::NOT_OK)),
            other => panic!("{other:?}"),
        }
        ask(&mut t, Command::Home);
        c.advance(1.1);
        // 1 rad in 10 ms needs 100 rad/s: the module ramps up at MaxAcc (10 rad/s²)
        // to MaxVel (5 rad/s) instead, 0.5·10·0.3² = 0.45 rad in the first 0.3 s.
        ask(&mut t, step);
        c.advance(0.3);
        match ask(&mut t, Command::Get(Param::ActPos)) {
            Some(Reply::Value(v)) => assert!((v.value().as_f64() - 0.45).abs() < 0.03, "{v:?}"),
            other => panic!("{other:?}"),
        }
        assert!(!state(&mut t).has(CubeState::ERROR));
    }

    /// The set-point of one module, sampled every millisecond for `secs`.
    fn setpoints(m: &mut SimModule, secs: f64) -> Vec<f64> {
        let n = (secs / 0.001).round() as usize;
        (0..n)
            .map(|k| {
                m.advance(k as f64 * 0.001, (k + 1) as f64 * 0.001);
                m.setpoint
            })
            .collect()
    }

    #[test]
    fn motions_follow_a_ramp_under_the_speed_and_acceleration_limits() {
        let params = ModuleParams {
            max_vel: 2.0,
            max_acc: 4.0,
            ..ModuleParams::default()
        };
        let homed = || {
            let mut m = SimModule::new(ModuleId::new(3).unwrap(), params);
            m.state |= wire::state::HOME_OK;
            m
        };
        // Speed and acceleration from 1 ms differences of the set-point.
        let limits = |p: &[f64], vel: f64, acc: f64| {
            let v: Vec<f64> = p.windows(2).map(|w| (w[1] - w[0]) / 0.001).collect();
            let a = v.windows(2).map(|w| (w[1] - w[0]) / 0.001);
            let (vmax, amax) = (
                v.iter().fold(0.0f64, |m, x| m.max(x.abs())),
                a.fold(0.0f64, |m, x| m.max(x.abs())),
            );
            assert!(
                vmax <= vel + 1e-6 && amax <= acc + 1e-6,
                "{vmax} rad/s, {amax} rad/s²"
            );
        };
        // FRAMP 1 rad at TargetVel 0.5, TargetAcc 1: a trapezoid of 0.5 s up,
        // 1.5 s steady, 0.5 s down, RAMP_ACC/STEADY/DEC on the way and RAMP_END there.
        let mut m = homed();
        m.target_vel = 0.5;
        m.target_acc = 1.0;
        m.motion(Motion::FRamp { pos: 1.0 });
        let p = setpoints(&mut m, 0.25);
        assert!(m.state & wire::state::RAMP_ACC != 0);
        let q = setpoints(&mut m, 1.0);
        assert!(m.state & wire::state::RAMP_STEADY != 0);
        let r = setpoints(&mut m, 1.0);
        assert!(m.state & wire::state::RAMP_DEC != 0);
        let all: Vec<f64> = [p, q, r, setpoints(&mut m, 0.3)].concat();
        limits(&all, 0.5, 1.0);
        assert_eq!(m.setpoint, 1.0);
        assert!(m.state & wire::state::RAMP_END != 0 && m.state & wire::state::MOTION == 0);
        let arrived = all.iter().position(|&x| x == 1.0).unwrap() as f64 * 0.001;
        assert!((arrived - 2.5).abs() < 0.01, "{arrived} s");
        // FVEL at 3 rad/s: MaxAcc up to MaxVel 2; then FVEL -2: through zero at MaxAcc.
        let mut m = homed();
        m.motion(Motion::FVel { vel: 3.0 });
        let mut p = setpoints(&mut m, 0.8);
        assert!((m.vel - 2.0).abs() < 1e-9);
        m.motion(Motion::FVel { vel: -2.0 });
        p.extend(setpoints(&mut m, 1.2));
        limits(&p, 2.0, 4.0);
        assert!((m.vel + 2.0).abs() < 1e-9);
        // A step that reverses a fast motion brakes past its target and comes back.
        let mut m = homed();
        m.motion(Motion::FVel { vel: 2.0 });
        let mut p = setpoints(&mut m, 0.6);
        let at = m.setpoint;
        m.motion(Motion::FStep {
            pos: at as f32,
            ms: 10,
        });
        p.extend(setpoints(&mut m, 2.0));
        limits(&p, 2.0, 4.0);
        assert!(
            p.iter().fold(f64::MIN, |a, &b| a.max(b)) > at + 0.4,
            "0.5 rad to brake from 2 rad/s"
        );
        assert!((m.setpoint - at).abs() < 1e-6 && m.drive == Drive::Idle);
    }

    #[test]
    fn faults_do_what_they_say() {
        let faults = parse_faults("3:following-error#2").unwrap();
        let c = VirtualClock::new();
        let m = SimModules::new([(ModuleId::new(3).unwrap(), ModuleParams::default())])
            .with_faults(&faults)
            .unwrap();
        let mut t = SimTransport::new(m, Arc::new(c.clone()), 1_000_000);
        ask(&mut t, Command::Home);
        c.advance(1.1);
        for k in 0..40 {
            let step = Command::Move {
                motion: Motion::FStep {
                    pos: 0.02 * k as f32,
                    ms: 20,
                },
                ack: true,
            };
            ask(&mut t, step);
            c.advance(0.02);
        }
        let s = state(&mut t);
        assert!(
            s.has(CubeState::TOW_ERROR) && s.has(CubeState::ERROR),
            "{s}"
        );
        // A reset clears it; a power fault it does not.
        ask(&mut t, Command::Reset);
        assert!(!state(&mut t).has(CubeState::ERROR));
        assert!(
            parse_faults("3:bogus")
                .unwrap_err()
                .contains("unknown fault")
        );
        assert!(parse_faults("x:error").is_err());
        assert_eq!(parse_faults("7:power-fault@1.5").unwrap()[0].at, 1.5);
        assert!(SimModules::new([]).with_faults(&faults).is_err());
        // The same in a TOML file.
        let f = std::env::temp_dir().join(format!("dfc-faults-{}.toml", std::process::id()));
        std::fs::write(
            &f,
            "[[fault]]\nmodule = 15\nkind = \"following-error\"\nat = 3.0\n\n[[fault]]\nmodule = 7\nkind = \"missing\"\nafter_motions = 10\n",
        )
        .unwrap();
        let v = parse_faults(&f.display().to_string()).unwrap();
        assert_eq!(v.len(), 2);
        assert_eq!(
            (v[0].module, v[0].kind, v[0].at),
            (15, FaultKind::FollowingError, 3.0)
        );
        assert_eq!(v[1].after_motions, Some(10));
        std::fs::write(&f, "[[fault]]\nmodule = 15\nkind = \"gremlins\"\n").unwrap();
        assert!(parse_faults(&f.display().to_string()).is_err());
    }
}
