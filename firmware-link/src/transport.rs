//! The transport seam: transmit and receive halves of a CAN interface.
//!
//! Two implementations (the in-process [`crate::vbus`] and [`crate::socketcan`]) and one generic
//! user (the bench, and `regen-ecu`). Sending is fallible and never silent: a full transmit queue
//! is retried and then reported, not dropped quietly.

use core::future::Future;

use crate::frame::{Envelope, Frame};

/// CAN error state of the controller, from the kernel's error frames (or the virtual bus).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum BusState {
    /// Error counters below 96.
    #[default]
    ErrorActive,
    /// Error counters 96..127.
    ErrorWarning,
    /// Error counters 128..255: the node may not send active error flags.
    ErrorPassive,
    /// Error counter above 255: the node has left the bus.
    BusOff,
}

/// What went wrong on a link.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LinkError {
    /// The interface does not exist.
    #[error("{iface}: no such CAN interface")]
    NoSuchInterface {
        /// Interface name.
        iface: String,
    },
    /// The kernel has no SocketCAN at all.
    #[error(
        "{iface}: this kernel has no SocketCAN (address family not supported); run the SocketCAN tests with tests/vcan/run"
    )]
    NoKernelCan {
        /// Interface name.
        iface: String,
    },
    /// The interface went down or away.
    #[error("{iface}: interface is down")]
    InterfaceDown {
        /// Interface name.
        iface: String,
    },
    /// The controller is bus-off.
    #[error("bus-off")]
    BusOff,
    /// The transmit queue stayed full through every retry; the frame was not sent.
    #[error("transmit queue full after {retries} retries: frame {id:#x} not sent")]
    TxQueueFull {
        /// Frame id.
        id: u32,
        /// Retries made.
        retries: u32,
    },
    /// Any other I/O error.
    #[error("{context}: {source}")]
    Io {
        /// What was being done.
        context: String,
        /// The OS error.
        source: std::io::Error,
    },
}

/// Counters every transport keeps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LinkStats {
    /// Frames sent.
    pub tx_frames: u64,
    /// Send attempts that found the queue full and were retried.
    pub tx_retries: u64,
    /// Frames given up on after retries (each also returned as an error).
    pub tx_dropped: u64,
    /// Data frames received.
    pub rx_frames: u64,
    /// Error frames received.
    pub rx_error_frames: u64,
    /// Remote frames received (counted and dropped: no message set here uses them).
    pub rx_remote_frames: u64,
    /// Frames the receiver had no room for (virtual bus queue limit).
    pub rx_overflow: u64,
}

/// Transmit half.
///
/// Not bound to `Send`: the single-threaded [`crate::vbus::LocalBus`] implements it too. The
/// SocketCAN and shared virtual-bus halves are `Send`, and so are their futures.
pub trait CanTx {
    /// Sends one frame.
    fn send(&mut self, frame: &Frame) -> impl Future<Output = Result<(), LinkError>>;
    /// Sends `frames` in order, as one batch where the transport can (SocketCAN: one `sendmmsg`,
    /// so the receiver wakes once for all of them). Stops at the first error.
    fn send_batch(&mut self, frames: &[Frame]) -> impl Future<Output = Result<(), LinkError>> {
        async move {
            for f in frames {
                self.send(f).await?;
            }
            Ok(())
        }
    }
    /// Counters.
    fn stats(&self) -> LinkStats;
}

/// Receive half (not bound to `Send`, as [`CanTx`]).
pub trait CanRx {
    /// Waits for the next data frame.
    fn recv(&mut self) -> impl Future<Output = Result<Envelope, LinkError>>;
    /// Waits for the next data frame and appends it to `out`, with, where the transport can take
    /// them in one call (SocketCAN: one `recvmmsg`), the frames already queued behind it.
    fn recv_batch(&mut self, out: &mut Vec<Envelope>) -> impl Future<Output = Result<(), LinkError>> {
        async move {
            out.push(self.recv().await?);
            Ok(())
        }
    }
    /// Without a runtime: waits up to `timeout_ms` for frames and appends every queued one to
    /// `out`, stamped with the clock if `stamp` (0 otherwise: lockstep frames carry simulated
    /// time). `Some(Ok(0))` after the timeout or a signal; `None` if this transport can only wait
    /// in its runtime (then use [`CanRx::recv_batch`]). SocketCAN: one `poll`, one `recvmmsg`.
    fn wait_batch_sync(
        &mut self,
        timeout_ms: i32,
        stamp: bool,
        out: &mut Vec<Envelope>,
    ) -> Option<Result<usize, LinkError>> {
        let _ = (timeout_ms, stamp, out);
        None
    }
    /// The next data frame if one is waiting.
    fn try_recv(&mut self) -> Result<Option<Envelope>, LinkError>;
    /// Bus state as last reported.
    fn bus_state(&self) -> BusState;
    /// Counters.
    fn stats(&self) -> LinkStats;
}
