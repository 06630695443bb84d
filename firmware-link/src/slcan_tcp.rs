//! An slcan adapter reached over TCP: the emulated firmware's UART (QEMU's `-serial tcp:…`), or a
//! serial CAN adapter behind ser2net. The plant talks to it as to any transport; no kernel CAN
//! is needed. On connect it sends what `slcand -s8 -o` sends (close, 1 Mbit/s, open).
//!
//! Receive timestamps are this process's monotonic clock, µs since the connection. A line that is
//! not slcan is counted in [`LinkStats::rx_error_frames`] and dropped; the adapter's own answers
//! (`\r`, BEL, a version) are not frames and are skipped.
//!
//! The socket is a plain non-blocking `std::net::TcpStream`, read with system calls whatever is
//! driving the bench. Why: reading it through tokio's `try_read` outside the runtime (a real-time
//! step polls between two `block_on`s) consulted tokio's cached readiness, which only the runtime's
//! reactor refreshes, so after the first empty read every later one said "would block" and a
//! real-time run read 4–6 of 6,708 frames (issue 30). Waiting is a `poll(2)` on the socket for the
//! synchronous paths and a tokio `AsyncFd` for the asynchronous one; reading is always `read(2)`.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::Instant;

use crate::frame::{Envelope, Frame};
use crate::slcan::{self, Fed, Line, LineBuffer};
use crate::transport::{BusState, CanRx, CanTx, LinkError, LinkStats};

/// Send half.
pub struct SlcanTx {
    w: TcpStream,
    peer: String,
    stats: LinkStats,
}

/// Receive half.
pub struct SlcanRx {
    r: TcpStream,
    /// The same socket (a dup), registered with the runtime, for [`CanRx::recv`]: inside the
    /// runtime tokio's readiness is right, and a `try_read` that finds nothing clears it.
    ready: tokio::net::TcpStream,
    peer: String,
    lines: LineBuffer,
    buf: Box<[u8; 16384]>,
    pos: usize,
    len: usize,
    epoch: Instant,
    stats: LinkStats,
}

fn io(peer: &str, what: &str, e: std::io::Error) -> LinkError {
    LinkError::Io { context: format!("slcan tcp:{peer}: {what}"), source: e }
}

/// Connects to `host:port` and opens the channel at 1 Mbit/s. Must be called within a Tokio
/// runtime (the receive half registers with its reactor for [`CanRx::recv`]).
pub async fn connect(peer: &str) -> Result<(SlcanTx, SlcanRx), LinkError> {
    let stream = tokio::net::TcpStream::connect(peer).await.map_err(|e| io(peer, "connect", e))?;
    let stream = stream.into_std().map_err(|e| io(peer, "connect", e))?;
    stream.set_nodelay(true).map_err(|e| io(peer, "TCP_NODELAY", e))?;
    stream.set_nonblocking(true).map_err(|e| io(peer, "O_NONBLOCK", e))?;
    let mut w = stream.try_clone().map_err(|e| io(peer, "dup", e))?;
    let ready = tokio::net::TcpStream::from_std(stream.try_clone().map_err(|e| io(peer, "dup", e))?)
        .map_err(|e| io(peer, "register", e))?;
    write_all(&mut w, b"C\rS8\rO\r").map_err(|e| io(peer, "open", e))?;
    let peer = peer.to_string();
    let rx = SlcanRx {
        r: stream,
        ready,
        peer: peer.clone(),
        lines: LineBuffer::default(),
        buf: Box::new([0; 16384]),
        pos: 0,
        len: 0,
        epoch: Instant::now(),
        stats: LinkStats::default(),
    };
    Ok((SlcanTx { w, peer, stats: LinkStats::default() }, rx))
}

