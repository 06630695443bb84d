//! Receive supervision, sans-IO: frames and time go in, a validity per message comes out.
//!
//! Driven by the DBC's message table: each supervised message gets a timeout of `timeout_cycles`
//! × its `GenMsgCycleTime` (10 by default, opendbc's choice), and each E2E-protected message is
//! checked for CRC and alive counter. Every frame is classified in the AUTOSAR E2E Profile 1
//! vocabulary — OK, OKSOMELOST, REPEATED, WRONGSEQUENCE, WRONGCRC — plus wrong length and invalid
//! counter; a missing message is NONEWDATA once its timeout passes. A failed frame never updates
//! the message's data. Validity is debounced: a message turns invalid after `bad_to_invalid`
//! consecutive bad frames and valid again after `good_to_valid` consecutive good ones, so one
//! corrupt frame does not drop a controller into its safe state, and one good frame does not
//! lift it out. Frames with ids outside the table are counted as unknown.

use dbc::e2e::{E2eCheck, Profile};
use dbc::spec::{MessageSpec, SendType};

/// Tuning of the supervisor.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SupervisorConfig {
    /// Timeout in cycle times.
    pub timeout_cycles: u32,
    /// Largest counter jump still counted as "some lost" rather than a wrong sequence.
    pub max_delta_counter: u8,
    /// Consecutive bad frames before a message is invalid.
    pub bad_to_invalid: u32,
    /// Consecutive good frames before it is valid again.
    pub good_to_valid: u32,
}

impl Default for SupervisorConfig {
    fn default() -> Self {
        Self { timeout_cycles: 10, max_delta_counter: 2, bad_to_invalid: 3, good_to_valid: 2 }
    }
}

/// Classification of one received frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Next counter, CRC right.
    Ok,
    /// CRC right, one or more frames missed (counter jumped by 2..=max_delta+1).
    OkSomeLost,
    /// Same counter as the last frame.
    Repeated,
    /// Counter jumped too far or went backwards.
    WrongSequence,
    /// CRC wrong.
    WrongCrc,
    /// Counter 15, which Profile 1 never sends.
    InvalidCounter,
    /// Payload length is not the DLC.
    WrongLength,
    /// No such message in the table.
    UnknownId,
}

impl Verdict {
    /// Whether the frame's data may be used.
    pub fn usable(self) -> bool {
        matches!(self, Verdict::Ok | Verdict::OkSomeLost)
    }
}

/// Validity of one message.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Validity {
    /// Not yet received.
    #[default]
    NeverReceived,
    /// Fresh and intact.
    Valid,
    /// Not received within the timeout.
    Timeout,
    /// Failing its checks.
    Invalid,
}

/// Counts by class over the supervisor's life.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ErrorCounters {
    /// Frames OK.
    pub ok: u64,
    /// Frames OK with some lost before them.
    pub ok_some_lost: u64,
    /// Frames lost, from the counter jumps.
    pub lost_frames: u64,
    /// Repeated frames.
    pub repeated: u64,
    /// Wrong sequence.
    pub wrong_sequence: u64,
    /// Wrong CRC.
    pub wrong_crc: u64,
    /// Invalid counter.
    pub invalid_counter: u64,
    /// Wrong length.
    pub wrong_length: u64,
    /// Unknown id.
    pub unknown_id: u64,
    /// Timeouts (transitions from valid into timeout).
    pub timeouts: u64,
}

impl ErrorCounters {
    /// Every frame that was not OK, plus timeouts.
    pub fn errors(&self) -> u64 {
        self.repeated
            + self.wrong_sequence
            + self.wrong_crc
            + self.invalid_counter
            + self.wrong_length
            + self.unknown_id
            + self.timeouts
    }
}

/// What a supervisor needs of a message: a generated one's [`MessageSpec`], or a bus map's
/// message of any DBC.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Supervised {
    /// Its id.
    pub id: Id,
    /// Its length in bytes (a frame of another length is unusable).
    pub dlc: u8,
    /// Its cycle time, ms; 0, or an event message, is never timed out.
    pub cycle_time_ms: u32,
    /// Whether a silence longer than the timeout counts (cyclic messages only).
    pub timed_out: bool,
    /// Its protection.
    pub e2e: Profile,
}

