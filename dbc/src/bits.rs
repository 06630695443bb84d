//! Bit packing of signals into classical CAN payloads (at most 8 bytes).
//!
//! Both byte orders are handled by loading the payload as one 64-bit word, so a signal costs a
//! shift and a mask instead of a loop over bits; this sits on the 1 kHz path of the bench and of
//! any firmware using the codec.

use crate::spec::{ByteOrder, Layout};

fn word_le(data: &[u8]) -> u64 {
    let mut buf = [0u8; 8];
    let n = data.len().min(8);
    buf[..n].copy_from_slice(&data[..n]);
    u64::from_le_bytes(buf)
}

fn word_be(data: &[u8]) -> u64 {
    let mut buf = [0u8; 8];
    let n = data.len().min(8);
    buf[..n].copy_from_slice(&data[..n]);
    u64::from_be_bytes(buf)
}

fn mask(len: u8) -> u64 {
    if len >= 64 { u64::MAX } else { (1u64 << len) - 1 }
}

/// The raw value of a signal, sign-extended when the signal is signed. A layout that does not fit
/// an 8-byte frame reads as 0 (layouts are validated when a DBC is loaded; this never panics).
pub fn extract(data: &[u8], layout: &Layout) -> i64 {
    let Some(sh) = layout.word_shift() else { return 0 };
    let word = match layout.byte_order {
        ByteOrder::LittleEndian => word_le(data),
        ByteOrder::BigEndian => word_be(data),
    };
    let raw = (word >> sh) & mask(layout.len);
    if layout.signed && layout.len < 64 && raw >> (layout.len - 1) & 1 == 1 {
        (raw | !mask(layout.len)) as i64
    } else {
        raw as i64
    }
}

/// Writes a raw value (its low `len` bits) into the payload, leaving other bits untouched. Bytes
/// beyond `data.len()` are not written.
pub fn insert(data: &mut [u8], layout: &Layout, raw: i64) {
    let Some(sh) = layout.word_shift() else { return };
    let m = mask(layout.len);
    let bits = (raw as u64) & m;
    let n = data.len().min(8);
    match layout.byte_order {
        ByteOrder::LittleEndian => {
            let word = (word_le(data) & !(m << sh)) | (bits << sh);
            data[..n].copy_from_slice(&word.to_le_bytes()[..n]);
        }
        ByteOrder::BigEndian => {
            let word = (word_be(data) & !(m << sh)) | (bits << sh);
            data[..n].copy_from_slice(&word.to_be_bytes()[..n]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn le(start_bit: u16, len: u8, signed: bool) -> Layout {
        Layout { start_bit, len, byte_order: ByteOrder::LittleEndian, signed, factor: 1.0, offset: 0.0 }
    }

    fn be(start_bit: u16, len: u8, signed: bool) -> Layout {
        Layout { start_bit, len, byte_order: ByteOrder::BigEndian, signed, factor: 1.0, offset: 0.0 }
    }

    #[test]
    fn intel_signal_spanning_bytes_reads_lsb_first() {
        // 12 bits from bit 4: low nibble of the value in the high nibble of byte 0.
        let data = [0xB0, 0x5A, 0, 0, 0, 0, 0, 0];
        assert_eq!(extract(&data, &le(4, 12, false)), 0x5AB);
    }

    #[test]
    fn motorola_signal_reads_msb_first() {
        // Start bit 7 (MSB of byte 0), 16 bits: bytes 0 and 1 big-endian.
        let data = [0x12, 0x34, 0, 0, 0, 0, 0, 0];
        assert_eq!(extract(&data, &be(7, 16, false)), 0x1234);
        // Start bit 3, 8 bits: low nibble of byte 0, then high nibble of byte 1.
        assert_eq!(extract(&data, &be(3, 8, false)), 0x23);
    }

    #[test]
    fn signed_values_are_sign_extended() {
        let mut data = [0u8; 8];
        insert(&mut data, &le(16, 14, true), -1234);
        assert_eq!(extract(&data, &le(16, 14, true)), -1234);
        assert_eq!(extract(&data, &le(16, 14, false)), (1 << 14) - 1234);
    }

    #[test]
    fn insert_leaves_neighbouring_bits_alone() {
        let mut data = [0xFF; 8];
        insert(&mut data, &be(11, 6, false), 0);
        assert_eq!(data, [0xFF, 0xF0, 0x3F, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF]);
        let mut data = [0xFF; 4];
        insert(&mut data, &le(30, 2, false), 0);
        assert_eq!(data, [0xFF, 0xFF, 0xFF, 0x3F]);
    }

    #[test]
    fn full_width_signal_round_trips() {
        let mut data = [0u8; 8];
        insert(&mut data, &le(0, 64, true), i64::MIN + 5);
        assert_eq!(extract(&data, &le(0, 64, true)), i64::MIN + 5);
    }

    #[test]
    fn layouts_outside_the_frame_read_zero_and_write_nothing() {
        let mut data = [0xAAu8; 8];
        insert(&mut data, &le(60, 8, false), 0);
        assert_eq!(data, [0xAA; 8]);
        assert_eq!(extract(&data, &le(60, 8, false)), 0);
        assert_eq!(extract(&data, &be(56, 16, false)), 0);
    }
}
