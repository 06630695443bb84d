//! SocketCAN transport (real interfaces and vcan) over the `socketcan` crate with tokio.
//!
//! - Opening names the failure a user can act on: no such interface, no SocketCAN in this kernel
//!   (the case on these machines and many CI runners: use `tests/vcan/run`), or another OS error.
//! - Error frames are received (error filter: all), counted, and turned into a bus state:
//!   error-active / warning / passive from the controller-problem flags, bus-off from its cause.
//! - A full transmit queue (`ENOBUFS`, or `EAGAIN` on the non-blocking socket) is retried with a
//!   short back-off; after `TX_RETRIES` the frame is counted as dropped and the send returns
//!   [`LinkError::TxQueueFull`]. Nothing is dropped silently.
//! - Receive timestamps are µs on a monotonic clock started when the interface was opened, one
//!   clock read per batch of frames taken together.
//! - Batches: [`CanTx::send_batch`] puts a step's frames on the bus with one `sendmmsg`, and
//!   [`CanRx::recv_batch`] takes every queued frame with one `recvmmsg`; [`SocketCanRx::wait_batch`]
//!   and [`SocketCanTx::send_batch_blocking`] do the same without a runtime, for a node that waits
//!   in `poll` (regen-ecu in lockstep: one wake-up per step, no clock read).
//!
//! One socket serves both halves (its calls take `&self`), so a node does not receive its own
//! frames (`CAN_RAW_RECV_OWN_MSGS` off) while other sockets on the host do (loopback on).

mod mmsg;

use std::os::fd::{AsRawFd, RawFd};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use socketcan::tokio::CanSocket;
use socketcan::{CanFilter, CanFrame, EmbeddedFrame, Id, SocketOptions};

use crate::frame::{Envelope, Frame};
use crate::transport::{BusHealthStats, BusState, CanRx, CanTx, LinkError, LinkStats};

/// Retries of a send that finds the transmit queue full.
pub const TX_RETRIES: u32 = 50;
/// Back-off between retries.
pub const TX_BACKOFF: Duration = Duration::from_micros(200);

#[derive(Debug)]
struct Shared {
    sock: CanSocket,
    iface: String,
    start: Instant,
    stats: Mutex<LinkStats>,
    state: Mutex<BusState>,
    health: Mutex<BusHealthStats>,
}

impl Shared {
    fn stats(&self) -> std::sync::MutexGuard<'_, LinkStats> {
        self.stats.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    fn state(&self) -> std::sync::MutexGuard<'_, BusState> {
        self.state.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    fn health(&self) -> std::sync::MutexGuard<'_, BusHealthStats> {
        self.health.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    fn fd(&self) -> RawFd {
        self.sock.as_raw_fd()
    }

    fn io_error(&self, context: &str, e: std::io::Error) -> LinkError {
        match e.raw_os_error() {
            Some(libc::ENETDOWN) | Some(libc::ENXIO) | Some(libc::ENODEV) => {
                LinkError::InterfaceDown { iface: self.iface.clone() }
            }
            _ => LinkError::Io { context: format!("{}: {context}", self.iface), source: e },
        }
    }
}

