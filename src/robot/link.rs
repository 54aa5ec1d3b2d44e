//! The CoRA link: start-up, streaming of joint targets, and safety.
//!
//! **Start-up** ([`Link::startup`]; PowerCubeCtrl's `Init`/`doHoming`): scan the bus
//! (DefVersion from every address 1..=31 at once, one timeout for all), insist that
//! every module of the robot file answered; reset each (up to `reset_tries`); read
//! serial, version and config; set SYNC_MOTION; home the modules that are not
//! homed and poll CubeState every `homing_poll` until all are HOME_OK (at most
//! `homing_timeout`); read each module's MinPos/MaxPos/MaxVel/MaxAcc, enforce the
//! tighter of them and the file's (writing the file's position limits to a module
//! whose own are wider); read the positions and check them against the limits.
//! Nothing moves before all of that succeeded.
//!
//! **Streaming** ([`Link::cycle`], PowerCubeCtrl's `MoveVel`): per control period,
//! FSTEP_ACK to every joint with time min(dt, 50 ms) + `step_horizon`, their
//! extended acknowledges (the position in each is the feedback), then the broadcast
//! StartMotion `0x100 [0F]`. A late period costs nothing unsafe: each step ends at
//! its target and the joint stops there.
//!
//! **Safety**: any fault — a timeout, NOT_OK in an acknowledge, an unexpected frame,
//! a NaN target, a target beyond a position or velocity limit, a missed deadline in
//! real time, SIGINT/SIGTERM — sends the broadcast halt `0x100 [02]` first, then
//! reads the module's CubeState to name the cause, and ends with a [`LinkError`]
//! naming the module. Dropping the link halts too.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use super::can::{CanFrame, Transport};
use super::clock::Clock;
use super::description::{LinkParams, Robot};
use super::kinematics::{JOINTS, Joints};
use super::powercube::{
    Broadcast, Command, CubeState, Message, ModuleConfig, ModuleId, Motion, MotionKind, Param,
    ParamValue, Reply, Session, ShortState, Value, encode,
};
use super::sim::brake_speed;

/// Why the link stopped; the modules were halted before this was made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{cause}; halted every module (0x100 [02])", who(*.module, *.joint, .joint_name.as_deref()))]
pub struct LinkError {
    /// The module at fault, when one is.
    pub module: Option<u8>,
    /// Its joint.
    pub joint: Option<usize>,
    /// The joint's name.
    pub joint_name: Option<String>,
    /// What happened.
    pub cause: String,
}

fn who(module: Option<u8>, joint: Option<usize>, name: Option<&str>) -> String {
    match (module, joint, name) {
        (Some(m), Some(j), Some(n)) => format!("module {m} (joint {j}, {n}): "),
        (Some(m), _, _) => format!("module {m}: "),
        _ => String::new(),
    }
}

/// What start-up found.
#[derive(Debug, Clone, PartialEq)]
pub struct Startup {
    /// Addresses that answered the scan.
    pub found: Vec<u8>,
    /// Addresses that answered but are not the robot's (left alone).
    pub others: Vec<u8>,
    /// Serial numbers, per joint.
    pub serials: Vec<u32>,
    /// Firmware versions, per joint.
    pub versions: Vec<u16>,
    /// Positions after homing, rad.
    pub positions: Joints,
    /// Effective limits per joint: (min, max, velocity, acceleration).
    pub limits: Vec<(f64, f64, f64, f64)>,
    /// Time taken, s (on the link's clock).
    pub seconds: f64,
}

/// Counters of the link.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LinkStats {
    /// Control periods streamed.
    pub cycles: u64,
    /// Frames sent.
    pub sent: u64,
    /// Frames received.
    pub received: u64,
    /// Longest wait for a period's acknowledges, s.
    pub worst_ack: f64,
}

