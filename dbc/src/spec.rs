//! Static descriptions of messages and signals.
//!
//! One definition of a signal's layout serves three users: the code generated from `regen.dbc` at
//! build time, the run-time decoder that reads any DBC, and the build script itself (which includes
//! this file with `#[path]`). Keeping it in one place is what makes "the DBC is the single source of
//! truth" hold: nothing else computes a bit position or a scale.

/// Bit order of a signal in the frame, as DBC `@1` (Intel) or `@0` (Motorola).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ByteOrder {
    /// Intel, `@1`: the start bit is the least significant bit.
    LittleEndian,
    /// Motorola, `@0`: the start bit is the most significant bit, in DBC's sawtooth numbering.
    BigEndian,
}

/// Where a signal sits in a frame and how raw integers map to physical values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Layout {
    /// DBC start bit (byte × 8 + bit in byte).
    pub start_bit: u16,
    /// Length in bits, 1..=64.
    pub len: u8,
    /// Bit order.
    pub byte_order: ByteOrder,
    /// Two's-complement signed raw value.
    pub signed: bool,
    /// physical = raw × factor + offset.
    pub factor: f64,
    /// physical = raw × factor + offset.
    pub offset: f64,
}

impl Layout {
    /// Smallest raw value the bits can hold.
    pub const fn raw_min(&self) -> i128 {
        if self.signed { -(1i128 << (self.len - 1)) } else { 0 }
    }

    /// Largest raw value the bits can hold.
    pub const fn raw_max(&self) -> i128 {
        if self.signed { (1i128 << (self.len - 1)) - 1 } else { (1i128 << self.len) - 1 }
    }

    /// Physical value of a raw integer.
    pub fn to_physical(self, raw: i64) -> f64 {
        raw as f64 * self.factor + self.offset
    }

    /// The unrounded raw value a physical value maps to.
    pub fn raw_of(self, physical: f64) -> f64 {
        (physical - self.offset) / self.factor
    }

    /// Shift that brings the signal's least significant bit to bit 0 of the 64-bit word its byte
    /// order loads from the payload (little-endian: `u64::from_le_bytes`, big-endian:
    /// `u64::from_be_bytes`, the payload in the first bytes either way), or `None` if the layout
    /// does not fit an 8-byte frame. The run-time packer and the code generator both use it, so
    /// generated accessors carry the same constant the packer computes.
    pub const fn word_shift(&self) -> Option<u32> {
        let len = self.len as u32;
        let start = self.start_bit as u32;
        if len == 0 || len > 64 || start > 63 {
            return None;
        }
        match self.byte_order {
            ByteOrder::LittleEndian => {
                if start + len <= 64 {
                    Some(start)
                } else {
                    None
                }
            }
            ByteOrder::BigEndian => {
                // Position of the MSB counted from the most significant bit of the big-endian word.
                let msb_from_top = (start / 8) * 8 + (7 - start % 8);
                let lsb_from_top = msb_from_top + len - 1;
                if lsb_from_top <= 63 { Some(63 - lsb_from_top) } else { None }
            }
        }
    }

    /// The bits the signal occupies, as a mask over the frame image where bit `8·i + j` is bit
    /// `j` of byte `i`; `None` when the signal leaves an 8-byte frame.
    pub fn occupied_bits(&self) -> Option<u64> {
        if self.len == 0 || self.len > 64 {
            return None;
        }
        let mut mask = 0u64;
        let mut bit = u32::from(self.start_bit);
        for i in 0..self.len {
            if bit > 63 {
                return None;
            }
            mask |= 1u64 << bit;
            if i + 1 == self.len {
                break;
            }
            bit = match self.byte_order {
                ByteOrder::LittleEndian => bit + 1,
                // Motorola walks from the MSB towards less significant bits: down within a byte,
                // then to bit 7 of the next byte.
                ByteOrder::BigEndian => {
                    if bit % 8 == 0 {
                        bit + 15
                    } else {
                        bit - 1
                    }
                }
            };
        }
        Some(mask)
    }

    /// Whether the signal fits in a frame of `dlc` bytes.
    pub fn fits_in(&self, dlc: usize) -> bool {
        match self.occupied_bits() {
            Some(mask) => dlc >= 8 || mask >> (dlc * 8) == 0,
            None => false,
        }
    }
}

