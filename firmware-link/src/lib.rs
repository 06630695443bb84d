//! What connects the bench to a controller: a real board on can0, the host-built controller on
//! vcan0, or, where the kernel has no CAN, an in-process bus. The same code runs over all three.
//!
//! - [`transport`]: Tx/Rx halves with receive timestamps, bus state and counters;
//!   [`vbus`] (in-process, vcan semantics, optional bitrate model) and [`socketcan`] (Linux) implement
//!   them, and [`conformance`] is the one test body both pass.
//! - [`supervision`]: sans-IO receive supervision from the DBC: timeouts, E2E counter and CRC
//!   checks with debounce, Profile 1 classification, a counter per error class.
//! - the `ecu` crate: the controller as a CAN node (free-running or lockstep) on this crate's
//!   no_std part; `regen-ecu` wraps it for SocketCAN.
//! - [`lockstep`]: the lockstep protocol's frames and its plant-side wait.
//! - [`publish`]: a message's sending side (alive counter, schedule on its cycle's grid), for
//!   the plant's adapter and the controller node alike.
//!
//! Lockstep protocol: the plant publishes step k's frames, then `PlantStep(k)`; the ECU runs once
//! and answers with its frames of step k, `EcuFast` last with `StepEcho = k mod 256`; the plant
//! advances only then, and fails the run if no answer comes within its timeout. One extra frame
//! per step (`PlantStep`), all timestamps in simulated time, so two runs write identical logs.
//!
//! Without its default `std` feature the crate is `no_std` with no allocation — [`frame`],
//! [`supervision`] and the lockstep frames of [`lockstep`] — which is what a controller board
//! links (through the `ecu` crate); the transports and the plant side's async wait need `std`.
#![cfg_attr(not(feature = "std"), no_std)]
#![deny(missing_docs)]

#[cfg(feature = "std")]
pub mod conformance;
pub mod frame;
pub mod lockstep;
pub mod publish;
pub mod slcan;
#[cfg(all(feature = "std", unix))]
pub mod slcan_tcp;
#[cfg(all(feature = "std", target_os = "linux"))]
pub mod socketcan;
pub mod supervision;
#[cfg(feature = "std")]
pub mod transport;
#[cfg(feature = "std")]
pub mod vbus;

pub use frame::{Envelope, Frame};
#[cfg(feature = "std")]
pub use transport::{BusHealthStats, BusState, CanRx, CanTx, ErrorClasses, LinkError, LinkStats};