/// The link to the arm's modules.
pub struct Link {
    bus: Box<dyn Transport>,
    clock: Arc<dyn Clock>,
    session: Session,
    robot: Robot,
    p: LinkParams,
    ids: Vec<ModuleId>,
    /// Effective (min, max, vel, acc).
    limits: Vec<(f64, f64, f64, f64)>,
    feedback: Joints,
    commanded: Option<Joints>,
    /// The velocity the last period's targets implied, rad/s (zero at rest).
    velocity: Joints,
    ready: bool,
    halted: bool,
    interrupt: Arc<AtomicBool>,
    stats: LinkStats,
    dt: f64,
    step_ms: u16,
}

/// Sleep this long between polls of the homing state.
fn secs(s: f64) -> Duration {
    Duration::from_secs_f64(s.max(0.0))
}

impl Link {
    /// A link over `bus` for `robot`, streaming every `dt` seconds.
    pub fn new(bus: Box<dyn Transport>, clock: Arc<dyn Clock>, robot: Robot, dt: f64) -> Self {
        let p = robot.link.clone();
        let ids = robot.joints.iter().map(|j| j.module).collect();
        let step = dt.min(0.05) + p.step_horizon;
        Self {
            bus,
            clock,
            session: Session::default(),
            limits: robot
                .joints
                .iter()
                .map(|j| (j.min, j.max, j.velocity, j.acceleration))
                .collect(),
            robot,
            p,
            ids,
            feedback: [0.0; JOINTS],
            velocity: [0.0; JOINTS],
            commanded: None,
            ready: false,
            halted: false,
            interrupt: Arc::new(AtomicBool::new(false)),
            stats: LinkStats::default(),
            dt,
            step_ms: (step * 1000.0).round().clamp(1.0, f64::from(u16::MAX)) as u16,
        }
    }

    /// The flag SIGINT/SIGTERM set (see [`Link::watch_signals`]); setting it by hand
    /// stops the link at the next period too.
    pub fn interrupt_flag(&self) -> Arc<AtomicBool> {
        self.interrupt.clone()
    }

    /// Set the interrupt flag on SIGINT and SIGTERM (a second SIGINT ends the
    /// process as usual).
    pub fn watch_signals(&self) -> Result<(), String> {
        use signal_hook::consts::{SIGINT, SIGTERM};
        for sig in [SIGINT, SIGTERM] {
            signal_hook::flag::register_conditional_shutdown(sig, 1, self.interrupt.clone())
                .map_err(|e| format!("cannot watch signal {sig}: {e}"))?;
            signal_hook::flag::register(sig, self.interrupt.clone())
                .map_err(|e| format!("cannot watch signal {sig}: {e}"))?;
        }
        Ok(())
    }

    /// Counters.
    pub fn stats(&self) -> LinkStats {
        self.stats
    }

    /// The latest joint positions from the modules, rad.
    pub fn feedback(&self) -> Joints {
        self.feedback
    }

    /// The step time sent with every FSTEP, ms.
    pub fn step_ms(&self) -> u16 {
        self.step_ms
    }

    /// Whether start-up succeeded and nothing has halted the arm since.
    pub fn is_ready(&self) -> bool {
        self.ready && !self.halted
    }

    fn send(&mut self, m: Message) -> Result<(), LinkError> {
        self.session.sent(&m);
        let f = encode(&m);
        self.stats.sent += 1;
        self.bus.send(&f).map_err(|e| self.err(None, e.to_string()))
    }

    fn err(&self, module: Option<ModuleId>, cause: String) -> LinkError {
        let joint = module.and_then(|m| self.ids.iter().position(|&x| x == m));
        LinkError {
            module: module.map(ModuleId::get),
            joint,
            joint_name: joint.map(|j| self.robot.joints[j].name.clone()),
            cause,
        }
    }

    /// Send the broadcast halt (twice is not needed: modules do not answer it).
    pub fn halt_all(&mut self) {
        let _ = self.send_halt();
    }

    /// [`Link::halt_all`], saying whether the transport took the frame.
    pub fn send_halt(&mut self) -> Result<(), LinkError> {
        let f = encode(&Message::Broadcast(Broadcast::HaltAll));
        self.stats.sent += 1;
        self.halted = true;
        self.ready = false;
        self.bus.send(&f).map_err(|e| self.err(None, e.to_string()))
    }

