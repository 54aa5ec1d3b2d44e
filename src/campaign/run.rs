//! Running many sequences on `jobs` threads.
//!
//! Workers take the next index from a shared counter (dynamic load balancing:
//! sequences last from a second to minutes), run it and send the result to the
//! calling thread, which hands results to `sink` in the order of `indices` (a
//! small reorder buffer holds the ones that finished early). A sequence's result
//! depends on its index only, so the output is the same for any number of jobs.
//! When `stop` is raised the workers abandon their sequences and the ones already
//! finished are still handed over (those past a gap out of order), so nothing
//! finished is lost.

use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use super::results::{End, Sequence};
use super::sequence::Setup;

/// What a [`run`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunStats {
    /// Sequences finished (handed to the sink).
    pub done: u64,
    /// Whether `stop` cut the run short.
    pub interrupted: bool,
    /// Wall-clock time, s.
    pub wall_s: f64,
    /// Plan steps of the finished sequences.
    pub steps: u64,
    /// Simulated seconds of the finished sequences.
    pub simulated_s: f64,
}

impl RunStats {
    /// Plan steps (world + controller) per wall-clock second, all threads.
    pub fn steps_per_s(&self) -> f64 {
        self.steps as f64 / self.wall_s.max(1e-9)
    }
}

/// Run the sequences `indices` of `setup` on `jobs` threads, handing each
/// finished one to `sink` (on the calling thread, in the order of `indices`
/// unless interrupted). A panic inside a sequence is recorded as a failed
/// sequence. `sink` errors stop the run and are returned.
pub fn run<E>(
    setup: &Setup<'_>,
    indices: &[u64],
    jobs: usize,
    stop: &AtomicBool,
    mut sink: impl FnMut(Sequence) -> Result<(), E>,
) -> Result<RunStats, E> {
    let start = Instant::now();
    let jobs = jobs.clamp(1, indices.len().max(1));
    let next = AtomicUsize::new(0);
    let mut stats = RunStats {
        done: 0,
        interrupted: false,
        wall_s: 0.0,
        steps: 0,
        simulated_s: 0.0,
    };
    // Raised when `stop` is, or when the sink fails; workers and sequences watch it.
    let halt = AtomicBool::new(false);
    let result = std::thread::scope(|scope| {
        let (tx, rx) = mpsc::channel::<(usize, Sequence)>();
        for _ in 0..jobs {
            let tx = tx.clone();
            let (next, halt) = (&next, &halt);
            scope.spawn(move || {
                while !halt.load(Ordering::Relaxed) {
                    let pos = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&index) = indices.get(pos) else {
                        break;
                    };
                    let r = catch_unwind(AssertUnwindSafe(|| setup.run(index, halt)));
                    let seq = match r {
                        Ok(Some(s)) => s,
                        Ok(None) => break,
                        Err(p) => panicked(setup, index, p.as_ref()),
                    };
                    if tx.send((pos, seq)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        let mut pending: BTreeMap<usize, Sequence> = BTreeMap::new();
        let mut want = 0usize;
        let mut deliver = |s: Sequence, stats: &mut RunStats| -> Result<(), E> {
            stats.done += 1;
            stats.steps += s.steps;
            stats.simulated_s += s.t_end;
            sink(s)
        };
        loop {
            let (pos, seq) = match rx.recv_timeout(Duration::from_millis(100)) {
                Ok(m) => m,
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if stop.load(Ordering::Relaxed) {
                        halt.store(true, Ordering::Relaxed);
                    }
                    continue;
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            };
            if stop.load(Ordering::Relaxed) {
                halt.store(true, Ordering::Relaxed);
            }
            pending.insert(pos, seq);
            while let Some(s) = pending.remove(&want) {
                want += 1;
                if let Err(e) = deliver(s, &mut stats) {
                    halt.store(true, Ordering::Relaxed);
                    return Err(e);
                }
            }
        }
        // Interrupted: hand over what finished past the gap.
        for (_, s) in std::mem::take(&mut pending) {
            deliver(s, &mut stats)?;
        }
        Ok(())
    });
    result?;
    stats.interrupted = (stats.done as usize) < indices.len();
    stats.wall_s = start.elapsed().as_secs_f64();
    Ok(stats)
}

fn panicked(setup: &Setup<'_>, index: u64, p: &(dyn std::any::Any + Send)) -> Sequence {
    let msg = p
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".to_owned());
    Sequence {
        index,
        seed: super::seed::sequence_seed(setup.seed, index),
        hits: 0,
        end: End::Failed,
        t_end: 0.0,
        steps: 0,
        reinjections: 0,
        error: Some(format!("panic: {msg}")),
        hit: Vec::new(),
    }
}