/// How a message is sent (`GenMsgSendType`, by label): the restbus and the receive supervisor
/// need to know which messages come on a cycle and which only on an event.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SendType {
    /// On its cycle time, always (`Cyclic`, the default).
    Cyclic,
    /// On an event only (`Spontaneous`, and Vector's other event types): never timed out.
    Event,
    /// On its cycle time while its sender is in the state that uses it (`CyclicIfActive`):
    /// never timed out by a receiver that does not know that state.
    CyclicIfActive,
    /// Not sent (`NoMsgSendType`).
    None,
}

impl SendType {
    /// From a `GenMsgSendType` label (Vector's and AUTOSAR's spellings); unknown labels are `None`.
    pub fn from_label(label: &str) -> Option<Self> {
        Some(match label {
            "Cyclic" | "cyclic" | "Periodic" => SendType::Cyclic,
            "Spontaneous"
            | "spontaneous"
            | "Event"
            | "OnChange"
            | "OnWrite"
            | "OnWriteWithRepetition"
            | "OnChangeWithRepetition"
            | "SpontaneousWithDelay"
            | "SpontaneousWithRepetition"
            | "IfActive" => SendType::Event,
            "CyclicIfActive"
            | "CyclicIfActiveFast"
            | "CyclicAndSpontaneous"
            | "CyclicOnChange"
            | "CyclicIfActiveAndSpontaneous"
            | "CyclicAndSpontaneousWithDelay" => SendType::CyclicIfActive,
            "NoMsgSendType" | "NoSigSendType" | "not_used" | "NotUsed" => SendType::None,
            _ => return None,
        })
    }

    /// Whether a receiver times the message out when it stops.
    pub const fn supervised_timeout(self) -> bool {
        matches!(self, SendType::Cyclic)
    }
}

/// A signal of a generated message.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SignalSpec {
    /// Name in the DBC.
    pub name: &'static str,
    /// Position and scaling.
    pub layout: Layout,
    /// Smallest physical value the DBC allows.
    pub min: f64,
    /// Largest physical value the DBC allows.
    pub max: f64,
    /// Unit as written in the DBC (`-` for dimensionless).
    pub unit: &'static str,
}

/// A generated message.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MessageSpec {
    /// Name in the DBC.
    pub name: &'static str,
    /// CAN identifier (its `Ord` is the arbitration order).
    pub id: embedded_can::Id,
    /// Data length in bytes.
    pub dlc: u8,
    /// `GenMsgCycleTime`, milliseconds.
    pub cycle_time_ms: u32,
    /// `GenMsgSendType`.
    pub send_type: SendType,
    /// `GenMsgStartDelayTime`, ms: the first transmission's offset, the phase of the message
    /// within its cycle.
    pub start_delay_ms: u32,
    /// Transmitting node.
    pub sender: &'static str,
    /// Carries CRC (byte 0) and alive counter (bits 8..11).
    pub e2e: bool,
    /// Signals in DBC order.
    pub signals: &'static [SignalSpec],
}

impl MessageSpec {
    /// The id's raw number (11 or 29 bits).
    pub fn raw_id(&self) -> u32 {
        match self.id {
            embedded_can::Id::Standard(s) => u32::from(s.as_raw()),
            embedded_can::Id::Extended(e) => e.as_raw(),
        }
    }

    /// A 29-bit identifier.
    pub const fn is_extended(&self) -> bool {
        matches!(self.id, embedded_can::Id::Extended(_))
    }

    /// A signal by its DBC name.
    pub fn signal(&self, name: &str) -> Option<&'static SignalSpec> {
        self.signals.iter().find(|s| s.name == name)
    }
}

/// Worst-case length on the wire of a classical CAN data frame with `dlc` bytes, stuff bits
/// included (Davis et al. 2007; the formula of Linux `can/length.h` and can-utils `canframelen.h`):
/// 55 + 10·n bits with an 11-bit id, 80 + 10·n with a 29-bit id.
pub const fn worst_case_frame_bits(dlc: usize, extended: bool) -> u32 {
    let n = if dlc > 8 { 8 } else { dlc } as u32;
    if extended { 80 + 10 * n } else { 55 + 10 * n }
}

/// A message set's `VERSION "MAJOR.MINOR"`: `"2.0"` → `(2, 0)`. Anything else — a missing minor,
/// a third part, a sign, a part over 255 — is `None`: boards compare this version, and a silent 0
/// would make every board built from a malformed file agree with every other.
pub fn parse_version(v: &str) -> Option<(u8, u8)> {
    let (major, minor) = v.trim().split_once('.')?;
    let num = |p: &str| {
        if p.is_empty() || !p.bytes().all(|b| b.is_ascii_digit()) {
            return None;
        }
        p.parse::<u8>().ok()
    };
    Some((num(major)?, num(minor)?))
}