    /// Halt, then find out what the module says, and make the error.
    pub fn fault(&mut self, module: Option<ModuleId>, cause: String) -> LinkError {
        self.halt_all();
        let mut cause = cause;
        if let Some(m) = module
            && let Ok(Value::U32(s)) = self.get_quiet(m, Param::CubeState)
        {
            cause = format!("{cause} (CubeState {})", CubeState(s));
            if s & CubeState::TOW_ERROR != 0 {
                let limit = match self.get_quiet(m, Param::MaxDeltaPos) {
                    Ok(v) => format!("{:.4} rad", v.as_f64()),
                    Err(_) => "its limit".into(),
                };
                cause = format!(
                    "{cause}: following error, the joint fell behind its motion profile by more than MaxDeltaPos {limit} (TOW_ERROR) and the module halted"
                );
            }
        }
        self.err(module, cause)
    }

    /// Receive until `want` accepts a reply or `timeout` passes.
    fn await_reply<T>(
        &mut self,
        timeout: f64,
        mut want: impl FnMut(ModuleId, Reply) -> Option<T>,
    ) -> Result<Option<T>, LinkError> {
        let deadline = self.clock.now() + timeout;
        loop {
            let left = deadline - self.clock.now();
            if left <= 0.0 {
                return Ok(None);
            }
            let Some(f) = self
                .bus
                .recv(secs(left))
                .map_err(|e| self.err(None, e.to_string()))?
            else {
                return Ok(None);
            };
            self.stats.received += 1;
            match self.session.decode(&f) {
                Ok(Message::Reply(id, r)) => {
                    if let Some(t) = want(id, r) {
                        return Ok(Some(t));
                    }
                }
                Ok(_) => {}
                Err(e) => return Err(self.err(None, format!("unexpected frame: {e}"))),
            }
        }
    }

    fn get_quiet(&mut self, m: ModuleId, p: Param) -> Result<Value, LinkError> {
        self.send(Message::Command(m, Command::Get(p)))?;
        let t = self.p.command_timeout;
        self.await_reply(t, |id, r| match r {
            Reply::Value(v) if id == m && v.param() == p => Some(v.value()),
            _ => None,
        })?
        .ok_or_else(|| {
            self.err(
                Some(m),
                format!("no answer within {} ms to GetExtended {p:?}", ms(t)),
            )
        })
    }

    fn get(&mut self, m: ModuleId, p: Param) -> Result<Value, LinkError> {
        self.get_quiet(m, p).map_err(|e| self.fault_from(e))
    }

    fn fault_from(&mut self, e: LinkError) -> LinkError {
        self.halt_all();
        e
    }

    fn command(&mut self, m: ModuleId, c: Command) -> Result<(), LinkError> {
        self.send(Message::Command(m, c))?;
        let t = self.p.command_timeout;
        let ok = self.await_reply(t, |id, r| {
            (id == m
                && matches!(
                    (c, r),
                    (Command::Reset, Reply::Reset)
                        | (Command::Home, Reply::Home)
                        | (Command::Halt, Reply::Halt)
                        | (Command::Set(_), Reply::SetAck(_))
                ))
            .then_some(())
        })?;
        ok.ok_or_else(|| {
            self.err(
                Some(m),
                format!("no answer within {} ms to {}", ms(t), command_name(&c)),
            )
        })
    }

    fn set_f32(&mut self, m: ModuleId, p: Param, v: f64) -> Result<(), LinkError> {
        let pv = ParamValue::new(p, Value::F32(v as f32))
            .ok_or_else(|| self.err(Some(m), format!("{p:?} is not an f32 parameter")))?;
        self.command(m, Command::Set(pv))
    }

    fn state(&mut self, m: ModuleId) -> Result<CubeState, LinkError> {
        match self.get(m, Param::CubeState)? {
            Value::U32(s) => Ok(CubeState(s)),
            other => Err(self.fault(
                Some(m),
                format!("CubeState reply of the wrong type {other:?}"),
            )),
        }
    }

