//! A classical CAN frame and the envelope it travels in.

/// A classical CAN data frame (0..8 bytes).
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct Frame {
    /// Identifier without flags.
    pub id: u32,
    /// 29-bit identifier.
    pub extended: bool,
    len: u8,
    data: [u8; 8],
}

impl Frame {
    /// A frame, or `None` if the id does not fit or there are more than 8 bytes.
    pub fn new(id: u32, extended: bool, data: &[u8]) -> Option<Self> {
        let limit = if extended { 0x1FFF_FFFF } else { 0x7FF };
        if id > limit || data.len() > 8 {
            return None;
        }
        let mut buf = [0u8; 8];
        buf[..data.len()].copy_from_slice(data);
        Some(Self { id, extended, len: data.len() as u8, data: buf })
    }

    /// The frame a generated message (or any `embedded_can::Frame`) travels in. Infallible: an
    /// `embedded_can` id is valid by construction and its payload is at most 8 bytes.
    pub fn from_message(m: &impl embedded_can::Frame) -> Self {
        let (id, extended) = match m.id() {
            embedded_can::Id::Standard(s) => (u32::from(s.as_raw()), false),
            embedded_can::Id::Extended(e) => (e.as_raw(), true),
        };
        let src = m.data();
        let n = src.len().min(8);
        let mut data = [0u8; 8];
        data[..n].copy_from_slice(&src[..n]);
        Self { id, extended, len: n as u8, data }
    }

    /// Payload.
    pub fn data(&self) -> &[u8] {
        &self.data[..usize::from(self.len)]
    }

    /// Payload, mutable (fault injection flips bits here).
    pub fn data_mut(&mut self) -> &mut [u8] {
        &mut self.data[..usize::from(self.len)]
    }
}

/// The link's frame is an `embedded_can` frame, so generic CAN code (and the generated codec's
/// messages, which are too) can take either.
impl embedded_can::Frame for Frame {
    fn new(id: impl Into<embedded_can::Id>, data: &[u8]) -> Option<Self> {
        match id.into() {
            embedded_can::Id::Standard(s) => Frame::new(u32::from(s.as_raw()), false, data),
            embedded_can::Id::Extended(e) => Frame::new(e.as_raw(), true, data),
        }
    }

    fn new_remote(_id: impl Into<embedded_can::Id>, _dlc: usize) -> Option<Self> {
        None // classical data frames only: regen.dbc has no remote frames
    }

    fn is_extended(&self) -> bool {
        self.extended
    }

    fn is_remote_frame(&self) -> bool {
        false
    }

    fn id(&self) -> embedded_can::Id {
        if self.extended {
            embedded_can::ExtendedId::new(self.id)
                .map_or(embedded_can::Id::Standard(embedded_can::StandardId::ZERO), embedded_can::Id::Extended)
        } else {
            embedded_can::StandardId::new(self.id as u16)
                .map_or(embedded_can::Id::Standard(embedded_can::StandardId::ZERO), embedded_can::Id::Standard)
        }
    }

    fn dlc(&self) -> usize {
        usize::from(self.len)
    }

    fn data(&self) -> &[u8] {
        Frame::data(self)
    }
}

impl core::fmt::Debug for Frame {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        if self.extended {
            write!(f, "{:08X}#", self.id)?;
        } else {
            write!(f, "{:03X}#", self.id)?;
        }
        for b in self.data() {
            write!(f, "{b:02X}")?;
        }
        Ok(())
    }
}

/// A received frame with its receive time, µs (bus clock for the virtual bus, a monotonic clock
/// for SocketCAN, simulated time in lockstep).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Envelope {
    /// The frame.
    pub frame: Frame,
    /// Receive time, µs.
    pub time_us: u64,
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
        assert_eq!(Frame::from_message(&m), Frame::new(PlantFast::ID, false, m.bytes()).unwrap());
        let b = EcuBrake::new();
        let f = Frame::from_message(&b);
        assert_eq!((f.id, f.extended, f.data().len()), (EcuBrake::ID, false, EcuBrake::DLC));
    }

    #[test]
    fn it_is_an_embedded_can_frame_and_round_trips_through_the_trait() {
        use embedded_can::Frame as _;
        let f = Frame::new(0x123, false, &[1, 2, 3]).unwrap();
        let g = <Frame as embedded_can::Frame>::new(f.id(), embedded_can::Frame::data(&f)).unwrap();
        assert_eq!(f, g);
        assert_eq!((f.dlc(), f.is_extended(), f.is_remote_frame()), (3, false, false));
        let x = Frame::new(0x1234_5678, true, &[]).unwrap();
        assert_eq!(Frame::from_message(&x), x);
        assert!(Frame::new(0x800, false, &[]).is_none(), "an 11-bit id ends at 0x7FF");
    }
}
