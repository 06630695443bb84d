//! `frames.log` and `signals.csv` written by a thread of their own, fed binary records through
//! two bounded wait-free rings.
//!
//! Why: formatting text is the most expensive thing the bench does per step that is not physics
//! or the controller (a candump line per frame, 26 shortest-round-trip numbers per row), and the
//! loop should not make the `write` system calls either, least of all in a real-time run. So the
//! loop only copies a 24-byte frame record or a row of `f64`s into a single-producer ring
//! (`rtrb`); the writer thread, at normal priority, turns them into the same text as before and
//! writes it in 64 KB whole-line chunks. On two cores the text costs the loop nothing but the copy.
//!
//! Guarantees kept from the in-loop writer:
//! - nothing is dropped: when a ring is full the loop waits for the writer (evidence is the
//!   product; a run that cannot record must not pretend it did);
//! - memory is bounded: the rings and two 64 KB buffers, whatever the run's length;
//! - the files grow during the run and always hold whole lines;
//! - an I/O error (a full disk) reaches the loop at its next record, naming the file, and the run
//!   ends as "output failed";
//! - [`Streams::close`] (and dropping) drains both rings and flushes before it returns.

use std::io::{BufWriter, Write};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use dbc::candump::LineWriter;
use firmware_link::frame::Frame;

use super::{STREAM_BUFFER, io_err, text};
use crate::BenchError;
use crate::record::Column;

/// One CAN frame as the loop saw it.
#[derive(Clone, Copy, Debug)]
pub(super) struct FrameRecord {
    pub time_us: u64,
    pub frame: Frame,
}

/// One row of `signals.csv`, in [`Column::ALL`] order.
pub(super) type Row = [f64; Column::COUNT];

/// Frames the ring holds: about 18 s of the regen message set at 1 kHz (1.5 MB).
const FRAME_RING: usize = 1 << 16;
/// Rows the ring holds: 41 s at 100 Hz (0.85 MB).
const ROW_RING: usize = 1 << 12;
/// How long the writer sleeps when both rings are empty; the loop also wakes it when a ring fills.
const IDLE: Duration = Duration::from_millis(5);

/// A writer sink: any `Write` the thread can own.
pub type Sink = Box<dyn Write + Send>;

struct Shared {
    done: AtomicBool,
    failed: AtomicBool,
    /// Times the loop found a ring full and waited for the writer.
    waits: AtomicU64,
}

/// The loop's end of the two streams.
pub(super) struct Streams {
    frames: Option<rtrb::Producer<FrameRecord>>,
    rows: rtrb::Producer<Row>,
    shared: Arc<Shared>,
    thread: Option<JoinHandle<Result<(), BenchError>>>,
    /// Why the writer cannot go on, when it is known before anyone asked (no thread).
    error: Option<BenchError>,
    dir: PathBuf,
}

impl Streams {
    /// Starts the writer thread; `header` is written first to `signals`.
    pub fn start(dir: PathBuf, frames: Option<Sink>, signals: Sink, candump: LineWriter, header: Vec<u8>) -> Self {
        let shared =
            Arc::new(Shared { done: AtomicBool::new(false), failed: AtomicBool::new(false), waits: AtomicU64::new(0) });
        let (frames_tx, frames_rx) = match frames {
            Some(sink) => {
                let (tx, rx) = rtrb::RingBuffer::new(FRAME_RING);
                (Some(tx), Some((rx, BufWriter::with_capacity(STREAM_BUFFER, sink))))
            }
            None => (None, None),
        };
        let (rows_tx, rows_rx) = rtrb::RingBuffer::new(ROW_RING);
        let writer = Writer {
            frames: frames_rx,
            rows: rows_rx,
            signals: BufWriter::with_capacity(STREAM_BUFFER, signals),
            candump,
            line: Vec::with_capacity(STREAM_BUFFER + 128),
            row: header,
            shared: Arc::clone(&shared),
            dir: dir.clone(),
        };
        let thread = std::thread::Builder::new().name("evidence-writer".into()).spawn(move || writer.run());
        match thread {
            Ok(t) => Self { frames: frames_tx, rows: rows_tx, shared, thread: Some(t), error: None, dir },
            Err(e) => {
                // No thread, no evidence: every record fails with this.
                shared.failed.store(true, Ordering::Relaxed);
                let why = io_err(&dir, "cannot start the evidence writer thread", e);
                Self { frames: frames_tx, rows: rows_tx, shared, thread: None, error: Some(why), dir }
            }
        }
    }