/// Opens `iface` and returns its two halves. `ids`, if not empty, installs exact-match receive
/// filters (error frames are always received). Must be called within a Tokio runtime (the socket
/// registers with its reactor); outside one it is an error, not a panic.
pub fn open(iface: &str, ids: &[Id]) -> Result<(SocketCanTx, SocketCanRx), LinkError> {
    if tokio::runtime::Handle::try_current().is_err() {
        return Err(LinkError::Io {
            context: format!("{iface}: open"),
            source: std::io::Error::other("socketcan::open must be called within a Tokio runtime"),
        });
    }
    let sock = CanSocket::open(iface).map_err(|e| match e.raw_os_error() {
        Some(libc::ENODEV) => LinkError::NoSuchInterface { iface: iface.to_string() },
        Some(libc::EAFNOSUPPORT) | Some(libc::EPROTONOSUPPORT) => LinkError::NoKernelCan { iface: iface.to_string() },
        _ => LinkError::Io { context: format!("{iface}: open"), source: e },
    })?;
    let setup = |r: std::io::Result<()>, what: &str| {
        r.map_err(|e| LinkError::Io { context: format!("{iface}: {what}"), source: e })
    };
    setup(sock.set_error_filter_accept_all(), "error filter")?;
    setup(sock.set_recv_own_msgs(false), "recv_own_msgs")?;
    setup(sock.set_loopback(true), "loopback")?;
    if !ids.is_empty() {
        // Match the format too (EFF flag in the mask), so a standard filter never passes an
        // extended frame with the same low bits, and drop remote frames (RTR in the mask).
        let filters: Vec<CanFilter> = ids
            .iter()
            .map(|&id| match id {
                Id::Standard(s) => {
                    CanFilter::new(u32::from(s.as_raw()), libc::CAN_SFF_MASK | libc::CAN_EFF_FLAG | libc::CAN_RTR_FLAG)
                }
                Id::Extended(e) => CanFilter::new(
                    e.as_raw() | libc::CAN_EFF_FLAG,
                    libc::CAN_EFF_MASK | libc::CAN_EFF_FLAG | libc::CAN_RTR_FLAG,
                ),
            })
            .collect();
        setup(sock.set_filters(&filters), "filters")?;
    }
    let shared = Arc::new(Shared {
        sock,
        iface: iface.to_string(),
        start: Instant::now(),
        stats: Mutex::new(LinkStats::default()),
        state: Mutex::new(BusState::ErrorActive),
        health: Mutex::new(BusHealthStats { observed: true, ..BusHealthStats::default() }),
    });
    Ok((SocketCanTx { shared: Arc::clone(&shared) }, SocketCanRx { shared }))
}

fn to_socketcan(frame: &Frame) -> Option<CanFrame> {
    CanFrame::new(frame.id(), frame.data())
}

/// Transmit half.
#[derive(Debug, Clone)]
pub struct SocketCanTx {
    shared: Arc<Shared>,
}

/// Where a batched send stands: frames taken so far, retries made.
#[derive(Default)]
struct BatchSend {
    sent: usize,
    retries: u32,
}

impl SocketCanTx {
    /// One `sendmmsg` of what is left of `frames`: `Ok(true)` when all are sent, `Ok(false)` when
    /// the queue was full and a back-off is due (counted), an error when retries ran out.
    fn send_some(&self, raw: &[libc::can_frame], ids: &[Frame], st: &mut BatchSend) -> Result<bool, LinkError> {
        let sent = loop {
            match mmsg::send(self.shared.fd(), &raw[st.sent..]) {
                // Progress: go on at once with the rest (more than one call's batch, or a
                // queue that took part of it).
                Ok(n) if n > 0 => {
                    st.sent += n;
                    self.shared.stats().tx_frames += n as u64;
                    if st.sent == raw.len() {
                        return Ok(true);
                    }
                }
                other => break other,
            }
        };
        match sent {
            Ok(_) => Ok(false),
            Err(e) if e.raw_os_error() == Some(libc::ENOBUFS) || e.kind() == std::io::ErrorKind::WouldBlock => {
                if st.retries >= TX_RETRIES {
                    let dropped = (raw.len() - st.sent) as u64;
                    self.shared.stats().tx_dropped += dropped;
                    return Err(LinkError::TxQueueFull { id: ids[st.sent].raw_id(), retries: st.retries });
                }
                st.retries += 1;
                self.shared.stats().tx_retries += 1;
                Ok(false)
            }
            Err(e) => Err(self.shared.io_error("send", e)),
        }
    }

    fn to_raw(&self, frames: &[Frame]) -> Result<Vec<libc::can_frame>, LinkError> {
        frames
            .iter()
            .map(|f| {
                to_socketcan(f).map(|_| mmsg::to_raw(f)).ok_or_else(|| LinkError::Io {
                    context: format!("{}: frame {f:?}", self.shared.iface),
                    source: std::io::Error::from(std::io::ErrorKind::InvalidInput),
                })
            })
            .collect()
    }

