//! The thread that owns a trace's MCAP writer.
//!
//! Compressing a step's messages and writing them out costs more than the step
//! itself (catching, compact encoding: zstd alone took a third of a recorded run,
//! the step a fifth; docs/runtime.md, "Traces"). So the recorder only encodes: it
//! appends each message to a [`Batch`] and hands full batches to this thread, which
//! writes, compresses and flushes beside the simulation. A fixed set of batches
//! circulates (made when the recorder is, handed back emptied by the writer), so
//! recording allocates nothing once each has been filled once; a writer that falls
//! behind (a slow disk) makes the recorder wait for a batch to come back, so it
//! slows the run down rather than letting memory grow.

use std::collections::VecDeque;
use std::io::{Seek, Write};
use std::sync::mpsc::{self, Receiver, SyncSender};
use std::sync::{Arc, Condvar, Mutex, PoisonError};
use std::thread::JoinHandle;

use mcap::records::MessageHeader;

use super::TraceError;

/// A batch is handed over once it holds this many bytes (or at a flush).
const BATCH_BYTES: usize = 64 * 1024;
/// Batches in circulation. With [`BATCH_BYTES`], at most 0.5 MiB is queued for the
/// writer: what a run killed outright (SIGKILL) can lose on top of the chunk
/// being written.
const BATCHES: usize = 8;

/// Encoded messages back to back, with the header and end of each.
pub(super) struct Batch {
    bytes: Vec<u8>,
    ends: Vec<(MessageHeader, usize)>,
}

impl Batch {
    fn new() -> Self {
        Self {
            bytes: Vec::with_capacity(BATCH_BYTES + 16 * 1024),
            ends: Vec::with_capacity(256),
        }
    }

    /// The buffer to append the next message's bytes to.
    pub(super) fn bytes(&mut self) -> &mut Vec<u8> {
        &mut self.bytes
    }

    /// Close the message appended since the last call, under `header`.
    pub(super) fn push(&mut self, header: MessageHeader) {
        self.ends.push((header, self.bytes.len()));
    }

    fn clear(&mut self) {
        self.bytes.clear();
        self.ends.clear();
    }
}

/// The empty batches, handed back by the writer. A mutex and a condition
/// variable rather than a channel: waiting on them allocates nothing (a
/// channel's first blocking receive on a thread does), so a recorder that has to
/// wait for its writer stays allocation-free too.
struct Pool {
    state: Mutex<Spare>,
    returned: Condvar,
}

struct Spare {
    /// First in, first out, so every batch takes its turn: each has grown to
    /// its working size once the first few have been written.
    batches: VecDeque<Batch>,
    /// The writer has stopped: nothing more comes back.
    closed: bool,
}

impl Pool {
    fn lock(&self) -> std::sync::MutexGuard<'_, Spare> {
        // A panic elsewhere cannot leave the list inconsistent.
        self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// An empty batch, waiting for the writer if need be; `None` once it stopped.
    fn take(&self) -> Option<Batch> {
        let mut spare = self.lock();
        loop {
            if let Some(b) = spare.batches.pop_front() {
                return Some(b);
            }
            if spare.closed {
                return None;
            }
            spare = self
                .returned
                .wait(spare)
                .unwrap_or_else(PoisonError::into_inner);
        }
    }

    fn give_back(&self, batch: Batch) {
        self.lock().batches.push_back(batch);
        self.returned.notify_one();
    }
}

/// Closes the pool when the writer thread ends, however it ends.
struct Closer(Arc<Pool>);

impl Drop for Closer {
    fn drop(&mut self) {
        self.0.lock().closed = true;
        self.0.returned.notify_all();
    }
}

/// What the recorder hands its writer, in the order it is to be written.
enum Job {
    Messages(Batch),
    Metadata(mcap::records::Metadata),
    /// Finish the current chunk and push everything to the file.
    Flush,
}

/// The recorder's end of the writer thread. Dropping it finishes the file (best
/// effort); [`finish`](WriterThread::finish) does and reports errors.
pub(super) struct WriterThread {
    path: String,
    jobs: Option<SyncSender<Job>>,
    pool: Arc<Pool>,
    thread: Option<JoinHandle<Result<(), TraceError>>>,
    current: Batch,
}