    /// Whether frames are recorded.
    pub fn records_frames(&self) -> bool {
        self.frames.is_some()
    }

    /// Queues a frame; waits while the ring is full.
    pub fn frame(&mut self, f: FrameRecord) -> Result<(), BenchError> {
        let Some(tx) = self.frames.as_mut() else { return Ok(()) };
        if let Err(rtrb::PushError::Full(back)) = tx.push(f) {
            return self.wait_push_frame(back);
        }
        Ok(())
    }

    /// Queues a row; waits while the ring is full.
    pub fn row(&mut self, r: &Row) -> Result<(), BenchError> {
        if self.shared.failed.load(Ordering::Relaxed) {
            return Err(self.failure());
        }
        if let Err(rtrb::PushError::Full(back)) = self.rows.push(*r) {
            return self.wait_push_row(back);
        }
        Ok(())
    }

    /// Times the loop has waited on a full ring (the writer could not keep up).
    pub fn waits(&self) -> u64 {
        self.shared.waits.load(Ordering::Relaxed)
    }

    #[cold]
    fn wait_push_frame(&mut self, mut f: FrameRecord) -> Result<(), BenchError> {
        self.shared.waits.fetch_add(1, Ordering::Relaxed);
        loop {
            self.wake_or_fail()?;
            match self.frames.as_mut().map(|tx| tx.push(f)) {
                Some(Err(rtrb::PushError::Full(back))) => f = back,
                _ => return Ok(()),
            }
        }
    }

    #[cold]
    fn wait_push_row(&mut self, mut r: Row) -> Result<(), BenchError> {
        self.shared.waits.fetch_add(1, Ordering::Relaxed);
        loop {
            self.wake_or_fail()?;
            match self.rows.push(r) {
                Err(rtrb::PushError::Full(back)) => r = back,
                Ok(()) => return Ok(()),
            }
        }
    }

    /// While waiting on a full ring: wakes the writer and yields, or reports its failure.
    fn wake_or_fail(&mut self) -> Result<(), BenchError> {
        if self.shared.failed.load(Ordering::Relaxed) {
            return Err(self.failure());
        }
        match &self.thread {
            Some(t) => t.thread().unpark(),
            None => return Err(self.failure()),
        }
        std::thread::yield_now();
        Ok(())
    }

    /// The writer's error (the thread has ended, or is ending, once `failed` is set). The first
    /// call gets the error itself; a later one says the evidence is incomplete.
    fn failure(&mut self) -> BenchError {
        let joined = match self.thread.take().map(JoinHandle::join) {
            Some(Ok(Err(e))) => Some(e),
            Some(Err(_)) => Some(self.stopped("the evidence writer thread panicked")),
            Some(Ok(Ok(()))) | None => None,
        };
        joined.or_else(|| self.error.take()).unwrap_or_else(|| self.stopped("the evidence writer has stopped"))
    }

    fn stopped(&self, what: &str) -> BenchError {
        io_err(&self.dir, what, std::io::Error::other("frames.log and signals.csv are incomplete"))
    }

    /// Drains both rings, flushes and ends the writer; the first I/O error if there was one.
    pub fn close(&mut self) -> Result<(), BenchError> {
        self.shared.done.store(true, Ordering::Release);
        let Some(t) = self.thread.take() else {
            return match self.error.take() {
                Some(e) => Err(e),
                None => Ok(()),
            };
        };
        t.thread().unpark();
        t.join().unwrap_or_else(|_| Err(self.stopped("the evidence writer thread panicked")))
    }
}

impl Drop for Streams {
    fn drop(&mut self) {
        // A run that ends without `close` (an error path) still leaves everything it recorded.
        let _ = self.close();
    }
}

/// The thread's end: rings in, text out.
struct Writer {
    frames: Option<(rtrb::Consumer<FrameRecord>, BufWriter<Sink>)>,
    rows: rtrb::Consumer<Row>,
    signals: BufWriter<Sink>,
    candump: LineWriter,
    line: Vec<u8>,
    row: Vec<u8>,
    shared: Arc<Shared>,
    dir: PathBuf,
}

