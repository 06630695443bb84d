//! What the STM32 board layer decides, separated from the registers it reads and writes, so that
//! the host can test it (the firmware crate itself only builds for a Cortex-M4F).
//!
//! - [`bit_timing`]: a bxCAN bit timing, its sample point and the oscillator tolerance it gives
//!   (ISO 11898-1's two conditions), checked at compile time by the firmware.
//! - [`tx`]: non-blocking transmission through three hardware mailboxes, newest-wins per
//!   identifier (an older frame of the same id still queued or pending in a mailbox is replaced,
//!   in a mailbox by an abort request), with counters.
//! - [`ring`]: the single-producer, single-consumer ring the receive interrupts fill.
//! - [`bus`]: the error status register (TEC, REC, LEC, BOFF) as bus health and error counts.
//! - [`wait`]: polling a hardware flag with a deadline and a poll cap, never forever.
#![no_std]

pub mod bit_timing;
pub mod bus;
pub mod ring;
pub mod tx;
pub mod wait;
