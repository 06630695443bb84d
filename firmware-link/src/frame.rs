//! A classical CAN frame, its identifier, and the envelope it travels in.
//!
//! The identifier is `embedded_can::Id`, never a bare number: its `Ord` is the bus's arbitration
//! order (a lower base id wins; with equal base ids a standard frame beats an extended one), so
//! arbitration, filters and lookups cannot forget the extended bit. A frame's fields are private,
//! so a frame that exists has a valid id and at most 8 bytes. A received frame travels in an
//! [`Envelope`] with its [`RxTime`].

pub use embedded_can::{ExtendedId, Id, StandardId};

/// A classical CAN data frame (0..8 bytes).
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct Frame {
    id: Id,
    len: u8,
    data: [u8; 8],
}

/// The id's raw number (11 or 29 bits, without flags).
pub fn raw_id(id: Id) -> u32 {
    match id {
        Id::Standard(s) => u32::from(s.as_raw()),
        Id::Extended(e) => e.as_raw(),
    }
}

/// An id from its raw number and format, `None` if the number does not fit.
pub fn id_from_raw(raw: u32, extended: bool) -> Option<Id> {
    if extended {
        ExtendedId::new(raw).map(Id::Extended)
    } else {
        u16::try_from(raw).ok().and_then(StandardId::new).map(Id::Standard)
    }
}

/// A standard id known at compile time (generated code, tests); a constant out of range is a
/// compile error where it is evaluated in const context.
pub const fn standard(raw: u16) -> Id {
    match StandardId::new(raw) {
        Some(s) => Id::Standard(s),
        None => panic!("a standard CAN id is at most 0x7FF"),
    }
}

/// An extended id known at compile time.
pub const fn extended(raw: u32) -> Id {
    match ExtendedId::new(raw) {
        Some(e) => Id::Extended(e),
        None => panic!("an extended CAN id is at most 0x1FFFFFFF"),
    }
}

/// A compact key for an id, for tables scanned on every frame: the raw number with bit 31 set for
/// an extended id (distinct for every id; not the arbitration order, which is `Id`'s `Ord`).
pub fn id_key(id: Id) -> u32 {
    match id {
        Id::Standard(s) => u32::from(s.as_raw()),
        Id::Extended(e) => e.as_raw() | (1 << 31),
    }
}

impl Frame {
    /// A frame, or `None` if there are more than 8 bytes.
    pub fn new(id: impl Into<Id>, data: &[u8]) -> Option<Self> {
        if data.len() > 8 {
            return None;
        }
        let mut buf = [0u8; 8];
        buf[..data.len()].copy_from_slice(data);
        Some(Self { id: id.into(), len: data.len() as u8, data: buf })
    }

    /// A frame from a raw id number and its format (logs, adapters, register values), or `None`
    /// if the id does not fit or there are more than 8 bytes.
    pub fn from_raw(raw_id: u32, extended: bool, data: &[u8]) -> Option<Self> {
        Self::new(id_from_raw(raw_id, extended)?, data)
    }

    /// The frame a generated message (or any `embedded_can::Frame`) travels in. Infallible: an
    /// `embedded_can` id is valid by construction, and at most 8 payload bytes are taken.
    pub fn from_message(m: &impl embedded_can::Frame) -> Self {
        let src = m.data();
        let n = src.len().min(8);
        let mut data = [0u8; 8];
        data[..n].copy_from_slice(&src[..n]);
        Self { id: m.id(), len: n as u8, data }
    }

    /// The identifier.
    #[inline]
    pub const fn id(&self) -> Id {
        self.id
    }

    /// The identifier's raw number (without the format; see [`Self::is_extended`]).
    pub fn raw_id(&self) -> u32 {
        raw_id(self.id)
    }

    /// A 29-bit identifier.
    pub const fn is_extended(&self) -> bool {
        matches!(self.id, Id::Extended(_))
    }

    /// The same payload under another id (fault injection: masquerade).
    pub const fn with_id(mut self, id: Id) -> Self {
        self.id = id;
        self
    }

    /// Payload length, 0..=8.
    pub const fn dlc(&self) -> usize {
        self.len as usize
    }

    /// Payload.
    pub fn data(&self) -> &[u8] {
        &self.data[..usize::from(self.len)]
    }

    /// The payload followed by zeros to 8 bytes (a frame's bytes past its length are zero: every
    /// constructor pads with them and [`Self::data_mut`] reaches the payload only), for decoders
    /// that load a frame as 64-bit words.
    #[inline]
    pub const fn padded(&self) -> [u8; 8] {
        self.data
    }

    /// Payload, mutable (fault injection flips bits here).
    pub fn data_mut(&mut self) -> &mut [u8] {
        &mut self.data[..usize::from(self.len)]
    }
}