    /// [`CanTx::send_batch`] without a runtime: the back-off sleeps the thread.
    pub fn send_batch_blocking(&mut self, frames: &[Frame]) -> Result<(), LinkError> {
        let raw = self.to_raw(frames)?;
        let mut st = BatchSend::default();
        while !raw.is_empty() && !self.send_some(&raw, frames, &mut st)? {
            std::thread::sleep(TX_BACKOFF);
        }
        Ok(())
    }
}

impl CanTx for SocketCanTx {
    async fn send(&mut self, frame: &Frame) -> Result<(), LinkError> {
        let Some(f) = to_socketcan(frame) else {
            return Err(LinkError::Io {
                context: format!("{}: frame {frame:?}", self.shared.iface),
                source: std::io::Error::from(std::io::ErrorKind::InvalidInput),
            });
        };
        let mut retries = 0;
        loop {
            match self.shared.sock.try_write_frame(f) {
                Ok(()) => {
                    self.shared.stats().tx_frames += 1;
                    return Ok(());
                }
                Err(e) if e.raw_os_error() == Some(libc::ENOBUFS) || e.kind() == std::io::ErrorKind::WouldBlock => {
                    if retries >= TX_RETRIES {
                        self.shared.stats().tx_dropped += 1;
                        return Err(LinkError::TxQueueFull { id: frame.raw_id(), retries });
                    }
                    retries += 1;
                    self.shared.stats().tx_retries += 1;
                    tokio::time::sleep(TX_BACKOFF).await;
                }
                Err(e) => return Err(self.shared.io_error("send", e)),
            }
        }
    }

    async fn send_batch(&mut self, frames: &[Frame]) -> Result<(), LinkError> {
        let raw = self.to_raw(frames)?;
        let mut st = BatchSend::default();
        while !raw.is_empty() && !self.send_some(&raw, frames, &mut st)? {
            tokio::time::sleep(TX_BACKOFF).await;
        }
        Ok(())
    }

    fn stats(&self) -> LinkStats {
        *self.shared.stats()
    }
}

/// Receive half.
#[derive(Debug)]
pub struct SocketCanRx {
    shared: Arc<Shared>,
}

impl SocketCanRx {
    /// Handles one frame from the socket: data frames become envelopes, error frames update the
    /// bus state (bus-off is returned as an error), remote frames are skipped.
    fn accept(&self, f: CanFrame, time_us: u64) -> Result<Option<Envelope>, LinkError> {
        match f {
            CanFrame::Data(d) => {
                let Some(frame) = Frame::new(d.id(), d.data()) else { return Ok(None) };
                self.shared.stats().rx_frames += 1;
                Ok(Some(Envelope::at(frame, time_us)))
            }
            CanFrame::Remote(_) => {
                // Nothing in a message set asks for a remote frame; it is counted, never carried.
                self.shared.stats().rx_remote_frames += 1;
                Ok(None)
            }
            CanFrame::Error(e) => {
                self.shared.stats().rx_error_frames += 1;
                let bits = e.error_bits();
                let data = embedded_can::Frame::data(&e);
                let mut h = self.shared.health();
                let c = &mut h.classes;
                for (flag, n) in [
                    (0x001, &mut c.tx_timeout),
                    (0x002, &mut c.lost_arbitration),
                    (0x004, &mut c.controller),
                    (0x008, &mut c.protocol),
                    (0x010, &mut c.transceiver),
                    (0x020, &mut c.no_ack),
                    (0x040, &mut c.bus_off),
                    (0x080, &mut c.bus_error),
                    (0x100, &mut c.restarted),
                ] {
                    if bits & flag != 0 {
                        *n += 1;
                    }
                }
                // CAN_ERR_CNT: data[6] and data[7] carry TEC and REC.
                if bits & 0x200 != 0 && data.len() >= 8 {
                    h.counters = Some((data[6], data[7]));
                }
                let err = e.into_error();
                let mut state = self.shared.state();
                if err.is_bus_off() {
                    tracing::error!(iface = %self.shared.iface, "bus-off");
                    *state = BusState::BusOff;
                    h.record(time_us, BusState::BusOff);
                    // Not an error of the link: the interface may restart (restart-ms), and the run
                    // records the bus-off in its evidence (a run with a bus-off fails unless its
                    // scenario injected one).
                    return Ok(None);
                }
                tracing::warn!(iface = %self.shared.iface, state = ?*state, error = ?err, "CAN error frame");
                Ok(None)
            }
        }
    }
}

