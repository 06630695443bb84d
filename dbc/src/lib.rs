//! The regen HIL message set: `regen.dbc` as a typed `no_std` codec, and tools for any DBC.
//!
//! `dbc/regen.dbc` is the one contract between the bench (node PLANT) and the controller (node ECU);
//! nothing else in the project writes an id, a bit position or a scale. The build script parses it
//! with `can-dbc`, rejects it if `model::Database::problems` finds anything, and generates
//! [`messages`]: one struct per message with range-checked physical setters (and explicit
//! saturating ones), raw accessors, enums for value tables, E2E `protect`/`check_e2e`, and
//! `embedded_can::Frame`.
//!
//! Layout:
//! - [`spec`]: static layout types shared by generated code, run-time decoder and build script.
//! - [`bits`], [`codec`]: bit packing and physical ↔ raw conversion.
//! - [`e2e`]: the contract's protection (AUTOSAR E2E Profile 1, variant 1A: CRC-8 0x1D and a 4-bit
//!   alive counter) and the profiles a foreign bus uses (P1 in every data id mode, P2, P5).
//! - [`messages`]: the generated codec.
//! - `runtime`, `model`, `candump` (feature `std`, default): decode any frame of any DBC, validate
//!   a DBC, compute bus load, read and write candump `-L` logs.
//!
//! Firmware uses it with `default-features = false`: no `std`, no `alloc`.
//!
//! ```
//! use dbc::messages::{EcuFast, EcuFastMode};
//! let mut cmd = EcuFast::new();
//! cmd.set_mode(EcuFastMode::Regen).set_boost_duty(0.42)?.set_regen_current_cmd_a(120.0)?;
//! cmd.protect(3);
//! let back = EcuFast::from_bytes(cmd.bytes())?;
//! assert_eq!(back.boost_duty_raw(), 4200); // 0.01 % steps
//! assert!((back.boost_duty() - 0.42).abs() < 1e-12);
//! assert!(cmd.set_boost_duty(1.5).is_err()); // outside the DBC range [0, 1]
//! # Ok::<(), dbc::codec::CodecError>(())
//! ```
#![cfg_attr(not(feature = "std"), no_std)]
#![deny(missing_docs)]

pub mod bits;
pub mod codec;
pub mod e2e;
pub mod message;
pub mod spec;

/// The codec generated from `regen.dbc`.
#[allow(
    clippy::too_many_lines,
    clippy::cast_possible_truncation,
    clippy::unreadable_literal,
    // Generated accessors write every shift, scale and range test out, even the trivial ones
    // (`>> 0`, `* 1.0`): one template for every signal.
    clippy::identity_op,
    clippy::manual_range_contains
)]
pub mod messages {
    include!(concat!(env!("OUT_DIR"), "/messages.rs"));

    #[cfg(all(test, feature = "std"))]
    mod generated_tests {
        use super::*;
        use std::sync::OnceLock;

        fn runtime_db() -> &'static crate::runtime::Decoder {
            static DB: OnceLock<crate::runtime::Decoder> = OnceLock::new();
            DB.get_or_init(crate::runtime::Decoder::regen)
        }

        include!(concat!(env!("OUT_DIR"), "/generated_tests.rs"));
    }
}

#[cfg(feature = "std")]
pub mod candump;
#[cfg(feature = "std")]
pub mod model;
#[cfg(feature = "std")]
pub mod runtime;

pub use codec::CodecError;