/// Writes all of `bytes` to a non-blocking socket, waiting (poll) while its buffer is full.
fn write_all(w: &mut TcpStream, mut bytes: &[u8]) -> std::io::Result<()> {
    while !bytes.is_empty() {
        match w.write(bytes) {
            Ok(0) => return Err(std::io::Error::new(std::io::ErrorKind::WriteZero, "connection closed")),
            Ok(n) => bytes = &bytes[n..],
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                wait(w, libc::POLLOUT, 1000)?;
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

/// Waits up to `timeout_ms` (negative: without limit) for `events` on the socket; whether they
/// came (a signal ends the wait early with `false`).
fn wait(s: &TcpStream, events: libc::c_short, timeout_ms: i32) -> std::io::Result<bool> {
    use std::os::fd::AsRawFd;
    let mut p = libc::pollfd { fd: s.as_raw_fd(), events, revents: 0 };
    // SAFETY: one valid pollfd, alive across the call.
    #[allow(unsafe_code)] // poll(2) on our own socket; nothing else is touched
    let r = unsafe { libc::poll(&mut p, 1, timeout_ms) };
    if r < 0 {
        let e = std::io::Error::last_os_error();
        return if e.kind() == std::io::ErrorKind::Interrupted { Ok(false) } else { Err(e) };
    }
    Ok(r > 0)
}

impl CanTx for SlcanTx {
    async fn send(&mut self, frame: &Frame) -> Result<(), LinkError> {
        let (line, n) = slcan::encode(frame);
        write_all(&mut self.w, &line[..n]).map_err(|e| io(&self.peer, "send", e))?;
        self.stats.tx_frames += 1;
        Ok(())
    }

    async fn send_batch(&mut self, frames: &[Frame]) -> Result<(), LinkError> {
        // One write for a step's lines, so the adapter gets them in one segment.
        let mut bytes = Vec::with_capacity(frames.len() * slcan::MAX_LINE);
        for f in frames {
            let (line, n) = slcan::encode(f);
            bytes.extend_from_slice(&line[..n]);
        }
        write_all(&mut self.w, &bytes).map_err(|e| io(&self.peer, "send", e))?;
        self.stats.tx_frames += frames.len() as u64;
        Ok(())
    }

    fn stats(&self) -> LinkStats {
        self.stats
    }
}

impl SlcanRx {
    /// The next frame among the bytes already read.
    fn buffered(&mut self) -> Option<Envelope> {
        while self.pos < self.len {
            let b = self.buf[self.pos];
            self.pos += 1;
            let parsed = match self.lines.feed(b) {
                Fed::More => continue,
                Fed::TooLong => Err(slcan::LineError::Length),
                Fed::Line(l) => slcan::parse(l),
            };
            match parsed {
                Ok(Line::Frame(frame)) => {
                    self.stats.rx_frames += 1;
                    let time_us = self.epoch.elapsed().as_micros() as u64;
                    return Some(Envelope::at(frame, time_us));
                }
                Ok(_) => {}
                Err(_) => self.stats.rx_error_frames += 1,
            }
        }
        None
    }

    fn closed(&self) -> LinkError {
        LinkError::InterfaceDown { iface: format!("slcan tcp:{} (the adapter closed the connection)", self.peer) }
    }
}

impl CanRx for SlcanRx {
    async fn recv(&mut self) -> Result<Envelope, LinkError> {
        loop {
            if let Some(env) = self.buffered() {
                return Ok(env);
            }
            self.ready.readable().await.map_err(|e| io(&self.peer, "receive", e))?;
            // Through tokio here (we are in the runtime), so an empty read clears its readiness
            // and the next wait really waits.
            match self.ready.try_read(&mut self.buf[..]) {
                Ok(0) => return Err(self.closed()),
                Ok(n) => {
                    self.pos = 0;
                    self.len = n;
                }
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {}
                Err(e) => return Err(io(&self.peer, "receive", e)),
            }
        }
    }

    fn wait_batch_sync(
        &mut self,
        timeout_ms: i32,
        stamp: bool,
        out: &mut Vec<Envelope>,
    ) -> Option<Result<usize, LinkError>> {
        let _ = stamp; // the clock is read per line: an slcan frame's time is when its line ended
        let before = out.len();
        let drain = |rx: &mut Self, out: &mut Vec<Envelope>| -> Result<(), LinkError> {
            while let Some(env) = rx.try_recv()? {
                out.push(env);
            }
            Ok(())
        };
        if let Err(e) = drain(self, out) {
            return Some(Err(e));
        }
        if out.len() == before {
            match wait(&self.r, libc::POLLIN, timeout_ms) {
                Ok(true) => {
                    if let Err(e) = drain(self, out) {
                        return Some(Err(e));
                    }
                }
                Ok(false) => {}
                Err(e) => return Some(Err(io(&self.peer, "poll", e))),
            }
        }
        Some(Ok(out.len() - before))
    }

    fn try_recv(&mut self) -> Result<Option<Envelope>, LinkError> {
        loop {
            if let Some(env) = self.buffered() {
                return Ok(Some(env));
            }
            match self.r.read(&mut self.buf[..]) {
                Ok(0) => return Err(self.closed()),
                Ok(n) => {
                    self.pos = 0;
                    self.len = n;
                }
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => return Ok(None),
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(io(&self.peer, "receive", e)),
            }
        }
    }

    fn bus_state(&self) -> BusState {
        BusState::ErrorActive
    }

    fn stats(&self) -> LinkStats {
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression (issue 30): frames an adapter sends while nothing drives the runtime are all
    /// read by `try_recv` called outside it, as a real-time step does between two `block_on`s.
    #[test]
    fn try_recv_outside_the_runtime_reads_every_frame_the_adapter_sent() {
        let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
        let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap().to_string();
        let (_tx, mut rx) = rt.block_on(connect(&addr)).unwrap();
        let (mut adapter, _) = listener.accept().unwrap();
        let mut open = [0u8; 7];
        adapter.read_exact(&mut open).unwrap();
        assert_eq!(&open, b"C\rS8\rO\r");
        let mut got = 0;
        let frames = 2000u32;
        for k in 0..frames {
            let f = Frame::from_raw(0x100 + (k % 3), false, &k.to_le_bytes()).unwrap();
            let (line, n) = slcan::encode(&f);
            adapter.write_all(&line[..n]).unwrap();
            if k % 100 == 99 {
                // A step: the bench takes what has arrived, outside the runtime.
                while rx.try_recv().unwrap().is_some() {
                    got += 1;
                }
            }
        }
        drop(adapter);
        // The rest, waiting in the kernel, until the adapter's close (a bounded number of waits:
        // a transport that stopped reading fails here instead of hanging).
        for _ in 0..200 {
            let mut batch = Vec::new();
            let r = rx.wait_batch_sync(100, true, &mut batch).unwrap();
            got += batch.len();
            match r {
                Ok(_) if got == frames as usize => break,
                Ok(_) => {}
                Err(LinkError::InterfaceDown { .. }) => break,
                Err(e) => panic!("{e}"),
            }
        }
        assert_eq!(got, frames as usize, "every frame the adapter sent was read");
    }
}
