//! Physical ↔ raw conversion with the DBC's range checks, shared by every generated message.
//!
//! Encoding outside `[min, max]` is an error by default: a command the contract cannot carry must
//! not silently become another command. Saturating encode exists for callers that choose clamping
//! explicitly; it still refuses NaN, because there is no value NaN could honestly clamp to.

use crate::bits;
use crate::spec::SignalSpec;

/// Why a value or a frame could not be encoded or decoded.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CodecError {
    /// Payload length differs from the message's DLC.
    #[error("{message}: expected {expected} data bytes, got {actual}")]
    WrongLength {
        /// Message name.
        message: &'static str,
        /// DLC from the DBC.
        expected: usize,
        /// Bytes received.
        actual: usize,
    },
    /// The frame's id is not this message's.
    #[error("{message}: frame id {id:#x} is not this message's id")]
    WrongId {
        /// Message name.
        message: &'static str,
        /// Id received.
        id: u32,
    },
    /// No message of the DBC has this id.
    #[error("no message with id {id:#x}{}", if *.extended { " (extended)" } else { "" })]
    UnknownId {
        /// Id received.
        id: u32,
        /// Whether the id was 29-bit.
        extended: bool,
    },
    /// A physical value outside the signal's DBC range.
    #[error("{signal}: {value} is outside [{min}, {max}]")]
    OutOfRange {
        /// Signal name.
        signal: &'static str,
        /// Value asked for.
        value: f64,
        /// DBC minimum.
        min: f64,
        /// DBC maximum.
        max: f64,
    },
    /// NaN or infinite.
    #[error("{signal}: value is not finite")]
    NotFinite {
        /// Signal name.
        signal: &'static str,
    },
    /// A raw value that names no entry of the signal's value table.
    #[error("{signal}: raw value {raw} is not in its value table")]
    UnknownEnumValue {
        /// Signal name.
        signal: &'static str,
        /// Raw value found.
        raw: i64,
    },
    /// The message has no signal of that name.
    #[error("no such signal")]
    UnknownSignal,
}

/// Raw value of a signal in a payload.
pub fn get_raw(data: &[u8], spec: &SignalSpec) -> i64 {
    bits::extract(data, &spec.layout)
}

/// Physical value of a signal in a payload.
pub fn get_physical(data: &[u8], spec: &SignalSpec) -> f64 {
    spec.layout.to_physical(get_raw(data, spec))
}

/// Rounds half away from zero without libm (core has no `f64::round`); `value` is finite and
/// within the raw range here, so the cast does not saturate. Generated setters call it too.
#[inline]
pub fn round(value: f64) -> i64 {
    if value >= 0.0 { (value + 0.5) as i64 } else { (value - 0.5) as i64 }
}

/// [`round`] in single precision, for the generated `_f32` setters: a board whose FPU has single
/// precision only (Cortex-M4F) encodes without software double arithmetic.
#[inline]
pub fn round_f32(value: f32) -> i64 {
    if value >= 0.0 { (value + 0.5) as i64 } else { (value - 0.5) as i64 }
}

/// [`round_f32`] into an `i32`, for signals whose raw range fits one (every signal of regen.dbc
/// but the 32-bit step counters): a Cortex-M4 converts f32 to i32 in one instruction, to i64 in a
/// library call.
#[inline]
pub fn round_f32_i32(value: f32) -> i32 {
    if value >= 0.0 { (value + 0.5) as i32 } else { (value - 0.5) as i32 }
}

fn range_error(spec: &SignalSpec, value: f64) -> CodecError {
    CodecError::OutOfRange { signal: spec.name, value, min: spec.min, max: spec.max }
}

/// Why `value` was refused by a signal whose range test it failed: not finite, or out of range.
/// Generated setters call it only on that (cold) path.
#[cold]
pub fn refusal(spec: &SignalSpec, value: f64) -> CodecError {
    if value.is_finite() { range_error(spec, value) } else { CodecError::NotFinite { signal: spec.name } }
}