    fn f32_param(&mut self, m: ModuleId, p: Param) -> Result<f64, LinkError> {
        match self.get(m, p)? {
            Value::F32(v) if v.is_finite() => Ok(f64::from(v)),
            other => Err(self.fault(
                Some(m),
                format!("{p:?} reply is not a finite f32: {other:?}"),
            )),
        }
    }

    /// Scan, reset, home, read and enforce limits (see the module docs). On any
    /// failure the modules are halted and the error names the module.
    pub fn startup(&mut self) -> Result<Startup, LinkError> {
        let r = self.startup_inner();
        if r.is_err() && !self.halted {
            self.halt_all();
        }
        r
    }

    /// Ask every address for its version at once; the addresses that answered.
    pub fn scan(&mut self) -> Result<Vec<u8>, LinkError> {
        for id in ModuleId::all() {
            self.send(Message::Command(id, Command::Get(Param::DefVersion)))?;
        }
        let mut found = Vec::new();
        let t = self.p.command_timeout.max(0.02);
        self.await_reply(t, |id, r| {
            if matches!(r, Reply::Value(v) if v.param() == Param::DefVersion)
                && !found.contains(&id.get())
            {
                found.push(id.get());
            }
            (found.len() == 31).then_some(())
        })?;
        found.sort_unstable();
        Ok(found)
    }