/// The link's frame is an `embedded_can` frame, so generic CAN code (and the generated codec's
/// messages, which are too) can take either.
impl embedded_can::Frame for Frame {
    fn new(id: impl Into<Id>, data: &[u8]) -> Option<Self> {
        Frame::new(id, data)
    }

    fn new_remote(_id: impl Into<Id>, _dlc: usize) -> Option<Self> {
        None // data frames only: a remote frame is counted by the transport, never carried
    }

    fn is_extended(&self) -> bool {
        Frame::is_extended(self)
    }

    fn is_remote_frame(&self) -> bool {
        false
    }

    fn id(&self) -> Id {
        self.id
    }

    fn dlc(&self) -> usize {
        usize::from(self.len)
    }

    fn data(&self) -> &[u8] {
        Frame::data(self)
    }
}

impl core::fmt::Debug for Frame {
    /// candump's notation: `123#DEADBEEF`, `1ABCDEF0#` (eight hex digits for an extended id).
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self.id {
            Id::Extended(e) => write!(f, "{:08X}#", e.as_raw())?,
            Id::Standard(s) => write!(f, "{:03X}#", s.as_raw())?,
        }
        for b in self.data() {
            write!(f, "{b:02X}")?;
        }
        Ok(())
    }
}

/// When a frame was received, µs on the receiver's clock: the bus clock for the virtual bus, a
/// monotonic clock for SocketCAN and slcan, simulated time in lockstep. Only times of one
/// receiver compare.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct RxTime(u64);

impl RxTime {
    /// A receive time of `us` microseconds.
    pub const fn from_micros(us: u64) -> Self {
        Self(us)
    }

    /// Microseconds.
    pub const fn as_micros(self) -> u64 {
        self.0
    }
}

/// A received frame with its receive time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Envelope {
    /// The frame.
    pub frame: Frame,
    /// When it was received.
    pub time: RxTime,
}

impl Envelope {
    /// A frame received at `time_us`.
    pub const fn at(frame: Frame, time_us: u64) -> Self {
        Self { frame, time: RxTime(time_us) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dbc::messages::{EcuBrake, PlantFast};

    #[test]
    fn a_generated_message_becomes_the_same_frame_as_its_id_and_bytes() {
        let mut m = PlantFast::new();
        m.set_motor_speed_rpm(1234.0).unwrap().set_hall_sector_raw(3).unwrap();
        m.protect(5);
        assert_eq!(Frame::from_message(&m), Frame::new(PlantFast::ID, m.bytes()).unwrap());
        let b = EcuBrake::new();
        let f = Frame::from_message(&b);
        assert_eq!((f.id(), f.is_extended(), f.data().len()), (EcuBrake::ID, false, EcuBrake::DLC));
    }

    #[test]
    fn it_is_an_embedded_can_frame_and_round_trips_through_the_trait() {
        use embedded_can::Frame as _;
        let f = Frame::from_raw(0x123, false, &[1, 2, 3]).unwrap();
        let g = <Frame as embedded_can::Frame>::new(f.id(), embedded_can::Frame::data(&f)).unwrap();
        assert_eq!(f, g);
        assert_eq!((f.dlc(), f.is_extended(), f.is_remote_frame()), (3, false, false));
        let x = Frame::from_raw(0x1234_5678, true, &[]).unwrap();
        assert_eq!(Frame::from_message(&x), x);
        assert!(Frame::from_raw(0x800, false, &[]).is_none(), "an 11-bit id ends at 0x7FF");
        assert!(Frame::from_raw(0x2000_0000, true, &[]).is_none(), "a 29-bit id ends at 0x1FFFFFFF");
        assert!(Frame::new(standard(1), &[0; 9]).is_none(), "a classical frame has at most 8 bytes");
    }

    #[test]
    fn ids_order_as_arbitration_does() {
        // An extended id whose base id (its top 11 bits) is lower wins against a standard id:
        // 0x7FF extended has base id 0, so it beats standard 0x001 (bxcan's
        // lower_ids_win_arbitration; embedded-can's Ord).
        assert!(extended(0x7FF) < standard(0x001));
        // With the same base id the standard frame wins (its IDE bit is dominant).
        assert!(standard(0x123) < extended(0x123 << 18));
        assert!(standard(0x100) < standard(0x101));
        // Keys are distinct per id, whatever the format.
        assert_ne!(id_key(standard(0x123)), id_key(extended(0x123)));
    }

    #[test]
    fn debug_prints_candump_notation() {
        let f = Frame::from_raw(0x1ABC_DEF0, true, &[0xDE, 0xAD]).unwrap();
        assert_eq!(format!("{f:?}"), "1ABCDEF0#DEAD");
        assert_eq!(format!("{:?}", Frame::from_raw(0x80, false, &[]).unwrap()), "080#");
    }
}
