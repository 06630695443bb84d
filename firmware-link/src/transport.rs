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

/// What the bus did, as a receiver's error frames tell it (SocketCAN's `CAN_ERR_*` classes): for
/// the evidence of a run, so a run with bit errors or a bus-off does not look clean.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct BusHealthStats {
    /// Whether the transport sees error frames at all (SocketCAN does; the virtual bus and slcan
    /// do not): without it the rest is empty because nothing was watched, not because the bus
    /// was clean.
    pub observed: bool,
    /// Error frames by class (a frame may carry several classes).
    pub classes: ErrorClasses,
    /// Error-state changes, in order, with the receiver's time (µs); at most
    /// [`BusHealthStats::MAX_TRANSITIONS`] kept, the rest counted in `transitions_dropped`.
    pub transitions: Vec<(u64, BusState)>,
    /// State changes beyond the kept ones.
    pub transitions_dropped: u64,
    /// The controller's last transmit and receive error counters, where its error frames carry
    /// them (`CAN_ERR_CNT`).
    pub counters: Option<(u8, u8)>,
    /// Worst state seen.
    pub worst: BusState,
}

impl BusHealthStats {
    /// State changes kept.
    pub const MAX_TRANSITIONS: usize = 256;

    /// Records a state at `time_us` if it differs from the last one.
    pub fn record(&mut self, time_us: u64, state: BusState) {
        let last = self.transitions.last().map_or(BusState::ErrorActive, |(_, s)| *s);
        if state == last {
            return;
        }
        if self.transitions.len() < Self::MAX_TRANSITIONS {
            self.transitions.push((time_us, state));
        } else {
            self.transitions_dropped += 1;
        }
        if state.severity() > self.worst.severity() {
            self.worst = state;
        }
    }
}

/// Error frames by class.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ErrorClasses {
    /// TX timeout (`CAN_ERR_TX_TIMEOUT`).
    pub tx_timeout: u64,
    /// Lost arbitration (`CAN_ERR_LOSTARB`).
    pub lost_arbitration: u64,
    /// Controller problems: warning and passive levels, overflows (`CAN_ERR_CRTL`).
    pub controller: u64,
    /// Protocol violations: bit, form, stuff errors (`CAN_ERR_PROT`).
    pub protocol: u64,
    /// Transceiver status (`CAN_ERR_TRX`).
    pub transceiver: u64,
    /// No acknowledgement on transmission (`CAN_ERR_ACK`).
    pub no_ack: u64,
    /// Bus-off (`CAN_ERR_BUSOFF`).
    pub bus_off: u64,
    /// Bus errors (`CAN_ERR_BUSERROR`).
    pub bus_error: u64,
    /// The controller restarted after bus-off (`CAN_ERR_RESTARTED`).
    pub restarted: u64,
}

impl ErrorClasses {
    /// Every error frame class counted, summed.
    pub fn total(&self) -> u64 {
        self.tx_timeout
            + self.lost_arbitration
            + self.controller
            + self.protocol
            + self.transceiver
            + self.no_ack
            + self.bus_off
            + self.bus_error
            + self.restarted
    }
}

impl BusState {
    /// 0 error-active … 3 bus-off.
    pub fn severity(self) -> u8 {
        match self {
            BusState::ErrorActive => 0,
            BusState::ErrorWarning => 1,
            BusState::ErrorPassive => 2,
            BusState::BusOff => 3,
        }
    }

    /// The name in summaries.
    pub fn name(self) -> &'static str {
        match self {
            BusState::ErrorActive => "error_active",
            BusState::ErrorWarning => "error_warning",
            BusState::ErrorPassive => "error_passive",
            BusState::BusOff => "bus_off",
        }
    }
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
    /// What the bus did so far (error frames by class, state changes, error counters); empty
    /// where the transport sees no error frames (the virtual bus, slcan).
    fn bus_health(&self) -> BusHealthStats {
        BusHealthStats::default()
    }
    /// Counters.
    fn stats(&self) -> LinkStats;
}
