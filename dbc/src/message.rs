//! What every generated message is, so that generic code takes any of them: a publisher that
//! keeps a message's counter and schedule, a table of supervised messages, the lockstep frames.

use crate::codec::CodecError;
use crate::e2e::E2eCheck;
use crate::spec::MessageSpec;

/// A message of a generated message set (and an `embedded_can::Frame`).
pub trait Message: embedded_can::Frame + Copy {
    /// Its static description: id, DLC, cycle time, send type, sender, protection, signals.
    const SPEC: MessageSpec;
    /// From a payload; its length must be the DLC.
    fn from_bytes(data: &[u8]) -> Result<Self, CodecError>;
    /// Payload bytes.
    fn bytes(&self) -> &[u8];
    /// Writes the alive counter and the CRC where the message is protected (nothing otherwise).
    fn protect_with(&mut self, counter: u8);
    /// The frame's own E2E check (CRC and counter range; sequence checks need history).
    fn check(&self) -> E2eCheck;
}
