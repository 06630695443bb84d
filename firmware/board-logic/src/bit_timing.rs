//! CAN bit timing of a bxCAN-style controller and the oscillator tolerance it gives.
//!
//! A bit is N time quanta: one of synchronisation, TS1 (propagation + phase segment 1) and TS2
//! (phase segment 2); the bit is sampled at the end of TS1. The controller resynchronises on
//! recessive-to-dominant edges by up to SJW quanta. ISO 11898-1 bounds the oscillator deviation
//! df each node may have from nominal by two conditions (Bosch, "CAN bit timing requirements";
//! the formula in docs/firmware.md):
//!
//! - resynchronisation, over the 10 bits between two edges: df ≤ SJW / (20·N);
//! - sampling the right bit after the longest run of an error frame (13 bits):
//!   df ≤ min(PS1, PS2) / (2·(13·N − PS2)).
//!
//! The bxCAN has no separate propagation segment: TS1 is the propagation time plus PS1. The
//! tolerance here takes `prop` quanta of TS1 as the propagation segment (the bus's round-trip
//! delay), the rest as PS1.

/// One bit timing, in time quanta of `brp` clock periods.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BitTiming {
    /// The CAN peripheral's clock (the STM32's APB1), Hz.
    pub clock_hz: u32,
    /// Baud rate prescaler: clock periods per time quantum (1..=1024).
    pub brp: u32,
    /// Time segment 1 (propagation + phase segment 1), quanta (1..=16).
    pub ts1: u32,
    /// Time segment 2 (phase segment 2), quanta (1..=8).
    pub ts2: u32,
    /// Resynchronisation jump width, quanta (1..=4, at most TS2).
    pub sjw: u32,
}

impl BitTiming {
    /// Quanta per bit, N.
    pub const fn quanta(&self) -> u32 {
        1 + self.ts1 + self.ts2
    }

    /// The bit rate, bit/s (rounded down).
    pub const fn bitrate(&self) -> u32 {
        self.clock_hz / (self.brp * self.quanta())
    }

    /// Whether the clock divides into exactly [`Self::bitrate`] bits a second.
    pub const fn is_exact(&self) -> bool {
        self.clock_hz.is_multiple_of(self.brp * self.quanta())
    }

    /// One time quantum, ns (rounded down).
    pub const fn quantum_ns(&self) -> u32 {
        (self.brp as u64 * 1_000_000_000 / self.clock_hz as u64) as u32
    }

    /// Sample point, per mille of the bit, rounded down (as Linux reports it).
    pub const fn sample_point_permille(&self) -> u32 {
        1000 * (1 + self.ts1) / self.quanta()
    }

    /// Whether the fields fit a bxCAN's bit timing register (RM0390 CAN_BTR) and SJW ≤ TS2.
    pub const fn fits_bxcan(&self) -> bool {
        self.brp >= 1
            && self.brp <= 1024
            && self.ts1 >= 1
            && self.ts1 <= 16
            && self.ts2 >= 1
            && self.ts2 <= 8
            && self.sjw >= 1
            && self.sjw <= 4
            && self.sjw <= self.ts2
    }

    /// CAN_BTR's value: SJW, TS2, TS1 and BRP, each minus one, at bits 24, 20, 16 and 0 (normal
    /// mode: no loop-back, not silent).
    pub const fn btr(&self) -> u32 {
        ((self.sjw - 1) << 24) | ((self.ts2 - 1) << 20) | ((self.ts1 - 1) << 16) | (self.brp - 1)
    }

    /// The resynchronisation condition, df ≤ SJW / (20·N), in ppm (rounded down).
    pub const fn resync_tolerance_ppm(&self) -> u32 {
        (self.sjw as u64 * 1_000_000 / (20 * self.quanta() as u64)) as u32
    }

    /// The sampling condition, df ≤ min(PS1, PS2) / (2·(13·N − PS2)), in ppm (rounded down), with
    /// `prop` quanta of TS1 taken by the propagation segment.
    pub const fn sampling_tolerance_ppm(&self, prop: u32) -> u32 {
        let ps1 = self.ts1.saturating_sub(prop);
        let ps = if ps1 < self.ts2 { ps1 } else { self.ts2 };
        (ps as u64 * 1_000_000 / (2 * (13 * self.quanta() as u64 - self.ts2 as u64))) as u32
    }