    fn startup_inner(&mut self) -> Result<Startup, LinkError> {
        let t0 = self.clock.now();
        self.halted = false;
        let found = self.scan()?;
        for &m in &self.ids.clone() {
            if !found.contains(&m.get()) {
                return Err(self.fault(
                    Some(m),
                    "missing from the bus: no answer to the scan (DefVersion)".into(),
                ));
            }
        }
        let others = found
            .iter()
            .copied()
            .filter(|i| !self.ids.iter().any(|m| m.get() == *i))
            .collect();
        let ids = self.ids.clone();
        for &m in &ids {
            let mut tries = 0;
            loop {
                tries += 1;
                match self.command(m, Command::Reset) {
                    Ok(()) => break,
                    Err(e) if tries >= self.p.reset_tries => {
                        return Err(self.fault_from(LinkError {
                            cause: format!("{} ({tries} tries)", e.cause),
                            ..e
                        }));
                    }
                    Err(_) => {}
                }
            }
        }
        let mut serials = Vec::new();
        let mut versions = Vec::new();
        for &m in &ids {
            serials.push(self.get(m, Param::DefCubeSerial)?.as_u32().unwrap_or(0));
            versions.push(self.get(m, Param::DefVersion)?.as_u32().unwrap_or(0) as u16);
            let config = self.get(m, Param::Config)?.as_u32().unwrap_or(0);
            if self.p.sync_motion && config & ModuleConfig::SYNC_MOTION == 0 {
                let pv = ParamValue::new(
                    Param::Config,
                    Value::U32(config | ModuleConfig::SYNC_MOTION),
                );
                if let Some(pv) = pv {
                    self.command(m, Command::Set(pv))
                        .map_err(|e| self.fault_from(e))?;
                }
                let back = self.get(m, Param::Config)?.as_u32().unwrap_or(0);
                if back & ModuleConfig::SYNC_MOTION == 0 {
                    return Err(self.fault(Some(m), "the module did not take SYNC_MOTION".into()));
                }
            }
        }
        // Home those that are not homed; then poll all until HOME_OK.
        for &m in &ids {
            let s = self.state(m)?;
            if s.0 & CubeState::FAULTS != 0 {
                return Err(self.fault(Some(m), format!("in error after reset: {s}")));
            }
            if !s.has(CubeState::HOME_OK) {
                self.command(m, Command::Home)
                    .map_err(|e| self.fault_from(e))?;
            }
        }
        let deadline = self.clock.now() + self.p.homing_timeout;
        loop {
            if self.interrupt.load(Ordering::Relaxed) {
                return Err(self.fault(None, "interrupted (SIGINT/SIGTERM) while homing".into()));
            }
            let mut waiting = None;
            for &m in &ids {
                let s = self.state(m)?;
                if s.0 & CubeState::FAULTS != 0 {
                    return Err(self.fault(Some(m), format!("error while homing: {s}")));
                }
                if !s.has(CubeState::HOME_OK) && waiting.is_none() {
                    waiting = Some(m);
                }
            }
            let Some(m) = waiting else { break };
            if self.clock.now() >= deadline {
                return Err(self.fault(
                    Some(m),
                    format!(
                        "not homed after {} s (HOME_OK never set)",
                        self.p.homing_timeout
                    ),
                ));
            }
            self.clock.sleep(secs(self.p.homing_poll));
        }
        // Limits: the tighter of the module's and the file's.
        let mut positions = [0.0; JOINTS];
        for (i, &m) in ids.iter().enumerate() {
            let min = self.f32_param(m, Param::MinPos)?;
            let max = self.f32_param(m, Param::MaxPos)?;
            let vel = self.f32_param(m, Param::MaxVel)?;
            let acc = self.f32_param(m, Param::MaxAcc)?;
            let j = self.robot.joints[i].clone();
            let eff = (
                min.max(j.min),
                max.min(j.max),
                vel.min(j.velocity),
                acc.min(j.acceleration),
            );
            if !(eff.0 < eff.1 && eff.2 > 0.0 && eff.3 > 0.0) {
                return Err(self.fault(
                    Some(m),
                    format!(
                        "limits do not overlap: module [{min}, {max}] rad, {vel} rad/s, {acc} rad/s²; file [{}, {}] rad",
                        j.min, j.max
                    ),
                ));
            }
            if self.p.write_limits {
                if min < j.min {
                    self.set_f32(m, Param::MinPos, j.min)
                        .map_err(|e| self.fault_from(e))?;
                }
                if max > j.max {
                    self.set_f32(m, Param::MaxPos, j.max)
                        .map_err(|e| self.fault_from(e))?;
                }
            }
            self.limits[i] = eff;
            positions[i] = self.f32_param(m, Param::ActPos)?;
            if !(eff.0..=eff.1).contains(&positions[i]) {
                return Err(self.fault(
                    Some(m),
                    format!(
                        "at {:.4} rad after homing, outside its limits [{:.4}, {:.4}] rad",
                        positions[i], eff.0, eff.1
                    ),
                ));
            }
        }
        for &m in &ids {
            let s = self.state(m)?;
            if !s.has(CubeState::HOME_OK) || s.0 & (CubeState::FAULTS | CubeState::HALTED) != 0 {
                return Err(self.fault(Some(m), format!("not ready after start-up: {s}")));
            }
        }
        self.feedback = positions;
        self.commanded = Some(positions);
        self.velocity = [0.0; JOINTS];
        self.ready = true;
        Ok(Startup {
            found,
            others,
            serials,
            versions,
            positions,
            limits: self.limits.clone(),
            seconds: self.clock.now() - t0,
        })
    }

