//! An slcan adapter reached over TCP: the emulated firmware's UART (QEMU's `-serial tcp:…`), or a
//! serial CAN adapter behind ser2net. The plant talks to it as to any transport; no kernel CAN
//! is needed. On connect it sends what `slcand -s8 -o` sends (close, 1 Mbit/s, open).
//!
//! Receive timestamps are this process's monotonic clock, µs since the connection. A line that is
//! not slcan is counted in [`LinkStats::rx_error_frames`] and dropped; the adapter's own answers
//! (`\r`, BEL, a version) are not frames and are skipped.

use std::time::Instant;

use tokio::io::AsyncWriteExt;
use tokio::net::TcpStream;
use tokio::net::tcp::{OwnedReadHalf, OwnedWriteHalf};

use crate::frame::{Envelope, Frame};
use crate::slcan::{self, Fed, Line, LineBuffer};
use crate::transport::{BusState, CanRx, CanTx, LinkError, LinkStats};

/// Send half.
pub struct SlcanTx {
    w: OwnedWriteHalf,
    peer: String,
    stats: LinkStats,
}

/// Receive half.
pub struct SlcanRx {
    r: OwnedReadHalf,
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

/// Connects to `host:port` and opens the channel at 1 Mbit/s.
pub async fn connect(peer: &str) -> Result<(SlcanTx, SlcanRx), LinkError> {
    let stream = TcpStream::connect(peer).await.map_err(|e| io(peer, "connect", e))?;
    stream.set_nodelay(true).map_err(|e| io(peer, "TCP_NODELAY", e))?;
    let (r, mut w) = stream.into_split();
    w.write_all(b"C\rS8\rO\r").await.map_err(|e| io(peer, "open", e))?;
    let peer = peer.to_string();
    let rx = SlcanRx {
        r,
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

impl CanTx for SlcanTx {
    async fn send(&mut self, frame: &Frame) -> Result<(), LinkError> {
        let (line, n) = slcan::encode(frame);
        self.w.write_all(&line[..n]).await.map_err(|e| io(&self.peer, "send", e))?;
        self.stats.tx_frames += 1;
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
            self.r.readable().await.map_err(|e| io(&self.peer, "receive", e))?;
            if let Some(env) = self.try_recv()? {
                return Ok(env);
            }
        }
    }

    fn try_recv(&mut self) -> Result<Option<Envelope>, LinkError> {
        loop {
            if let Some(env) = self.buffered() {
                return Ok(Some(env));
            }
            match self.r.try_read(&mut self.buf[..]) {
                Ok(0) => return Err(self.closed()),
                Ok(n) => {
                    self.pos = 0;
                    self.len = n;
                }
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => return Ok(None),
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