impl Writer {
    fn run(mut self) -> Result<(), BenchError> {
        let r = self.drain_until_done();
        if r.is_err() {
            self.shared.failed.store(true, Ordering::Relaxed);
        }
        r
    }

    fn drain_until_done(&mut self) -> Result<(), BenchError> {
        loop {
            // Read `done` before draining: whatever was pushed before it was set is then drained.
            let done = self.shared.done.load(Ordering::Acquire);
            let busy = self.drain()?;
            if done && !busy {
                return self.flush();
            }
            if !busy {
                std::thread::park_timeout(IDLE);
            }
        }
    }

    /// Formats everything queued; whether there was anything.
    fn drain(&mut self) -> Result<bool, BenchError> {
        let mut busy = false;
        if let Some((rx, sink)) = self.frames.as_mut() {
            while let Ok(f) = rx.pop() {
                busy = true;
                let fr = &f.frame;
                self.candump.write(&mut self.line, f.time_us, fr.raw_id(), fr.is_extended(), fr.data());
                if self.line.len() >= STREAM_BUFFER {
                    sink.write_all(&self.line).map_err(|e| io_err(&self.dir, "frames.log", e))?;
                    self.line.clear();
                }
            }
        }
        while let Ok(values) = self.rows.pop() {
            busy = true;
            for (i, v) in values.iter().enumerate() {
                if i > 0 {
                    self.row.push(b',');
                }
                text::push_f64(&mut self.row, *v);
            }
            self.row.push(b'\n');
            if self.row.len() >= STREAM_BUFFER {
                self.signals.write_all(&self.row).map_err(|e| io_err(&self.dir, "signals.csv", e))?;
                self.row.clear();
            }
        }
        Ok(busy)
    }

    fn flush(&mut self) -> Result<(), BenchError> {
        if let Some((_, sink)) = self.frames.as_mut() {
            sink.write_all(&self.line).and_then(|()| sink.flush()).map_err(|e| io_err(&self.dir, "frames.log", e))?;
            self.line.clear();
        }
        self.signals
            .write_all(&self.row)
            .and_then(|()| self.signals.flush())
            .map_err(|e| io_err(&self.dir, "signals.csv", e))?;
        self.row.clear();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

    use std::sync::Mutex;
    use std::time::Instant;

    use super::*;

    /// A sink whose writes wait until the gate opens; it keeps what it is given.
    #[derive(Clone, Default)]
    struct Gated {
        open: Arc<AtomicBool>,
        bytes: Arc<Mutex<Vec<u8>>>,
    }

    impl Write for Gated {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            while !self.open.load(Ordering::Acquire) {
                std::thread::park_timeout(Duration::from_millis(1));
            }
            self.bytes.lock().unwrap().extend_from_slice(buf);
            Ok(buf.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn a_full_ring_makes_the_loop_wait_and_loses_nothing() {
        let sink = Gated::default();
        let mut s = Streams::start(
            PathBuf::from("."),
            Some(Box::new(sink.clone())),
            Box::new(std::io::sink()),
            LineWriter::new("vbus0"),
            Vec::new(),
        );
        let shared = Arc::clone(&s.shared);
        // More frames than the ring and the writer's buffer hold while the sink is shut.
        let n = FRAME_RING as u64 + 20_000;
        let producer = std::thread::spawn(move || {
            for k in 0..n {
                let frame = Frame::from_raw(0x80, false, &k.to_le_bytes()).unwrap();
                s.frame(FrameRecord { time_us: k * 1000, frame }).unwrap();
            }
            s.close().unwrap();
            s.waits()
        });
        let deadline = Instant::now() + Duration::from_secs(60);
        while shared.waits.load(Ordering::Relaxed) == 0 {
            assert!(Instant::now() < deadline, "the producer never found the ring full");
            std::thread::yield_now();
        }
        sink.open.store(true, Ordering::Release);
        let waits = producer.join().unwrap();
        assert!(waits >= 1);
        let text = String::from_utf8(sink.bytes.lock().unwrap().clone()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len() as u64, n, "every frame is in the log");
        assert_eq!(lines[0], "(0.000000) vbus0 080#0000000000000000");
        let last = n - 1;
        assert!(lines[lines.len() - 1].starts_with(&format!("({}.{:06}) vbus0 080#", last / 1000, last % 1000 * 1000)));
    }
}