/// An MCAP error with its causes: the crate's I/O error says only that a write
/// failed, its source says why ("No space left on device").
pub(super) fn mcap_err(path: &str, e: mcap::McapError) -> TraceError {
    let mut message = e.to_string();
    let mut cause = std::error::Error::source(&e);
    while let Some(c) = cause {
        message.push_str(": ");
        message.push_str(&c.to_string());
        cause = c.source();
    }
    TraceError::Mcap {
        path: path.to_string(),
        message,
    }
}

impl WriterThread {
    /// Move `writer` (schemas and channels already declared) to a new thread.
    pub(super) fn spawn<W: Write + Seek + Send + 'static>(
        path: String,
        writer: mcap::Writer<W>,
    ) -> Result<Self, TraceError> {
        // Room for every batch with a flush or metadata record after each: the
        // recorder waits for spare batches, not for room in the queue.
        let (jobs, queue) = mpsc::sync_channel(2 * BATCHES + 2);
        let mut batches = VecDeque::with_capacity(BATCHES);
        batches.extend((1..BATCHES).map(|_| Batch::new()));
        let pool = Arc::new(Pool {
            state: Mutex::new(Spare {
                batches,
                closed: false,
            }),
            returned: Condvar::new(),
        });
        let closer = Closer(Arc::clone(&pool));
        let p = path.clone();
        let thread = std::thread::Builder::new()
            .name("dfc-trace".into())
            .spawn(move || write(&p, writer, queue, closer))
            .map_err(|e| TraceError::Io {
                path: path.clone(),
                source: e,
            })?;
        Ok(Self {
            path,
            jobs: Some(jobs),
            pool,
            thread: Some(thread),
            current: Batch::new(),
        })
    }

    /// The batch messages are appended to.
    pub(super) fn batch(&mut self) -> &mut Batch {
        &mut self.current
    }

    /// Hand the batch over if it is full.
    pub(super) fn submit_if_full(&mut self) -> Result<(), TraceError> {
        if self.current.bytes.len() >= BATCH_BYTES {
            self.submit()?;
        }
        Ok(())
    }

    /// Hand the batch over (if it holds anything) and start an empty one.
    fn submit(&mut self) -> Result<(), TraceError> {
        if self.current.ends.is_empty() {
            return Ok(());
        }
        let Some(next) = self.pool.take() else {
            return Err(self.stopped());
        };
        let full = std::mem::replace(&mut self.current, next);
        self.send(Job::Messages(full))
    }

    fn send(&mut self, job: Job) -> Result<(), TraceError> {
        let sent = match &self.jobs {
            Some(jobs) => jobs.send(job).is_ok(),
            None => false,
        };
        if sent { Ok(()) } else { Err(self.stopped()) }
    }

    /// The writer has gone: its error, once; afterwards a plain statement.
    fn stopped(&mut self) -> TraceError {
        self.join()
            .err()
            .unwrap_or_else(|| self.error("the trace writer stopped after an earlier error"))
    }

    /// Hang up and wait for the writer to end: what it returned.
    fn join(&mut self) -> Result<(), TraceError> {
        self.jobs = None;
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(r)) => r,
            Some(Err(_)) => Err(self.error("the trace writer thread panicked")),
            None => Err(self.error("the trace writer stopped after an earlier error")),
        }
    }

    fn error(&self, message: &str) -> TraceError {
        TraceError::Mcap {
            path: self.path.clone(),
            message: message.into(),
        }
    }

    /// Write a metadata record after the messages so far.
    pub(super) fn metadata(&mut self, m: mcap::records::Metadata) -> Result<(), TraceError> {
        self.submit()?;
        self.send(Job::Metadata(m))
    }

    /// Finish the chunk and push everything recorded so far to the file (the
    /// writer does it when it reaches this point of the queue).
    pub(super) fn flush(&mut self) -> Result<(), TraceError> {
        self.submit()?;
        self.send(Job::Flush)
    }

    /// Write what is queued, then the summary and footer, and wait for the file
    /// to be complete.
    pub(super) fn finish(mut self) -> Result<(), TraceError> {
        self.submit()?;
        self.join()
    }
}

impl Drop for WriterThread {
    fn drop(&mut self) {
        if self.thread.is_some() {
            let _ = self.submit();
            let _ = self.join();
        }
    }
}