impl SocketCanRx {
    /// The controller's transmit and receive error counters from its last error frame that
    /// carried them, if any did.
    pub fn error_counters(&self) -> Option<(u8, u8)> {
        self.shared.health().counters
    }

    /// Microseconds on the clock of this socket's receive stamps (since it was opened).
    pub fn now_us(&self) -> u64 {
        self.shared.start.elapsed().as_micros() as u64
    }

    /// Appends every frame queued now (one `recvmmsg` per [`mmsg::BATCH`]), stamped `time_us`;
    /// returns how many data frames it appended.
    fn drain(&self, time_us: u64, out: &mut Vec<Envelope>) -> Result<usize, LinkError> {
        let mut buf = [mmsg::empty(); mmsg::BATCH];
        let mut taken = 0;
        loop {
            let n = mmsg::recv(self.shared.fd(), &mut buf).map_err(|e| self.shared.io_error("receive", e))?;
            for raw in &buf[..n] {
                if let Some(env) = self.accept(CanFrame::from(*raw), time_us)? {
                    out.push(env);
                    taken += 1;
                }
            }
            if n < mmsg::BATCH {
                return Ok(taken);
            }
        }
    }

    /// Without a runtime: waits up to `timeout_us` (negative: without limit) for frames, then
    /// appends every queued one. Returns how many it appended: 0 after the timeout, or when a
    /// signal interrupted the wait (the caller checks its stop flag). `stamp` says whether to read
    /// the clock for their timestamps (a lockstep plant does not: its frames carry simulated time).
    pub fn wait_batch(&mut self, timeout_us: i64, stamp: bool, out: &mut Vec<Envelope>) -> Result<usize, LinkError> {
        if !mmsg::wait_readable(self.shared.fd(), timeout_us).map_err(|e| self.shared.io_error("poll", e))? {
            return Ok(0);
        }
        let time_us = if stamp { self.now_us() } else { 0 };
        self.drain(time_us, out)
    }
}

impl CanRx for SocketCanRx {
    async fn recv(&mut self) -> Result<Envelope, LinkError> {
        loop {
            let f = self.shared.sock.read_frame().await.map_err(|e| self.shared.io_error("receive", e))?;
            if let Some(env) = self.accept(f, self.now_us())? {
                return Ok(env);
            }
        }
    }

    async fn recv_batch(&mut self, out: &mut Vec<Envelope>) -> Result<(), LinkError> {
        let first = self.recv().await?;
        out.push(first);
        self.drain(first.time.as_micros(), out)?;
        Ok(())
    }

    fn wait_batch_sync(
        &mut self,
        timeout_ms: i32,
        stamp: bool,
        out: &mut Vec<Envelope>,
    ) -> Option<Result<usize, LinkError>> {
        Some(self.wait_batch(i64::from(timeout_ms).saturating_mul(1000), stamp, out))
    }

    fn try_recv(&mut self) -> Result<Option<Envelope>, LinkError> {
        loop {
            match self.shared.sock.try_read_frame() {
                Ok(f) => {
                    if let Some(env) = self.accept(f, self.now_us())? {
                        return Ok(Some(env));
                    }
                }
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => return Ok(None),
                Err(e) => return Err(self.shared.io_error("receive", e)),
            }
        }
    }

    fn bus_state(&self) -> BusState {
        *self.shared.state()
    }

    fn bus_health(&self) -> BusHealthStats {
        self.shared.health().clone()
    }

    fn stats(&self) -> LinkStats {
        *self.shared.stats()
    }
}