impl Supervised {
    /// A generated message: regen.dbc's protection (Profile 1 variant 1A, data id = the CAN id)
    /// where it is protected, timed out where it is cyclic.
    pub fn of(spec: &MessageSpec) -> Self {
        Self {
            id: spec.id,
            dlc: spec.dlc,
            cycle_time_ms: spec.cycle_time_ms,
            timed_out: spec.send_type == SendType::Cyclic && spec.cycle_time_ms > 0,
            e2e: if spec.e2e { Profile::regen(spec.raw_id() as u16) } else { Profile::None },
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct Slot {
    spec: Supervised,
    timeout_us: u64,
    last_rx_us: Option<u64>,
    last_counter: Option<u8>,
    bad_run: u32,
    good_run: u32,
    validity: Validity,
    counters: ErrorCounters,
}

/// The supervisor for a fixed set of messages.
///
/// ```
/// use firmware_link::supervision::{Supervisor, SupervisorConfig, Validity, Verdict};
/// use dbc::messages::{Node, PlantFast};
///
/// let mut sup = Supervisor::new(Node::Plant.transmits(), SupervisorConfig::default());
/// let frame = |counter| {
///     let mut m = PlantFast::new();
///     m.set_hall_sector_raw(1).unwrap();
///     m.protect(counter);
///     *m.bytes()
/// };
/// assert_eq!(sup.on_frame(0, PlantFast::ID, &frame(0)), Verdict::Ok);
/// assert_eq!(sup.on_frame(1_000, PlantFast::ID, &frame(0)), Verdict::Repeated);
/// assert_eq!(sup.on_frame(2_000, PlantFast::ID, &frame(2)), Verdict::OkSomeLost);
/// sup.poll(2_000 + 10_001); // 10 cycles of 1 ms without a frame
/// assert_eq!(sup.validity(PlantFast::ID), Validity::Timeout);
/// ```
#[derive(Clone, Debug)]
pub struct Supervisor<const N: usize = MAX_SUPERVISED> {
    cfg: SupervisorConfig,
    slots: [Option<Slot>; N],
    /// Each live slot's id with bit 31 set for an extended one: a frame finds its slot in a scan
    /// of a few words, not of the slots themselves (every frame and every validity query does).
    keys: [u32; N],
    len: usize,
    /// The sum of every slot's counters plus unknown ids, kept as frames arrive: the bench asks
    /// for it every step, so it is read, not summed.
    total: ErrorCounters,
    /// No message can time out until after this: a lower bound on every not-yet-timed-out
    /// message's deadline (a frame only moves its message's deadline later; a message leaving
    /// Timeout lowers the bound), so a poll before it has nothing to look at.
    next_deadline_us: u64,
}

/// A supervised message's place in its [`Supervisor`] (see [`Supervisor::slot_id`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SlotId(usize);

use crate::frame::{Id, id_key as key};

/// Messages one supervisor can watch: the message set's count, so that any part of it fits in a
/// fixed table (no allocation on a board).
pub const MAX_SUPERVISED: usize = dbc::messages::MESSAGE_COUNT;

impl Supervisor<MAX_SUPERVISED> {
    /// Supervises generated `messages` (typically the ones the other node sends), at most
    /// [`MAX_SUPERVISED`] of them: a message past that is not supervised, and its frames count as
    /// unknown (a subset of the message set always fits).
    pub fn new(messages: &[&'static MessageSpec], cfg: SupervisorConfig) -> Self {
        let mut table = [Supervised::of(&dbc::messages::PlantFast::SPEC); MAX_SUPERVISED];
        for (t, m) in table.iter_mut().zip(messages) {
            *t = Supervised::of(m);
        }
        Self::with(&table[..messages.len().min(MAX_SUPERVISED)], cfg)
    }
}

impl<const N: usize> Supervisor<N> {
    /// Supervises `messages`, at most `N` of them (a message past that is not supervised, and
    /// its frames count as unknown).
    pub fn with(messages: &[Supervised], cfg: SupervisorConfig) -> Self {
        let mut slots = [None; N];
        let mut keys = [u32::MAX; N];
        for ((slot, k), spec) in slots.iter_mut().zip(keys.iter_mut()).zip(messages) {
            *k = key(spec.id);
            let cycles = if spec.timed_out { u64::from(cfg.timeout_cycles.max(1)) } else { 0 };
            *slot = Some(Slot {
                spec: *spec,
                timeout_us: if spec.timed_out { u64::from(spec.cycle_time_ms) * 1000 * cycles } else { u64::MAX },
                last_rx_us: None,
                last_counter: None,
                bad_run: 0,
                good_run: 0,
                validity: Validity::NeverReceived,
                counters: ErrorCounters::default(),
            });
        }
        Self { cfg, slots, keys, len: messages.len().min(N), total: ErrorCounters::default(), next_deadline_us: 0 }
    }

    fn slot_index(&self, id: Id) -> Option<usize> {
        let k = key(id);
        self.keys[..self.len].iter().position(|&x| x == k)
    }

    /// Classifies a frame and updates the message's state. Use the frame's data only if the
    /// verdict is [`Verdict::usable`].
    pub fn on_frame(&mut self, now_us: u64, id: Id, data: &[u8]) -> Verdict {
        let Some(i) = self.slot_index(id) else {
            self.total.unknown_id += 1;
            return Verdict::UnknownId;
        };
        let cfg = self.cfg;
        let Some(s) = self.slots[i].as_mut() else {
            self.total.unknown_id += 1;
            return Verdict::UnknownId;
        };
        let mut lost = 0;
        // The counter the check found, which the next frame is judged against.
        let mut seen_counter = None;
        let verdict = if data.len() != usize::from(s.spec.dlc) {
            Verdict::WrongLength
        } else {
            match s.spec.e2e.check(data) {
                E2eCheck::WrongCrc | E2eCheck::TooShort => Verdict::WrongCrc,
                E2eCheck::NotProtected => Verdict::Ok,
                E2eCheck::InvalidCounter => Verdict::InvalidCounter,
                E2eCheck::Ok { counter } => {
                    seen_counter = Some(counter);
                    match s.last_counter {
                        None => Verdict::Ok,
                        Some(last) => {
                            let m = s.spec.e2e.counter_modulus();
                            let delta = ((u16::from(counter) + m - u16::from(last)) % m) as u8;
                            if delta == 0 {
                                Verdict::Repeated
                            } else if delta == 1 {
                                Verdict::Ok
                            } else if delta <= cfg.max_delta_counter + 1 {
                                lost = u64::from(delta - 1);
                                Verdict::OkSomeLost
                            } else {
                                Verdict::WrongSequence
                            }
                        }
                    }
                }
            }
        };
        for c in [&mut s.counters, &mut self.total] {
            c.lost_frames += lost;
            match verdict {
                Verdict::Ok => c.ok += 1,
                Verdict::OkSomeLost => c.ok_some_lost += 1,
                Verdict::Repeated => c.repeated += 1,
                Verdict::WrongSequence => c.wrong_sequence += 1,
                Verdict::WrongCrc => c.wrong_crc += 1,
                Verdict::InvalidCounter => c.invalid_counter += 1,
                Verdict::WrongLength => c.wrong_length += 1,
                Verdict::UnknownId => {}
            }
        }
        // A frame with a good CRC carries a counter the next one is judged against, even when
        // its sequence was wrong (resynchronisation, as Profile 1 does): the one the check read.
        if let Some(c) = seen_counter {
            s.last_counter = Some(c);
        }
        if verdict.usable() {
            s.last_rx_us = Some(now_us);
            s.bad_run = 0;
            s.good_run += 1;
            let was_bad = matches!(s.validity, Validity::Invalid | Validity::Timeout);
            if !was_bad || s.good_run >= cfg.good_to_valid {
                s.validity = Validity::Valid;
            }
        } else {
            s.good_run = 0;
            s.bad_run += 1;
            if s.bad_run >= cfg.bad_to_invalid && s.validity != Validity::Invalid {
                s.validity = Validity::Invalid;
            }
        }
        if s.validity != Validity::Timeout {
            self.next_deadline_us = self.next_deadline_us.min(s.last_rx_us.unwrap_or(0).saturating_add(s.timeout_us));
        }
        verdict
    }

    /// [`Self::on_frame`] for a link frame.
    pub fn on_link_frame(&mut self, now_us: u64, f: &crate::frame::Frame) -> Verdict {
        self.on_frame(now_us, f.id(), f.data())
    }

    /// Advances time: messages not received within their timeout become [`Validity::Timeout`].
    pub fn poll(&mut self, now_us: u64) {
        if now_us <= self.next_deadline_us {
            return;
        }
        let mut next = u64::MAX;
        for s in self.slots[..self.len].iter_mut().flatten() {
            if s.validity == Validity::Timeout {
                continue;
            }
            if s.timeout_us == u64::MAX {
                continue; // an event message: never timed out
            }
            let last = s.last_rx_us.unwrap_or(0);
            // A message never received counts from t = 0; only a message that was valid and then
            // went missing counts as a timeout event: a fault that keeps a message invalid and then
            // silent is one fault, counted once (as its bad frames), not again as a timeout.
            if now_us.saturating_sub(last) > s.timeout_us {
                let event = u64::from(s.validity == Validity::Valid);
                s.counters.timeouts += event;
                self.total.timeouts += event;
                s.validity = Validity::Timeout;
                s.good_run = 0;
            } else {
                next = next.min(last + s.timeout_us);
            }
        }
        self.next_deadline_us = next;
    }

    /// Validity of a message by id.
    pub fn validity(&self, id: Id) -> Validity {
        self.slot(id).map_or(Validity::NeverReceived, |s| s.validity)
    }

    /// Where a message sits in this supervisor, for [`Self::validity_at`]: a node that asks for
    /// the same messages' validity every step looks them up once.
    pub fn slot_id(&self, id: Id) -> Option<SlotId> {
        self.slot_index(id).map(SlotId)
    }

    /// Validity of the message at `slot` (from this supervisor's [`Self::slot_id`]; `None`, a
    /// message it does not supervise, is never received).
    pub fn validity_at(&self, slot: Option<SlotId>) -> Validity {
        slot.and_then(|SlotId(i)| self.slots.get(i)?.as_ref()).map_or(Validity::NeverReceived, |s| s.validity)
    }

    fn slot(&self, id: Id) -> Option<&Slot> {
        self.slot_index(id).and_then(|i| self.slots[i].as_ref())
    }

    /// Counters of one message.
    pub fn counters(&self, id: Id) -> ErrorCounters {
        self.slot(id).map_or_else(ErrorCounters::default, |s| s.counters)
    }

    /// Counters summed over all messages (unknown ids included).
    pub fn totals(&self) -> ErrorCounters {
        self.total
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dbc::e2e;
    use dbc::messages::{EcuFast, PlantFast};
    use proptest::prelude::*;

    fn plant_specs() -> Vec<&'static MessageSpec> {
        dbc::messages::Node::Plant.transmits().to_vec()
    }

    fn fast(counter: u8) -> [u8; 8] {
        let mut m = PlantFast::new();
        m.set_hall_sector_raw(1).unwrap();
        m.protect(counter);
        *m.bytes()
    }

    #[test]
    fn classifies_in_profile_1_terms() {
        let mut s = Supervisor::new(&plant_specs(), SupervisorConfig::default());
        let id = PlantFast::ID;
        assert_eq!(s.on_frame(0, id, &fast(0)), Verdict::Ok);
        assert_eq!(s.on_frame(1000, id, &fast(1)), Verdict::Ok);
        assert_eq!(s.on_frame(2000, id, &fast(1)), Verdict::Repeated);
        assert_eq!(s.on_frame(3000, id, &fast(3)), Verdict::OkSomeLost);
        assert_eq!(s.on_frame(4000, id, &fast(9)), Verdict::WrongSequence);
        assert_eq!(s.on_frame(5000, id, &fast(10)), Verdict::Ok, "resynchronised");
        assert_eq!(s.on_frame(6000, id, &fast(0)), Verdict::WrongSequence);
        let mut bad = fast(1);
        bad[4] ^= 0x10;
        assert_eq!(s.on_frame(7000, id, &bad), Verdict::WrongCrc);
        assert_eq!(s.on_frame(8000, id, &fast(1)[..7]), Verdict::WrongLength);
        assert_eq!(s.on_frame(9000, crate::frame::standard(0x7AB), &[0]), Verdict::UnknownId);
        assert_eq!(s.on_frame(9000, EcuFast::ID, &[0; 8]), Verdict::UnknownId, "not supervised here");
        let c = s.totals();
        assert_eq!((c.ok, c.repeated, c.ok_some_lost, c.lost_frames, c.wrong_sequence), (3, 1, 1, 1, 2));
        assert_eq!((c.wrong_crc, c.wrong_length, c.unknown_id), (1, 1, 2));
    }

    #[test]
    fn a_slot_id_answers_as_the_id_does() {
        let mut s = Supervisor::new(&plant_specs(), SupervisorConfig::default());
        let fast_slot = s.slot_id(PlantFast::ID);
        let chassis_slot = s.slot_id(dbc::messages::PlantChassis::ID);
        assert!(fast_slot.is_some() && fast_slot != chassis_slot);
        assert_eq!(s.slot_id(EcuFast::ID), None, "not supervised here");
        s.on_frame(0, PlantFast::ID, &fast(0));
        s.poll(150_000);
        for (id, slot) in [(PlantFast::ID, fast_slot), (dbc::messages::PlantChassis::ID, chassis_slot)] {
            assert_eq!(s.validity_at(slot), s.validity(id));
        }
        assert_eq!(s.validity_at(fast_slot), Validity::Timeout);
        assert_eq!(s.validity_at(None), Validity::NeverReceived);
    }

    #[test]
    fn counter_wraps_from_fourteen_to_zero() {
        let mut s = Supervisor::new(&plant_specs(), SupervisorConfig::default());
        assert_eq!(s.on_frame(0, PlantFast::ID, &fast(14)), Verdict::Ok);
        assert_eq!(s.on_frame(1000, PlantFast::ID, &fast(0)), Verdict::Ok);
    }

    #[test]
    fn times_out_after_ten_cycles_and_recovers_after_two_good_frames() {
        let mut s = Supervisor::new(&plant_specs(), SupervisorConfig::default());
        s.on_frame(0, PlantFast::ID, &fast(0));
        s.poll(10_000);
        assert_eq!(s.validity(PlantFast::ID), Validity::Valid, "exactly 10 ms is not yet late");
        s.poll(10_001);
        assert_eq!(s.validity(PlantFast::ID), Validity::Timeout);
        s.on_frame(11_000, PlantFast::ID, &fast(1));
        assert_eq!(s.validity(PlantFast::ID), Validity::Timeout, "one good frame is not enough");
        s.on_frame(12_000, PlantFast::ID, &fast(2));
        assert_eq!(s.validity(PlantFast::ID), Validity::Valid);
        assert_eq!(s.counters(PlantFast::ID).timeouts, 1);
    }

    #[test]
    fn a_fault_that_goes_from_invalid_to_silent_counts_once() {
        let mut s = Supervisor::new(&plant_specs(), SupervisorConfig::default());
        s.on_frame(0, PlantFast::ID, &fast(0));
        let mut bad = fast(1);
        bad[3] ^= 1;
        for t in 1..=3 {
            s.on_frame(t * 1000, PlantFast::ID, &bad);
        }
        assert_eq!(s.validity(PlantFast::ID), Validity::Invalid);
        s.poll(50_000);
        assert_eq!(s.validity(PlantFast::ID), Validity::Timeout);
        let c = s.counters(PlantFast::ID);
        assert_eq!((c.wrong_crc, c.timeouts), (3, 0), "the corrupt frames, not a second fault");
    }

    #[test]
    fn one_corrupt_frame_is_tolerated_three_make_it_invalid() {
        let mut s = Supervisor::new(&plant_specs(), SupervisorConfig::default());
        s.on_frame(0, PlantFast::ID, &fast(0));
        let mut bad = fast(1);
        bad[2] ^= 1;
        s.on_frame(1000, PlantFast::ID, &bad);
        assert_eq!(s.validity(PlantFast::ID), Validity::Valid);
        s.on_frame(2000, PlantFast::ID, &bad);
        s.on_frame(3000, PlantFast::ID, &bad);
        assert_eq!(s.validity(PlantFast::ID), Validity::Invalid);
    }

    /// Every slot's counters added up, the way `totals` once computed them on every call.
    fn summed(s: &Supervisor) -> ErrorCounters {
        let mut t = ErrorCounters { unknown_id: s.totals().unknown_id, ..ErrorCounters::default() };
        for m in plant_specs() {
            let c = s.counters(m.id);
            t.ok += c.ok;
            t.ok_some_lost += c.ok_some_lost;
            t.lost_frames += c.lost_frames;
            t.repeated += c.repeated;
            t.wrong_sequence += c.wrong_sequence;
            t.wrong_crc += c.wrong_crc;
            t.invalid_counter += c.invalid_counter;
            t.wrong_length += c.wrong_length;
            t.timeouts += c.timeouts;
        }
        t
    }

    #[test]
    fn totals_add_up_over_messages_and_count_unknown_ids() {
        let mut s = Supervisor::new(&plant_specs(), SupervisorConfig::default());
        let chassis = |counter| {
            let mut m = dbc::messages::PlantChassis::new();
            m.protect(counter);
            *m.bytes()
        };
        s.on_frame(0, PlantFast::ID, &fast(0));
        s.on_frame(0, dbc::messages::PlantChassis::ID, &chassis(0));
        s.on_frame(1000, PlantFast::ID, &fast(2));
        s.on_frame(1000, crate::frame::extended(PlantFast::RAW_ID), &fast(3));
        s.poll(200_000);
        let t = s.totals();
        assert_eq!((t.ok, t.ok_some_lost, t.lost_frames, t.unknown_id, t.timeouts), (2, 1, 1, 1, 2));
        assert_eq!(t, summed(&s));
    }

    #[derive(Clone, Debug)]
    enum Event {
        Good,
        Corrupt,
        Skip(u8),
        Repeat,
        Wait(u32),
    }

    fn event() -> impl Strategy<Value = Event> {
        prop_oneof![
            6 => Just(Event::Good),
            1 => Just(Event::Corrupt),
            1 => (1u8..14).prop_map(Event::Skip),
            1 => Just(Event::Repeat),
            1 => (1u32..30).prop_map(Event::Wait),
        ]
    }

    proptest! {
        /// The supervisor as a state machine against a simple model: validity is Valid exactly
        /// when the debounce says so and no timeout has passed; counters add up to frames seen.
        #[test]
        fn supervisor_matches_its_model(events in proptest::collection::vec(event(), 1..200)) {
            let cfg = SupervisorConfig::default();
            let mut s = Supervisor::new(&plant_specs(), cfg);
            let (mut now, mut counter, mut frames) = (0u64, 0u8, 0u64);
            let mut have_counter = false;
            let (mut good_run, mut bad_run, mut last_good) = (0u32, 0u32, None::<u64>);
            let mut model = Validity::NeverReceived;
            for e in events {
                let data = match e {
                    Event::Wait(ms) => {
                        now += u64::from(ms) * 1000;
                        s.poll(now);
                        if now - last_good.unwrap_or(0) > 10_000 && model != Validity::Timeout {
                            model = Validity::Timeout;
                            good_run = 0;
                        }
                        prop_assert_eq!(s.validity(PlantFast::ID), model);
                        continue;
                    }
                    Event::Good => { counter = e2e::next_counter(counter); fast(counter) }
                    Event::Skip(k) => { counter = (counter + k) % 15; fast(counter) }
                    Event::Repeat => fast(counter),
                    Event::Corrupt => { let mut d = fast(e2e::next_counter(counter)); d[5] ^= 0x40; d }
                };
                now += 1000;
                frames += 1;
                let v = s.on_frame(now, PlantFast::ID, &data);
                if v.usable() {
                    last_good = Some(now);
                    bad_run = 0;
                    good_run += 1;
                    if !matches!(model, Validity::Invalid | Validity::Timeout) || good_run >= cfg.good_to_valid {
                        model = Validity::Valid;
                    }
                } else {
                    good_run = 0;
                    bad_run += 1;
                    if bad_run >= cfg.bad_to_invalid { model = Validity::Invalid; }
                }
                prop_assert_eq!(s.validity(PlantFast::ID), model);
                match e {
                    Event::Corrupt => prop_assert_eq!(v, Verdict::WrongCrc),
                    Event::Skip(k) if have_counter => {
                        let want = match k { 1 => Verdict::Ok, 2 | 3 => Verdict::OkSomeLost, _ => Verdict::WrongSequence };
                        prop_assert_eq!(v, want);
                    }
                    Event::Repeat if have_counter => prop_assert_eq!(v, Verdict::Repeated),
                    Event::Good if have_counter => prop_assert_eq!(v, Verdict::Ok),
                    _ => {}
                }
                if !matches!(e, Event::Corrupt) { have_counter = true; }
            }
            prop_assert_eq!(s.totals(), summed(&s), "the running totals are the slots' sum");
            let c = s.counters(PlantFast::ID);
            prop_assert_eq!(c.ok + c.ok_some_lost + c.repeated + c.wrong_sequence + c.wrong_crc + c.invalid_counter + c.wrong_length, frames);
        }
    }
}