/// The writer thread: every job in order, then the summary and footer once the
/// recorder hangs up.
fn write<W: Write + Seek>(
    path: &str,
    mut writer: mcap::Writer<W>,
    jobs: Receiver<Job>,
    pool: Closer,
) -> Result<(), TraceError> {
    for job in jobs {
        match job {
            Job::Messages(mut batch) => {
                let mut start = 0;
                for (header, end) in &batch.ends {
                    writer
                        .write_to_known_channel(header, &batch.bytes[start..*end])
                        .map_err(|e| mcap_err(path, e))?;
                    start = *end;
                }
                batch.clear();
                pool.0.give_back(batch);
            }
            Job::Metadata(m) => writer.write_metadata(&m).map_err(|e| mcap_err(path, e))?,
            Job::Flush => writer.flush().map_err(|e| mcap_err(path, e))?,
        }
    }
    writer.finish().map_err(|e| mcap_err(path, e))?;
    // `finish` wrote the footer into the buffered writer; push it to the file.
    writer.into_inner().flush().map_err(|e| TraceError::Io {
        path: path.to_string(),
        source: e,
    })
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;
    use std::io::{self, Cursor, SeekFrom};
    use std::sync::Arc;
    use std::sync::atomic::{AtomicU64, Ordering};

    use super::*;

    /// Takes `budget` bytes, then refuses every write as a full disk does.
    struct Full {
        inner: Cursor<Vec<u8>>,
        budget: u64,
        /// The file's length so far, for the test to read.
        len: Arc<AtomicU64>,
    }

    impl Write for Full {
        fn write(&mut self, b: &[u8]) -> io::Result<usize> {
            if self.inner.position() + b.len() as u64 > self.budget {
                return Err(io::Error::from_raw_os_error(28)); // ENOSPC
            }
            let n = self.inner.write(b)?;
            self.len.fetch_max(self.inner.position(), Ordering::Relaxed);
            Ok(n)
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    impl Seek for Full {
        fn seek(&mut self, to: SeekFrom) -> io::Result<u64> {
            self.inner.seek(to)
        }
    }

    fn thread(budget: u64, len: &Arc<AtomicU64>) -> (WriterThread, u16) {
        let sink = Full {
            inner: Cursor::new(Vec::new()),
            budget,
            len: Arc::clone(len),
        };
        let mut w = mcap::WriteOptions::new()
            .compression(None)
            .create(sink)
            .expect("header fits");
        let schema = w.add_schema("x", "jsonschema", b"{}").expect("schema");
        let channel = w
            .add_channel(schema, "x", "json", &BTreeMap::new())
            .expect("channel");
        (
            WriterThread::spawn("sink".into(), w).expect("thread"),
            channel,
        )
    }

    fn message(t: &mut WriterThread, channel: u16, k: u32) -> Result<(), TraceError> {
        let batch = t.batch();
        batch.bytes().extend_from_slice(&[7; 1000]);
        batch.push(MessageHeader {
            channel_id: channel,
            sequence: k,
            log_time: u64::from(k),
            publish_time: u64::from(k),
        });
        t.submit_if_full()
    }

    #[test]
    fn a_write_error_comes_back_with_its_cause() {
        let (mut t, channel) = thread(200_000, &Arc::default());
        let err = (0..100_000)
            .find_map(|k| message(&mut t, channel, k).err())
            .expect("an error before 100 MB are taken");
        let msg = err.to_string();
        assert!(msg.starts_with("sink: "), "{msg}");
        assert!(msg.contains("No space left on device"), "{msg}");
        // Afterwards: refused, not hung.
        let again = (0..1000).find_map(|k| message(&mut t, channel, k).err());
        assert!(again.is_some_and(|e| e.to_string().contains("earlier error")));
        assert!(t.finish().is_err());
    }

    #[test]
    fn finish_reports_a_failure_in_the_summary() {
        let record = |budget| {
            let len = Arc::default();
            let (mut t, channel) = thread(budget, &len);
            for k in 0..30 {
                message(&mut t, channel, k).expect("queued");
            }
            (t.finish(), len.load(Ordering::Relaxed))
        };
        let (done, whole) = record(u64::MAX);
        done.expect("a file with room");
        // Every message fits; the end of the footer does not.
        let (short, _) = record(whole - 4);
        let err = short.expect_err("the footer does not fit");
        assert!(err.to_string().contains("No space left"), "{err}");
    }
}
