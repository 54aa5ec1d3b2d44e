//! A run's events as `dfc events` reads them off its trace (`trace::events`): a
//! node is "on" above +0.5 and "off" below −0.5; world events come from the world.

use dfc::trace::Trace;
use dfc::trace::events::{EventOptions, extract};

/// The events of one run, `(time, "source name")` in time order, e.g.
/// `(0.34, "mtc.int on")` or `(0.675, "world caught")`.
pub struct EventLog {
    /// The events.
    pub events: Vec<(f64, String)>,
}

impl EventLog {
    pub fn count(&self, what: &str) -> usize {
        self.events.iter().filter(|(_, e)| e == what).count()
    }

    /// `what` happened exactly `n` times.
    pub fn assert_count(&self, what: &str, n: usize, run: &str) {
        assert_eq!(self.count(what), n, "{run}: '{what}':\n{}", self.render());
    }

    pub fn first(&self, what: &str) -> Option<f64> {
        self.events.iter().find(|(_, e)| e == what).map(|(t, _)| *t)
    }

    /// Whether `node` is on at the end of the run.
    pub fn is_on(&self, node: &str) -> bool {
        let (on, off) = (format!("{node} on"), format!("{node} off"));
        self.events
            .iter()
            .rev()
            .find(|(_, e)| *e == on || *e == off)
            .is_some_and(|(_, e)| *e == on)
    }

    pub fn render(&self) -> String {
        self.events
            .iter()
            .map(|(t, e)| format!("  {t:.3} {e}"))
            .collect::<Vec<_>>()
            .join("\n")
    }

    /// Each of `seq` occurs, in this order (other events may come between;
    /// events of the same step count as simultaneous, in any order).
    pub fn assert_in_order(&self, seq: &[&str], run: &str) {
        let mut used = vec![false; self.events.len()];
        let mut since = f64::NEG_INFINITY;
        for want in seq {
            let hit = self
                .events
                .iter()
                .enumerate()
                .position(|(i, (t, e))| !used[i] && *t >= since - 1e-9 && e == want);
            match hit {
                Some(i) => {
                    used[i] = true;
                    since = self.events[i].0;
                }
                None => panic!(
                    "{run}: expected '{want}' at or after {since:.3} s in the sequence {seq:?}; the run:\n{}",
                    self.render()
                ),
            }
        }
    }
}

impl EventLog {
    /// The events of `trace`.
    pub fn of(trace: &Trace) -> EventLog {
        let events = extract(trace, &EventOptions::default())
            .into_iter()
            .map(|e| (e.t, format!("{} {}", e.source, e.name)))
            .collect();
        EventLog { events }
    }

    /// Times at which `what` happened.
    pub fn times(&self, what: &str) -> Vec<f64> {
        self.events
            .iter()
            .filter(|(_, e)| e == what)
            .map(|(t, _)| *t)
            .collect()
    }
}
