//! The lockstep protocol's frames (no_std), and its plant side's wait for the ECU's answer (std).

#[cfg(feature = "std")]
use std::time::{Duration, Instant};

use dbc::messages::{EcuFast, PlantStep};

use crate::frame::{Envelope, Frame};
#[cfg(feature = "std")]
use crate::transport::{CanRx, LinkError};

/// The `PlantStep` frame for step `k`.
pub fn tick_frame(k: u32, last: bool, counter: u8) -> Frame {
    let mut m = PlantStep::new();
    let _ = m.set_step_raw(k);
    m.set_last_step(last);
    m.protect(counter);
    Frame::from_message(&m)
}

/// Why a lockstep wait ended without an answer.
#[cfg(feature = "std")]
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LockstepError {
    /// No EcuFast answering step `step` within the timeout.
    #[error(
        "lockstep: no EcuFast answering step {step} within {timeout_ms} ms (is the controller running, on this bus, in --lockstep mode?)"
    )]
    Timeout {
        /// The step waited for.
        step: u32,
        /// The timeout.
        timeout_ms: u64,
    },
    /// The link failed.
    #[error(transparent)]
    Link(#[from] LinkError),
}

/// Whether `env` is the ECU's answer to step `k`.
pub fn is_answer(env: &Envelope, k: u32) -> bool {
    env.frame.id() == EcuFast::ID
        && EcuFast::from_bytes(env.frame.data()).is_ok_and(|m| u32::from(m.step_echo_raw()) == (k & 0xFF))
}

/// Hands every frame of `batch` to `on_frame`, in order; says whether the answer to `k` was among
/// them (the frames after it are handed over too: they were already taken from the socket).
#[cfg(feature = "std")]
fn deliver(batch: &[Envelope], k: u32, on_frame: &mut impl FnMut(&Envelope)) -> bool {
    let mut answered = false;
    for env in batch {
        on_frame(env);
        answered |= is_answer(env, k);
    }
    answered
}

/// Receives frames until the answer to step `k`, handing every frame (the answer included) to
/// `on_frame`; fails after `timeout` of wall-clock time without it. One deadline per step; frames
/// are taken in batches where the transport can ([`CanRx::recv_batch`]).
#[cfg(feature = "std")]
pub async fn wait_answer<R: CanRx>(
    rx: &mut R,
    k: u32,
    timeout: Duration,
    mut on_frame: impl FnMut(&Envelope),
) -> Result<(), LockstepError> {
    let deadline = tokio::time::Instant::now() + timeout;
    let mut batch = Vec::with_capacity(8);
    loop {
        batch.clear();
        match tokio::time::timeout_at(deadline, rx.recv_batch(&mut batch)).await {
            Ok(r) => r?,
            Err(_) => return Err(LockstepError::Timeout { step: k, timeout_ms: timeout.as_millis() as u64 }),
        }
        if deliver(&batch, k, &mut on_frame) {
            return Ok(());
        }
    }
}

/// [`wait_answer`] without a runtime, where the transport can wait in the kernel
/// ([`CanRx::wait_batch_sync`]; `None` where it cannot). Per step: one clock read for the
/// deadline (another only if a wait ends without the answer), one `poll` and one `recvmmsg` on
/// SocketCAN; the frames are stamped 0, since lockstep frames carry simulated time.
#[cfg(feature = "std")]
pub fn wait_answer_sync<R: CanRx>(
    rx: &mut R,
    k: u32,
    timeout: Duration,
    mut on_frame: impl FnMut(&Envelope),
) -> Option<Result<(), LockstepError>> {
    let start = Instant::now();
    let mut left = timeout;
    let mut batch = Vec::with_capacity(8);
    loop {
        batch.clear();
        // Rounded up, so that a wait never ends just before its deadline.
        let ms = left.as_micros().div_ceil(1000).min(i32::MAX as u128) as i32;
        if let Err(e) = rx.wait_batch_sync(ms, false, &mut batch)? {
            return Some(Err(e.into()));
        }
        if deliver(&batch, k, &mut on_frame) {
            return Some(Ok(()));
        }
        left = timeout.saturating_sub(start.elapsed());
        if left.is_zero() {
            return Some(Err(LockstepError::Timeout { step: k, timeout_ms: timeout.as_millis() as u64 }));
        }
    }
}