    /// The oscillator tolerance: the smaller of the two conditions, ppm.
    pub const fn tolerance_ppm(&self, prop: u32) -> u32 {
        let a = self.resync_tolerance_ppm();
        let b = self.sampling_tolerance_ppm(prop);
        if a < b { a } else { b }
    }

    /// The largest propagation segment that leaves PS1 ≥ PS2 (so that PS2 sets the sampling
    /// condition), quanta.
    pub const fn prop_budget(&self) -> u32 {
        self.ts1.saturating_sub(self.ts2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The timing this crate replaced (42 MHz, prescaler 3, TS1 11, TS2 2, SJW 1).
    const OLD: BitTiming = BitTiming { clock_hz: 42_000_000, brp: 3, ts1: 11, ts2: 2, sjw: 1 };
    /// The NUCLEO's timing now.
    const NEW: BitTiming = BitTiming { clock_hz: 42_000_000, brp: 2, ts1: 15, ts2: 5, sjw: 4 };
    /// What Linux 6.1 chooses for a 48 MHz bxCAN-like adapter (gs_usb / candleLight) at 1 Mbit/s:
    /// prescaler 3, 16 quanta, prop 5 + PS1 6, PS2 4, SJW 1 (docs/firmware.md).
    const GS_USB: BitTiming = BitTiming { clock_hz: 48_000_000, brp: 3, ts1: 11, ts2: 4, sjw: 1 };

    #[test]
    fn the_old_timing_tolerated_0_36_percent_as_the_issue_says() {
        assert_eq!((OLD.quanta(), OLD.bitrate(), OLD.sample_point_permille()), (14, 1_000_000, 857));
        // SJW 1 / (20 × 14) = 0.357 %; min(PS1, 2) / (2 × (182 − 2)) = 0.556 %.
        assert_eq!(OLD.resync_tolerance_ppm(), 3571);
        assert_eq!(OLD.sampling_tolerance_ppm(0), 5555);
        assert_eq!(OLD.tolerance_ppm(0), 3571);
    }

    #[test]
    fn the_new_timing_tolerates_0_93_percent() {
        assert!(NEW.fits_bxcan() && NEW.is_exact());
        assert_eq!((NEW.quanta(), NEW.bitrate(), NEW.sample_point_permille()), (21, 1_000_000, 761));
        assert_eq!(NEW.quantum_ns(), 47);
        // 4 / 420 = 0.952 %; 5 / (2 × (273 − 5)) = 0.933 %.
        assert_eq!(NEW.resync_tolerance_ppm(), 9523);
        assert_eq!(NEW.sampling_tolerance_ppm(NEW.prop_budget()), 9328);
        assert_eq!(NEW.tolerance_ppm(10), 9328);
        // A longer propagation segment eats into PS1 and then PS1 sets the condition.
        assert!(NEW.tolerance_ppm(12) < NEW.tolerance_ppm(10));
        assert_eq!(NEW.prop_budget(), 10);
    }

    #[test]
    fn the_adapter_end_with_linux_defaults_and_with_sjw_4() {
        assert!(GS_USB.is_exact());
        assert_eq!((GS_USB.quanta(), GS_USB.sample_point_permille()), (16, 750));
        // SJW 1: 1 / 320 = 0.3125 %, the weaker condition; `sjw 4`: min(1.25 %, 4 / 408 = 0.98 %).
        assert_eq!(GS_USB.tolerance_ppm(5), 3125);
        assert_eq!(BitTiming { sjw: 4, ..GS_USB }.tolerance_ppm(5), 9803);
    }

    #[test]
    fn btr_fields_are_minus_one_at_their_offsets() {
        // RM0390 CAN_BTR: SJW[1:0] 25:24, TS2[2:0] 22:20, TS1[3:0] 19:16, BRP[9:0] 9:0.
        assert_eq!(NEW.btr(), (3 << 24) | (4 << 20) | (14 << 16) | 1);
        assert_eq!(OLD.btr(), (10 << 16) | (1 << 20) | 2);
        assert!(!BitTiming { sjw: 5, ..NEW }.fits_bxcan());
        assert!(!BitTiming { ts2: 9, sjw: 4, ..NEW }.fits_bxcan());
        assert!(!BitTiming { sjw: 3, ts2: 2, ..NEW }.fits_bxcan());
    }
}