    /// Check a target against the limits: position, velocity from the last
    /// target over `dt`, and acceleration from the last period's velocity.
    fn check(&self, q: &Joints, dt: f64) -> Result<(), (ModuleId, String)> {
        for i in 0..JOINTS {
            let m = self.ids[i];
            let (lo, hi, vmax, amax) = self.limits[i];
            if !q[i].is_finite() {
                return Err((m, format!("NaN target ({})", q[i])));
            }
            if !(lo..=hi).contains(&q[i]) {
                return Err((
                    m,
                    format!(
                        "target {:.4} rad beyond its limits [{lo:.4}, {hi:.4}] rad",
                        q[i]
                    ),
                ));
            }
            if let Some(prev) = self.commanded {
                let v = (q[i] - prev[i]).abs() / dt;
                if v > vmax * 1.000_001 {
                    return Err((
                        m,
                        format!(
                            "target needs {v:.3} rad/s, beyond its velocity limit {vmax:.3} rad/s"
                        ),
                    ));
                }
                let v = (q[i] - prev[i]) / dt;
                let a = (v - self.velocity[i]).abs() / dt;
                if a > amax * 1.000_001 + 1e-9 {
                    return Err((
                        m,
                        format!(
                            "target needs {a:.3} rad/s² (from {:.3} to {v:.3} rad/s in {} ms), beyond its acceleration limit {amax:.3} rad/s²",
                            self.velocity[i],
                            ms(dt)
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// One control period: FSTEP_ACK to every joint, collect the acknowledges (the
    /// feedback), broadcast StartMotion. Any fault halts everything.
    pub fn cycle(&mut self, q: &Joints) -> Result<Joints, LinkError> {
        if !self.ready || self.halted {
            return Err(self.fault(None, "not started, or halted: no motion".into()));
        }
        if self.interrupt.load(Ordering::Relaxed) {
            return Err(self.fault(None, "interrupted (SIGINT/SIGTERM)".into()));
        }
        if let Err((m, cause)) = self.check(q, self.dt) {
            return Err(self.fault(Some(m), cause));
        }
        let t0 = self.clock.now();
        for (i, &target) in q.iter().enumerate() {
            let motion = Motion::FStep {
                pos: target as f32,
                ms: self.step_ms,
            };
            self.send(Message::Command(
                self.ids[i],
                Command::Move { motion, ack: true },
            ))
            .map_err(|e| self.fault_from(e))?;
        }
        let mut got: [Option<(f64, ShortState)>; JOINTS] = [None; JOINTS];
        let ids = self.ids.clone();
        let t = self.p.ack_timeout;
        let r = self.await_reply(t, |id, r| {
            if let Reply::MotionState {
                kind: MotionKind::FStep,
                pos,
                state,
                ..
            } = r
                && let Some(i) = ids.iter().position(|&m| m == id)
            {
                got[i] = Some((f64::from(pos), state));
                // One NOT_OK is enough: halt without waiting for the others.
                if state.has(ShortState::NOT_OK) {
                    return Some(());
                }
            }
            got.iter().all(Option::is_some).then_some(())
        });
        if let Err(e) = r {
            return Err(self.fault_from(e));
        }
        self.stats.worst_ack = self.stats.worst_ack.max(self.clock.now() - t0);
        if let Some(i) = got
            .iter()
            .position(|g| g.is_some_and(|(_, s)| s.has(ShortState::NOT_OK)))
        {
            let s = got[i].map(|(_, s)| s).unwrap_or_default();
            return Err(self.fault(Some(ids[i]), format!("acknowledge says {s}")));
        }
        for (i, g) in got.iter().enumerate() {
            match g {
                None => {
                    return Err(self.fault(
                        Some(ids[i]),
                        format!("no acknowledge within {} ms to FSTEP_ACK", ms(t)),
                    ));
                }
                Some((p, _)) if !p.is_finite() => {
                    return Err(
                        self.fault(Some(ids[i]), "acknowledge carries a NaN position".into())
                    );
                }
                Some((p, _)) => self.feedback[i] = *p,
            }
        }
        self.send(Message::Broadcast(Broadcast::StartMotion))
            .map_err(|e| self.fault_from(e))?;
        if let Some(prev) = self.commanded {
            for i in 0..JOINTS {
                self.velocity[i] = (q[i] - prev[i]) / self.dt;
            }
        }
        self.commanded = Some(*q);
        self.stats.cycles += 1;
        Ok(self.feedback)
    }

    /// The targets streamed last, rad.
    pub fn commanded(&self) -> Option<Joints> {
        self.commanded
    }

    /// The velocity the last targets implied, rad/s.
    pub fn velocity(&self) -> Joints {
        self.velocity
    }

    /// The next period's targets on the way to `want` that stay within `margin`
    /// of every joint's velocity and acceleration limits: per joint the ramp a
    /// module runs (speed up by at most `margin × a dt` from the last period's
    /// velocity, no faster than `margin × v`, and slow enough to stop at `want`),
    /// so [`Link::cycle`] takes them. Worlds shape their commands with it.
    pub fn shape(&self, want: &Joints, margin: f64) -> Joints {
        self.shape_with(want, margin, margin)
    }

    fn shape_with(&self, want: &Joints, vfrac: f64, afrac: f64) -> Joints {
        let from = self.commanded.unwrap_or(self.feedback);
        let dt = self.dt;
        let mut q = from;
        for i in 0..JOINTS {
            let (lo, hi, vmax, amax) = self.limits[i];
            let (vm, ah) = (vfrac * vmax, afrac * amax * dt);
            let v0 = self.velocity[i];
            let d = want[i] - from[i];
            if !d.is_finite() {
                q[i] = want[i];
                continue;
            }
            let speed = (d.abs() / dt).min(vm).min(brake_speed(d.abs(), ah, dt));
            let v = v0 + (d.signum() * speed - v0).clamp(-ah, ah);
            // Arriving this period: exactly there (no rounding left over).
            let to = if (d - v * dt).abs() <= 1e-12 {
                want[i]
            } else {
                from[i] + v * dt
            };
            q[i] = to.clamp(lo, hi);
        }
        q
    }

    /// Stream from the current position to `target` at `approach_speed` of the
    /// velocity limits (on a ramp under the acceleration limits), one period at a
    /// time (sleeping on the clock), until every joint is within
    /// `approach_tolerance`.
    pub fn approach(&mut self, target: &Joints) -> Result<(), LinkError> {
        let dt = self.dt;
        let start = self.commanded.unwrap_or(self.feedback);
        let mut far = 0.0f64;
        for i in 0..JOINTS {
            let v = self.limits[i].2 * self.p.approach_speed;
            far = far.max((target[i] - start[i]).abs() / v + v / self.limits[i].3);
        }
        let give_up = self.clock.now() + far * 2.0 + 2.0;
        loop {
            let q = self.shape_with(target, self.p.approach_speed, 0.98);
            let next = self.clock.now() + dt;
            let fb = self.cycle(&q)?;
            let off = (0..JOINTS)
                .map(|i| (fb[i] - target[i]).abs())
                .fold(0.0, f64::max);
            if q == *target && off <= self.p.approach_tolerance {
                return Ok(());
            }
            if self.clock.now() > give_up {
                return Err(self.fault(
                    None,
                    format!("start pose not reached (still {off:.4} rad off)"),
                ));
            }
            let left = next - self.clock.now();
            self.clock.sleep(secs(left));
        }
    }

    /// End: halt every module (a finished run leaves the arm halted).
    pub fn finish(&mut self) {
        if !self.halted {
            self.halt_all();
        }
    }

    /// The frames of a broadcast halt, for tests: `0x100 [02]`.
    pub fn halt_frame() -> CanFrame {
        encode(&Message::Broadcast(Broadcast::HaltAll))
    }

    /// Read one module's CubeState (lab tool).
    pub fn module_state(&mut self, m: ModuleId) -> Result<CubeState, LinkError> {
        match self.get_quiet(m, Param::CubeState)? {
            Value::U32(s) => Ok(CubeState(s)),
            other => Err(self.err(Some(m), format!("CubeState of the wrong type {other:?}"))),
        }
    }

    /// Read one module's position (lab tool).
    pub fn module_position(&mut self, m: ModuleId) -> Result<f64, LinkError> {
        Ok(self.get_quiet(m, Param::ActPos)?.as_f64())
    }

    /// The robot.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }
}

impl Drop for Link {
    fn drop(&mut self) {
        if self.ready && !self.halted {
            self.halt_all();
        }
    }
}

fn ms(s: f64) -> String {
    format!("{:.0}", s * 1000.0)
}

fn command_name(c: &Command) -> String {
    match c {
        Command::Set(pv) => format!("SetExtended {:?}", pv.param()),
        other => format!("{other:?}"),
    }
}
