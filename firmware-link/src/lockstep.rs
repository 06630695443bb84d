//! The lockstep protocol's frames (no_std), and its plant side's wait for the ECU's answer (std).

#[cfg(feature = "std")]
use std::time::Duration;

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
    env.frame.id == EcuFast::ID
        && !env.frame.extended
        && EcuFast::from_bytes(env.frame.data()).is_ok_and(|m| u32::from(m.step_echo_raw()) == (k & 0xFF))
}

/// Receives frames until the answer to step `k`, handing every frame (the answer included) to
/// `on_frame`; fails after `timeout` of wall-clock time without it.
#[cfg(feature = "std")]
pub async fn wait_answer<R: CanRx>(
    rx: &mut R,
    k: u32,
    timeout: Duration,
    mut on_frame: impl FnMut(&Envelope),
) -> Result<(), LockstepError> {
    let deadline = tokio::time::Instant::now() + timeout;
    loop {
        let env = match tokio::time::timeout_at(deadline, rx.recv()).await {
            Ok(r) => r?,
            Err(_) => return Err(LockstepError::Timeout { step: k, timeout_ms: timeout.as_millis() as u64 }),
        };
        on_frame(&env);
        if is_answer(&env, k) {
            return Ok(());
        }
    }
}
