//! Time for the link and the simulated modules: the wall clock, or a virtual clock
//! that only moves when told (lock-step runs, deterministic tests).
//!
//! Everything that waits — a read timeout, the 100 ms homing poll, the pause between
//! control periods — waits through a [`Clock`], so the same start-up and streaming
//! code runs against hardware in real time and against the in-process simulated bus
//! in virtual time, where a 15 s homing timeout costs nothing.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// The real-time pace of a stream of control periods: the moment of the last one,
/// and the check that the next came within its period (plus a slack).
#[derive(Debug, Clone, Copy, Default)]
pub struct Pace {
    last: Option<Instant>,
}

impl Pace {
    /// Mark a control period now; `Err` with the missed-deadline text when it came
    /// more than `dt · (1 + slack)` after the last one.
    pub fn period(&mut self, dt: f64, slack: f64) -> Result<(), String> {
        let now = Instant::now();
        let last = self.last.replace(now);
        match last.map(|l| (now - l).as_secs_f64()) {
            Some(gap) if gap > dt * (1.0 + slack) => Err(format!(
                "missed deadline: {:.1} ms between control periods (dt = {:.1} ms)",
                gap * 1e3,
                dt * 1e3
            )),
            _ => Ok(()),
        }
    }
}

/// A source of time that can also be waited on.
pub trait Clock: Send + Sync {
    /// Seconds since the clock's start.
    fn now(&self) -> f64;
    /// Wait `d` (the virtual clock moves on by `d` at once).
    fn sleep(&self, d: Duration);
    /// Whether time only moves when told (then nothing real can happen meanwhile).
    fn is_virtual(&self) -> bool;
}

/// The wall clock, from the moment it was made.
#[derive(Debug, Clone, Copy)]
pub struct WallClock(Instant);

impl WallClock {
    /// A wall clock starting now.
    pub fn new() -> Self {
        Self(Instant::now())
    }
}

impl Default for WallClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for WallClock {
    fn now(&self) -> f64 {
        self.0.elapsed().as_secs_f64()
    }
    fn sleep(&self, d: Duration) {
        std::thread::sleep(d);
    }
    fn is_virtual(&self) -> bool {
        false
    }
}

/// A clock that stands still until [`sleep`](Clock::sleep) or
/// [`advance_to`](VirtualClock::advance_to); clones share one time.
#[derive(Debug, Clone, Default)]
pub struct VirtualClock(Arc<AtomicU64>);

impl VirtualClock {
    /// A virtual clock at 0 s.
    pub fn new() -> Self {
        Self::default()
    }
    /// Move on to `t` seconds (never backwards).
    pub fn advance_to(&self, t: f64) {
        let _ = self
            .0
            .fetch_update(Ordering::SeqCst, Ordering::SeqCst, |old| {
                (t > f64::from_bits(old)).then_some(t.to_bits())
            });
    }
    /// Move on by `d` seconds.
    pub fn advance(&self, d: f64) {
        self.advance_to(self.now() + d.max(0.0));
    }
}

impl Clock for VirtualClock {
    fn now(&self) -> f64 {
        f64::from_bits(self.0.load(Ordering::SeqCst))
    }
    fn sleep(&self, d: Duration) {
        self.advance(d.as_secs_f64());
    }
    fn is_virtual(&self) -> bool {
        true
    }
}

/// A shared clock.
pub type SharedClock = Arc<dyn Clock>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn virtual_time_moves_only_forward_and_when_told() {
        let c = VirtualClock::new();
        let d = c.clone();
        assert_eq!(c.now(), 0.0);
        c.sleep(Duration::from_millis(100));
        assert!((d.now() - 0.1).abs() < 1e-12);
        d.advance_to(0.05);
        assert!((c.now() - 0.1).abs() < 1e-12);
        c.advance(0.9);
        assert!((c.now() - 1.0).abs() < 1e-12);
        assert!(c.is_virtual() && !WallClock::new().is_virtual());
    }
}