/// Raw value for a physical one, or an error if it is not finite, outside `[min, max]`, or does
/// not fit the signal's bits.
pub fn encode(spec: &SignalSpec, value: f64) -> Result<i64, CodecError> {
    if !value.is_finite() || value < spec.min || value > spec.max {
        return Err(refusal(spec, value));
    }
    // The DBC range is checked to fit the bits when the DBC is loaded, so the clamp only absorbs
    // floating-point error at the boundaries.
    let raw = round(spec.layout.raw_of(value));
    let lo = spec.layout.raw_min().max(i128::from(i64::MIN)) as i64;
    let hi = spec.layout.raw_max().min(i128::from(i64::MAX)) as i64;
    Ok(raw.clamp(lo, hi))
}

/// Raw value for a physical one clamped into `[min, max]`; only NaN is refused.
pub fn encode_saturating(spec: &SignalSpec, value: f64) -> Result<i64, CodecError> {
    if value.is_nan() {
        return Err(CodecError::NotFinite { signal: spec.name });
    }
    encode(spec, value.clamp(spec.min, spec.max))
}

/// Checks that a raw value fits the bits and maps into `[min, max]`.
pub fn check_raw(spec: &SignalSpec, raw: i64) -> Result<i64, CodecError> {
    let fits = i128::from(raw) >= spec.layout.raw_min() && i128::from(raw) <= spec.layout.raw_max();
    let value = spec.layout.to_physical(raw);
    let slack = spec.layout.factor.abs() * 0.5;
    if fits && value >= spec.min - slack && value <= spec.max + slack { Ok(raw) } else { Err(range_error(spec, value)) }
}

/// Encodes a physical value into a payload.
pub fn set_physical(data: &mut [u8], spec: &SignalSpec, value: f64) -> Result<(), CodecError> {
    let raw = encode(spec, value)?;
    bits::insert(data, &spec.layout, raw);
    Ok(())
}

/// Encodes a physical value into a payload, clamped into range.
pub fn set_physical_saturating(data: &mut [u8], spec: &SignalSpec, value: f64) -> Result<(), CodecError> {
    let raw = encode_saturating(spec, value)?;
    bits::insert(data, &spec.layout, raw);
    Ok(())
}

/// Writes a raw value after checking it.
pub fn set_raw(data: &mut [u8], spec: &SignalSpec, raw: i64) -> Result<(), CodecError> {
    bits::insert(data, &spec.layout, check_raw(spec, raw)?);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::{ByteOrder, Layout};

    const DUTY: SignalSpec = SignalSpec {
        name: "BoostDuty",
        layout: Layout {
            start_bit: 16,
            len: 16,
            byte_order: ByteOrder::LittleEndian,
            signed: false,
            factor: 0.0001,
            offset: 0.0,
        },
        min: 0.0,
        max: 1.0,
        unit: "-",
    };

    #[test]
    fn in_range_values_round_to_the_nearest_raw_value() {
        assert_eq!(encode(&DUTY, 0.5), Ok(5000));
        assert_eq!(encode(&DUTY, 0.123_44), Ok(1234));
        assert_eq!(encode(&DUTY, 1.0), Ok(10000));
    }

    #[test]
    fn out_of_range_and_non_finite_values_are_errors() {
        assert!(matches!(encode(&DUTY, 1.01), Err(CodecError::OutOfRange { .. })));
        assert!(matches!(encode(&DUTY, -0.2), Err(CodecError::OutOfRange { .. })));
        assert_eq!(encode(&DUTY, f64::NAN), Err(CodecError::NotFinite { signal: "BoostDuty" }));
        assert_eq!(encode(&DUTY, f64::INFINITY), Err(CodecError::NotFinite { signal: "BoostDuty" }));
    }

    #[test]
    fn saturating_encode_clamps_but_refuses_nan() {
        assert_eq!(encode_saturating(&DUTY, 7.0), Ok(10000));
        assert_eq!(encode_saturating(&DUTY, f64::NEG_INFINITY), Ok(0));
        assert!(encode_saturating(&DUTY, f64::NAN).is_err());
    }

    #[test]
    fn raw_values_outside_the_physical_range_are_refused() {
        assert_eq!(check_raw(&DUTY, 10000), Ok(10000));
        assert!(check_raw(&DUTY, 10001).is_err());
        assert!(check_raw(&DUTY, -1).is_err());
    }
}
