//! The bxCAN error status register (RM0390 CAN_ESR) as bus health and error counts.
//!
//! CAN_ESR holds the transmit and receive error counters (TEC bits 16–23, REC 24–31), the last
//! error code (LEC, bits 4–6), and the bus-off, error-passive and error-warning flags (BOFF bit 2,
//! EPVF 1, EWGF 0). The hardware sets LEC on every protocol error and clears it to 0 after a frame
//! goes through without one; software may write 7, a value the hardware never sets, so that a
//! changed LEC shows a new error. [`BusStats::observe`] counts errors that way: each time LEC
//! holds an error code it is counted and the board writes 7 back.

/// A last-error code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lec {
    /// 0: no error since the last successful frame.
    None,
    /// 1: six equal bits in a row.
    Stuff,
    /// 2: a fixed-form field held a wrong bit.
    Form,
    /// 3: nobody acknowledged our frame (the usual error of a board alone on a bus).
    Ack,
    /// 4: we sent recessive and read dominant (outside arbitration).
    BitRecessive,
    /// 5: we sent dominant and read recessive.
    BitDominant,
    /// 6: a received frame's CRC did not match.
    Crc,
    /// 7: set by software; nothing new.
    Unchanged,
}

impl Lec {
    /// From the register's three bits.
    pub fn from_bits(b: u32) -> Self {
        match b & 7 {
            0 => Lec::None,
            1 => Lec::Stuff,
            2 => Lec::Form,
            3 => Lec::Ack,
            4 => Lec::BitRecessive,
            5 => Lec::BitDominant,
            6 => Lec::Crc,
            _ => Lec::Unchanged,
        }
    }
}

/// One reading of CAN_ESR.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Esr {
    /// Transmit error counter.
    pub tec: u8,
    /// Receive error counter.
    pub rec: u8,
    /// Last error code.
    pub lec: Lec,
    /// Bus-off (TEC went past 255).
    pub bus_off: bool,
    /// Error-passive (a counter past 127).
    pub passive: bool,
    /// Error warning (a counter at 96 or more).
    pub warning: bool,
}

impl Esr {
    /// Decodes the register.
    pub fn from_bits(v: u32) -> Self {
        Self {
            tec: (v >> 16) as u8,
            rec: (v >> 24) as u8,
            lec: Lec::from_bits(v >> 4),
            bus_off: v & 0b100 != 0,
            passive: v & 0b10 != 0,
            warning: v & 0b1 != 0,
        }
    }
}

/// The error state the node reports (EcuStatus.CanBusState, EcuInfo).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum State {
    /// Error-active.
    Active,
    /// Error warning.
    Warning,
    /// Error-passive.
    Passive,
    /// Bus-off.
    BusOff,
}

impl Esr {
    /// The state, worst flag first.
    pub fn state(&self) -> State {
        if self.bus_off {
            State::BusOff
        } else if self.passive {
            State::Passive
        } else if self.warning {
            State::Warning
        } else {
            State::Active
        }
    }
}

/// Error counts since power-up.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BusStats {
    /// Stuff errors.
    pub stuff: u32,
    /// Form errors.
    pub form: u32,
    /// Acknowledgement errors.
    pub ack: u32,
    /// Bit errors (recessive sent, dominant read).
    pub bit_recessive: u32,
    /// Bit errors (dominant sent, recessive read).
    pub bit_dominant: u32,
    /// CRC errors.
    pub crc: u32,
    /// Times the controller went bus-off.
    pub bus_off_events: u32,
    /// Times it went error-passive.
    pub passive_events: u32,
    was_off: bool,
    was_passive: bool,
}

impl BusStats {
    /// Takes one reading; returns whether LEC held an error to count (the board then writes 7 to
    /// LEC so that the next error shows as a change).
    pub fn observe(&mut self, e: &Esr) -> bool {
        if e.bus_off && !self.was_off {
            self.bus_off_events = self.bus_off_events.wrapping_add(1);
        }
        if e.passive && !self.was_passive {
            self.passive_events = self.passive_events.wrapping_add(1);
        }
        self.was_off = e.bus_off;
        self.was_passive = e.passive;
        let counter = match e.lec {
            Lec::None | Lec::Unchanged => return false,
            Lec::Stuff => &mut self.stuff,
            Lec::Form => &mut self.form,
            Lec::Ack => &mut self.ack,
            Lec::BitRecessive => &mut self.bit_recessive,
            Lec::BitDominant => &mut self.bit_dominant,
            Lec::Crc => &mut self.crc,
        };
        *counter = counter.wrapping_add(1);
        true
    }

    /// Protocol errors of every kind.
    pub fn errors(&self) -> u32 {
        self.stuff
            .wrapping_add(self.form)
            .wrapping_add(self.ack)
            .wrapping_add(self.bit_recessive)
            .wrapping_add(self.bit_dominant)
            .wrapping_add(self.crc)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_at_their_bits() {
        let e = Esr::from_bits((200 << 24) | (130 << 16) | (3 << 4) | 0b011);
        assert_eq!((e.tec, e.rec, e.lec), (130, 200, Lec::Ack));
        assert!(e.passive && e.warning && !e.bus_off);
        assert_eq!(e.state(), State::Passive);
        assert_eq!(Esr::from_bits(0b111 | (255 << 16)).state(), State::BusOff);
        assert_eq!(Esr::from_bits(0b001).state(), State::Warning);
        assert_eq!(Esr::from_bits(0).state(), State::Active);
    }

    #[test]
    fn lec_counts_once_per_error_and_transitions_once_per_entry() {
        let mut s = BusStats::default();
        // A board alone on a bus: ACK errors, passive at TEC 128, back to 7 after each.
        assert!(s.observe(&Esr::from_bits(3 << 4)));
        assert!(!s.observe(&Esr::from_bits(7 << 4)));
        assert!(s.observe(&Esr::from_bits((3 << 4) | 0b011 | (128 << 16))));
        assert!(!s.observe(&Esr::from_bits((7 << 4) | 0b011 | (128 << 16))));
        assert!(s.observe(&Esr::from_bits((6 << 4) | 0b111)));
        assert!(!s.observe(&Esr::from_bits(0b111)));
        assert!(!s.observe(&Esr::from_bits(0)));
        assert!(!s.observe(&Esr::from_bits(0b100)));
        assert_eq!((s.ack, s.crc, s.errors()), (2, 1, 3));
        assert_eq!((s.passive_events, s.bus_off_events), (1, 2));
    }
}
