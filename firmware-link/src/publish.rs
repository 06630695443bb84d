//! A message's sending side, once for every sender: its alive counter and, for a cyclic message,
//! its schedule on the cycle's grid from the DBC's phase (`GenMsgCycleTime`,
//! `GenMsgStartDelayTime`). The plant's adapter and the controller node both publish through it,
//! so the rule that a 10 ms message at 4 ms steps goes out every 8 or 12 ms (never every 12) is
//! written once.

use dbc::message::Message;
use dbc::spec::{MessageSpec, SendType};

use crate::frame::Frame;

/// One message's counter and schedule.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Publisher {
    cycle_us: u64,
    next_due_us: u64,
    counter: u8,
    /// The largest alive counter of the message's profile, for [`Publisher::frame_of`] (known
    /// once, not asked of the profile on every frame).
    counter_max: u8,
}

impl Publisher {
    /// For a message as its DBC entry describes it: first due at its phase, then every cycle.
    /// A message that is not plainly cyclic (an event, or cyclic only while its sender is in a
    /// state the publisher does not know) is never due; it is sent through [`Publisher::frame`]
    /// when its sender decides.
    pub const fn of(spec: &MessageSpec) -> Self {
        let cycle_ms = match spec.send_type {
            SendType::Cyclic => spec.cycle_time_ms,
            _ => 0,
        };
        Self::cyclic(cycle_ms, spec.start_delay_ms)
    }

    /// For a message known at run time (a bus map's): cyclic every `cycle_ms` from its phase
    /// `start_delay_ms`, or never due when `cycle_ms` is 0.
    pub const fn cyclic(cycle_ms: u32, start_delay_ms: u32) -> Self {
        Self {
            cycle_us: cycle_ms as u64 * 1000,
            next_due_us: start_delay_ms as u64 * 1000,
            counter: 0,
            counter_max: dbc::e2e::COUNTER_MAX,
        }
    }

    /// The same publisher for frames protected by `profile` through [`Publisher::frame_of`]: its
    /// counter runs as that profile counts.
    pub const fn counting(mut self, profile: &dbc::e2e::Profile) -> Self {
        self.counter_max = profile.counter_max();
        self
    }

    /// The frame of a payload built at run time, protected by `profile` with this message's next
    /// alive counter (the counter runs as the profile given to [`Publisher::counting`] counts).
    /// `None` past 8 bytes.
    #[inline]
    pub fn frame_of(&mut self, id: crate::frame::Id, payload: &mut [u8], profile: &dbc::e2e::Profile) -> Option<Frame> {
        profile.protect(payload, self.counter);
        self.counter = if self.counter >= self.counter_max { 0 } else { self.counter + 1 };
        Frame::new(id, payload)
    }

    /// Whether the message is due at `now_us`; if so, the next time moves one cycle on the grid
    /// (after a gap the grid restarts from now rather than bursting to catch up).
    #[inline]
    pub fn due(&mut self, now_us: u64) -> bool {
        if self.cycle_us == 0 || now_us < self.next_due_us {
            return false;
        }
        let next = self.next_due_us + self.cycle_us;
        self.next_due_us = if next > now_us { next } else { now_us + self.cycle_us };
        true
    }

    /// The frame of `m`, protected with this message's next alive counter.
    #[inline]
    pub fn frame<M: Message>(&mut self, mut m: M) -> Frame {
        m.protect_with(self.counter);
        self.counter = dbc::e2e::next_counter(self.counter);
        Frame::from_message(&m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dbc::messages::{PlantBattery, PlantStatus, PlantStep};

    #[test]
    fn a_cyclic_message_keeps_its_grid_at_steps_that_do_not_divide_its_cycle() {
        // PlantBattery: 10 ms, phase 4 ms; steps of 4 ms.
        let mut p = Publisher::of(&PlantBattery::SPEC);
        let sent: Vec<u64> = (0..20).map(|k| k * 4000).filter(|&t| p.due(t)).collect();
        assert_eq!(sent, [4_000, 16_000, 24_000, 36_000, 44_000, 56_000, 64_000, 76_000]);
    }

    #[test]
    fn after_a_gap_the_grid_restarts_from_now() {
        let mut p = Publisher::of(&PlantStatus::SPEC); // 100 ms, phase 8 ms
        assert!(p.due(8_000));
        assert!(p.due(1_000_000)); // 892 ms late: once, not nine times
        assert!(!p.due(1_050_000));
        assert!(p.due(1_100_000));
    }

    #[test]
    fn an_event_message_is_never_due_and_its_counter_runs_per_frame() {
        let mut p = Publisher::of(&PlantStep::SPEC); // GenMsgSendType Event, cycle 1 ms
        assert!((0..100).all(|k| !p.due(k * 1000)));
        let counters: Vec<u8> = (0..16).map(|_| p.frame(PlantStep::new()).data()[1] & 0x0F).collect();
        assert_eq!(counters, [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 0]);
    }
}
