//! What connects the bench to a controller: a real board on can0, the host-built controller on
//! vcan0, or, where the kernel has no CAN, an in-process bus. The same code runs over all three.
//!
//! - [`transport`]: Tx/Rx halves with receive timestamps, bus state and counters;
//!   [`vbus`] (in-process, vcan semantics, optional bitrate model) and [`socketcan`] (Linux) implement
//!   them, and [`conformance`] is the one test body both pass.
//! - [`supervision`]: sans-IO receive supervision from the DBC: timeouts, E2E counter and CRC
//!   checks with debounce, Profile 1 classification, a counter per error class.
//! - [`ecu`]: the controller as a CAN node (free-running or lockstep); `regen-ecu` wraps it.
//! - [`lockstep`]: the lockstep protocol's frames and its plant-side wait.
//!
//! Lockstep protocol: the plant publishes step k's frames, then `PlantStep(k)`; the ECU runs once
//! and answers with its frames of step k, `EcuFast` last with `StepEcho = k mod 256`; the plant
//! advances only then, and fails the run if no answer comes within its timeout. One extra frame
//! per step (`PlantStep`), all timestamps in simulated time, so two runs write identical logs.
#![deny(missing_docs)]

pub mod conformance;
pub mod ecu;
pub mod frame;
pub mod lockstep;
#[cfg(target_os = "linux")]
pub mod socketcan;
pub mod supervision;
pub mod transport;
pub mod vbus;

pub use frame::{Envelope, Frame};
pub use transport::{BusState, CanRx, CanTx, LinkError, LinkStats};
