//! End-to-end protection in the style of AUTOSAR E2E Profile 1.
//!
//! Layout (checked for every message marked `E2EProtected` when a DBC is loaded): byte 0 is the
//! CRC, bits 8..11 the alive counter. The CRC is CRC-8 SAE J1850 (polynomial 0x1D, initial value
//! 0xFF, final XOR 0xFF) over the data id — here the CAN id, low byte then high byte — followed by
//! every payload byte except the CRC byte itself. The counter runs 0..=14 and wraps; 15 is never
//! sent, as in Profile 1. Reference: docs/reference/can-and-rt.md, "Supervision".

/// Largest alive-counter value; the counter wraps from here to 0.
pub const COUNTER_MAX: u8 = 14;

const fn crc8_table() -> [u8; 256] {
    let mut table = [0u8; 256];
    let mut i = 0;
    while i < 256 {
        let mut crc = i as u8;
        let mut bit = 0;
        while bit < 8 {
            crc = if crc & 0x80 != 0 { (crc << 1) ^ 0x1D } else { crc << 1 };
            bit += 1;
        }
        table[i] = crc;
        i += 1;
    }
    table
}

static CRC8_TABLE: [u8; 256] = crc8_table();

/// CRC-8 SAE J1850 of `bytes` (check value over `"123456789"`: 0x4B).
pub fn crc8_sae_j1850(bytes: &[u8]) -> u8 {
    crc8_continue(0xFF, bytes) ^ 0xFF
}

fn crc8_continue(mut crc: u8, bytes: &[u8]) -> u8 {
    for &b in bytes {
        crc = CRC8_TABLE[usize::from(crc ^ b)];
    }
    crc
}

/// The CRC a protected frame must carry in byte 0.
pub fn frame_crc(data_id: u16, payload: &[u8]) -> u8 {
    let crc = crc8_continue(0xFF, &data_id.to_le_bytes());
    let rest = payload.get(1..).unwrap_or(&[]);
    crc8_continue(crc, rest) ^ 0xFF
}

/// The counter that follows `counter`.
pub const fn next_counter(counter: u8) -> u8 {
    if counter >= COUNTER_MAX { 0 } else { counter + 1 }
}

/// Writes `counter` into bits 8..11 and the CRC into byte 0. Payloads shorter than 2 bytes cannot
/// be protected and are left as they are.
pub fn protect(data_id: u16, payload: &mut [u8], counter: u8) {
    if payload.len() < 2 {
        return;
    }
    payload[1] = (payload[1] & 0xF0) | (counter & 0x0F);
    payload[0] = frame_crc(data_id, payload);
}

/// What a receiver learns from one protected frame on its own; sequence checks need history and
/// live in the link's supervisor.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum E2eCheck {
    /// CRC matches; the frame's counter.
    Ok {
        /// Alive counter, 0..=14.
        counter: u8,
    },
    /// CRC mismatch: the frame is corrupt or from another data id.
    WrongCrc,
    /// CRC matches but the counter is 15, which Profile 1 never sends.
    InvalidCounter,
    /// Too short to carry CRC and counter.
    TooShort,
    /// The message carries no protection (nothing to check).
    NotProtected,
}

/// Checks CRC and counter range of a protected frame.
pub fn check(data_id: u16, payload: &[u8]) -> E2eCheck {
    if payload.len() < 2 {
        return E2eCheck::TooShort;
    }
    if payload[0] != frame_crc(data_id, payload) {
        return E2eCheck::WrongCrc;
    }
    let counter = payload[1] & 0x0F;
    if counter > COUNTER_MAX { E2eCheck::InvalidCounter } else { E2eCheck::Ok { counter } }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc_matches_the_sae_j1850_check_value() {
        assert_eq!(crc8_sae_j1850(b"123456789"), 0x4B);
        assert_eq!(crc8_sae_j1850(&[]), 0x00);
        // AUTOSAR CRC specification example: 00 00 00 00 -> 0x59.
        assert_eq!(crc8_sae_j1850(&[0, 0, 0, 0]), 0x59);
    }

    #[test]
    fn protected_frame_checks_ok_and_any_bit_flip_is_caught() {
        let mut data = [0u8, 0, 0x12, 0x34, 0x56, 0x78, 0x9A, 0xBC];
        protect(0x100, &mut data, 7);
        assert_eq!(check(0x100, &data), E2eCheck::Ok { counter: 7 });
        for byte in 0..8 {
            for bit in 0..8 {
                let mut bad = data;
                bad[byte] ^= 1 << bit;
                assert_eq!(check(0x100, &bad), E2eCheck::WrongCrc, "flip byte {byte} bit {bit}");
            }
        }
    }

    #[test]
    fn a_frame_under_another_id_fails_its_crc() {
        let mut data = [0u8; 8];
        protect(0x100, &mut data, 0);
        assert_eq!(check(0x110, &data), E2eCheck::WrongCrc);
    }

    #[test]
    fn counter_wraps_after_fourteen_and_fifteen_is_rejected() {
        assert_eq!(next_counter(13), 14);
        assert_eq!(next_counter(14), 0);
        let mut data = [0u8; 4];
        protect(0x80, &mut data, 15);
        assert_eq!(check(0x80, &data), E2eCheck::InvalidCounter);
        assert_eq!(check(0x80, &data[..1]), E2eCheck::TooShort);
    }
}
