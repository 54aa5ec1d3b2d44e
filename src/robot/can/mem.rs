//! An in-process CAN bus: any number of endpoints, each a [`Transport`]; a frame
//! one endpoint sends reaches every other endpoint, in order, as on a real bus.
//! Endpoints may live in different threads (reads wait on a condition variable), and
//! the bus keeps a [`BusLog`] of every frame with its time on the wall clock.

use std::collections::VecDeque;
use std::sync::{Arc, Condvar, Mutex, PoisonError};
use std::time::{Duration, Instant};

use super::{BusLog, CanFrame, Logged, Transport, TransportError};

struct Shared {
    queues: Mutex<Vec<VecDeque<CanFrame>>>,
    ready: Condvar,
    log: BusLog,
    start: Instant,
}

/// The bus; make endpoints with [`MemBus::endpoint`].
#[derive(Clone)]
pub struct MemBus(Arc<Shared>);

impl Default for MemBus {
    fn default() -> Self {
        Self::new()
    }
}

impl MemBus {
    /// An empty bus.
    pub fn new() -> Self {
        Self(Arc::new(Shared {
            queues: Mutex::new(Vec::new()),
            ready: Condvar::new(),
            log: BusLog::default(),
            start: Instant::now(),
        }))
    }

    /// A new endpoint; `master` marks the PC's side in the log.
    pub fn endpoint(&self, name: &str, master: bool) -> MemPort {
        let mut q = self.0.queues.lock().unwrap_or_else(PoisonError::into_inner);
        q.push(VecDeque::new());
        MemPort {
            bus: self.0.clone(),
            index: q.len() - 1,
            name: format!("mem:{name}"),
            master,
        }
    }

    /// Every frame sent on the bus so far.
    pub fn log(&self) -> BusLog {
        self.0.log.clone()
    }
}

/// One endpoint of a [`MemBus`].
pub struct MemPort {
    bus: Arc<Shared>,
    index: usize,
    name: String,
    master: bool,
}

impl Transport for MemPort {
    fn send(&mut self, frame: &CanFrame) -> Result<(), TransportError> {
        let mut q = self
            .bus
            .queues
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        for (i, queue) in q.iter_mut().enumerate() {
            if i != self.index {
                queue.push_back(*frame);
            }
        }
        self.bus.log.push(Logged {
            t: self.bus.start.elapsed().as_secs_f64(),
            from_master: self.master,
            frame: *frame,
        });
        drop(q);
        self.bus.ready.notify_all();
        Ok(())
    }

    fn recv(&mut self, timeout: Duration) -> Result<Option<CanFrame>, TransportError> {
        let deadline = Instant::now() + timeout;
        let mut q = self
            .bus
            .queues
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        loop {
            if let Some(f) = q.get_mut(self.index).and_then(VecDeque::pop_front) {
                return Ok(Some(f));
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            q = self
                .bus
                .ready
                .wait_timeout(q, deadline - now)
                .unwrap_or_else(PoisonError::into_inner)
                .0;
        }
    }

    fn name(&self) -> String {
        self.name.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_reach_every_other_endpoint_across_threads() {
        let bus = MemBus::new();
        let mut a = bus.endpoint("a", true);
        let mut b = bus.endpoint("b", false);
        let mut c = bus.endpoint("c", false);
        let f = CanFrame::standard(0x100, &[0x02]).unwrap();
        let h = std::thread::spawn(move || b.recv(Duration::from_secs(2)).unwrap());
        std::thread::sleep(Duration::from_millis(5));
        a.send(&f).unwrap();
        assert_eq!(h.join().unwrap(), Some(f));
        assert_eq!(c.recv(Duration::ZERO).unwrap(), Some(f));
        assert_eq!(a.recv(Duration::from_millis(1)).unwrap(), None);
        let log = bus.log().snapshot();
        assert_eq!(log.len(), 1);
        assert!(log[0].from_master);
    }
}
