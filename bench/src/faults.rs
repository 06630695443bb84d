//! Bus fault injection, seeded and deterministic.
//!
//! Faults act where the bench has control: PLANT → ECU messages on the plant's transmit path (so
//! the bus and `frames.log` carry the faulted frames), ECU → PLANT messages on the plant's receive
//! path (a real board's transmissions cannot be altered; its frames are logged as sent). Every
//! random choice comes from one xoshiro256** stream seeded by the run's seed, so the same
//! scenario and seed inject the same faults into the same frames. `PlantStep`, the lockstep clock,
//! is never faulted. Kinds (ISO 26262-6 Annex D communication faults and CANoe's disturbances):
//! drop (probability or a burst), delay, duplicate, reorder, corrupt (one bit flipped after the CRC,
//! so the receiver's E2E check must catch it), freeze (the last payload before the fault repeated,
//! with its stale counter), babble (a flood on the message's id), silence (every ECU frame lost),
//! bus_off (the plant's node off the bus in both directions), masquerade (a third node's
//! well-formed frames: right CRC, the next counter, random values) and misaddress (a payload under
//! another message's id). A fault on a PLANT message acts towards the controller; on an ECU
//! message (babble and masquerade included: they come from a third node) towards the plant.
//! Probabilities of 1 draw nothing from the stream, so adding a certain fault does not shift the
//! random choices of the others.

use dbc::messages::{Node, PlantStep};
use firmware_link::frame::{Frame, Id};

use crate::scenario::{DropMode, Fault, FaultKind};

/// xoshiro256**, seeded through splitmix64: small, fast, and the same on every platform and
/// release (unlike a library's "standard" generator).
#[derive(Clone, Debug)]
pub struct Rng([u64; 4]);

impl Rng {
    /// From a seed.
    pub fn new(seed: u64) -> Self {
        let mut z = seed;
        let mut next = || {
            z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut x = z;
            x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            x ^ (x >> 31)
        };
        Self([next(), next(), next(), next()])
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.0;
        let result = s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform().max(f64::MIN_POSITIVE);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

#[derive(Clone, Debug)]
struct Active {
    fault: Fault,
    id: Option<Id>,
    from_us: u64,
    until_us: u64,
    burst_left: u32,
    frozen: Option<Frame>,
    next_forge_us: u64,
    /// Closed before its time (Injector::close).
    changed: bool,
}

impl Active {
    fn open(&self, now_us: u64) -> bool {
        now_us >= self.from_us && now_us < self.until_us
    }
}

/// What the injector did, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct FaultCounts {
    /// Frames dropped (drop, silence, bus_off).
    pub dropped: u64,
    /// Frames delayed.
    pub delayed: u64,
    /// Frames duplicated.
    pub duplicated: u64,
    /// Frames reordered.
    pub reordered: u64,
    /// Frames corrupted.
    pub corrupted: u64,
    /// Frames replaced by a frozen copy.
    pub frozen: u64,
    /// Babble frames injected.
    pub babbled: u64,
    /// Forged (masquerading) frames injected.
    pub masqueraded: u64,
    /// Frames sent under another id.
    pub misaddressed: u64,
}

/// The injector.
#[derive(Clone, Debug)]
pub struct Injector {
    faults: Vec<Active>,
    end_us: u64,
    rng: Rng,
    held_out: Vec<(u64, Frame)>,
    held_in: Vec<(u64, Frame)>,
    reorder_out: Vec<Frame>,
    reorder_in: Vec<Frame>,
    last_seen: Vec<(Id, Frame)>,
    counts: FaultCounts,
}

/// The start of a window that a trigger has not opened yet.
const NOT_YET: u64 = u64::MAX;

fn is_plant(id: Id) -> bool {
    Node::Plant.transmits().iter().any(|m| m.id == id)
}

impl Injector {
    /// Faults of a scenario, `end_us` closing open windows. A fault that a trigger opens waits,
    /// closed, until [`Injector::open`].
    pub fn new(faults: &[Fault], seed: u64, end_us: u64) -> Self {
        let mut me = Self {
            faults: Vec::with_capacity(faults.len()),
            end_us,
            rng: Rng::new(seed ^ 0xFA17_5EED),
            held_out: Vec::new(),
            held_in: Vec::new(),
            reorder_out: Vec::new(),
            reorder_in: Vec::new(),
            last_seen: Vec::new(),
            counts: FaultCounts::default(),
        };
        for f in faults {
            let from_us = if f.start.is_some() { NOT_YET } else { (f.from_s * 1e6).round() as u64 };
            me.add(*f, from_us);
        }
        me
    }

    fn add(&mut self, f: Fault, from_us: u64) {
        let until_us = if from_us == NOT_YET { NOT_YET } else { self.until_for(&f, from_us) };
        self.faults.push(Active {
            id: f.message.map(|m| m.id),
            from_us,
            until_us,
            burst_left: match f.kind {
                FaultKind::Drop(DropMode::Burst(n)) => n,
                _ => 0,
            },
            frozen: None,
            next_forge_us: from_us,
            changed: false,
            fault: f,
        });
    }

    /// Where a window that opens at `from_us` closes: `until_s`, `for_us` after it, or the end.
    fn until_for(&self, f: &Fault, from_us: u64) -> u64 {
        let until = f.until_s.map_or(self.end_us, |u| (u * 1e6).round() as u64);
        f.for_us.map_or(until, |d| until.min(from_us.saturating_add(d))).max(from_us)
    }

    /// A fault added during the run (the Python package's `inject`), its window opening at
    /// `now_us` unless a trigger opens it; its index.
    pub fn push(&mut self, f: Fault, now_us: u64) -> usize {
        self.add(f, if f.start.is_some() { NOT_YET } else { now_us });
        self.faults.len() - 1
    }

    /// Opens fault `i`'s window at `now_us` (its trigger fired); `false` if it cannot: it was
    /// opened or cleared before, or its `until_s` has passed.
    pub fn open(&mut self, i: usize, now_us: u64) -> bool {
        let until = match self.faults.get(i) {
            Some(a) if a.from_us == NOT_YET => self.until_for(&a.fault, now_us),
            _ => return false,
        };
        if until <= now_us {
            return false;
        }
        let a = &mut self.faults[i];
        a.from_us = now_us;
        a.next_forge_us = now_us;
        a.until_us = until;
        true
    }

    /// Closes fault `i`'s window at `now_us` if it is open then (a stop trigger, or a clear at
    /// run time); `false` if it was not.
    pub fn close(&mut self, i: usize, now_us: u64) -> bool {
        match self.faults.get_mut(i) {
            Some(a) if a.open(now_us) => {
                a.until_us = now_us;
                a.changed = true;
                true
            }
            _ => false,
        }
    }

    /// Whether fault `i`'s window was closed before its time (its scenario's times are then not
    /// what happened).
    pub fn changed(&self, i: usize) -> bool {
        self.faults.get(i).is_some_and(|a| a.changed)
    }

    /// Whether any fault, the scenario's or one added during the run, takes the plant off the bus.
    pub fn any_bus_off(&self) -> bool {
        self.faults.iter().any(|a| a.fault.kind == FaultKind::BusOff)
    }

    /// How many faults there are (the scenario's, then those added during the run).
    pub fn len(&self) -> usize {
        self.faults.len()
    }

    /// No faults at all.
    pub fn is_empty(&self) -> bool {
        self.faults.is_empty()
    }

    /// Fault `i`'s window as it was (label, from, until), s, for the report; `None` for one a
    /// trigger never opened.
    pub fn window(&self, i: usize, end_us: u64) -> Option<(String, f64, f64)> {
        let a = self.faults.get(i).filter(|a| a.from_us != NOT_YET)?;
        Some((a.fault.label(), a.from_us as f64 * 1e-6, a.until_us.min(end_us).max(a.from_us) as f64 * 1e-6))
    }

    /// Counts so far.
    pub fn counts(&self) -> FaultCounts {
        self.counts
    }

    /// Start of the earliest fault that has a start, µs.
    pub fn first_fault_us(&self) -> Option<u64> {
        self.faults.iter().map(|f| f.from_us).filter(|&t| t != NOT_YET).min()
    }

    /// Each fault of the scenario, in order, and whether its window is open at `now_us`.
    pub fn windows_open(&self, now_us: u64) -> impl Iterator<Item = (&Fault, bool)> + '_ {
        self.faults.iter().map(move |a| (&a.fault, a.open(now_us)))
    }

    /// Whether any fault's window is open at `now_us`.
    pub fn any_active(&self, now_us: u64) -> bool {
        self.faults.iter().any(|f| f.open(now_us))
    }

    /// Whether the plant's node is off the bus now.
    pub fn bus_off(&self, now_us: u64) -> bool {
        self.faults.iter().any(|f| f.fault.kind == FaultKind::BusOff && f.open(now_us))
    }

    fn remember(&mut self, f: &Frame) {
        match self.last_seen.iter_mut().find(|(id, _)| *id == f.id()) {
            Some(slot) => slot.1 = *f,
            None => self.last_seen.push((f.id(), *f)),
        }
    }

    fn chance(rng: &mut Rng, p: f64) -> bool {
        p >= 1.0 || rng.uniform() < p
    }

    /// Applies the faults to one frame of its direction; results go to `out` (or are held).
    fn apply(&mut self, now_us: u64, frame: Frame, inbound: bool, out: &mut Vec<Frame>) {
        let mut f = frame;
        let mut copies = 1;
        let mut hold: Option<u64> = None;
        let mut reorder = false;
        for a in &mut self.faults {
            if !a.open(now_us) || a.id.is_some_and(|id| id != frame.id()) {
                continue;
            }
            match a.fault.kind {
                FaultKind::Silence if inbound => copies = 0,
                FaultKind::BusOff => copies = 0,
                FaultKind::Drop(DropMode::Probability(p)) => {
                    if self.rng.uniform() < p {
                        copies = 0;
                    }
                }
                FaultKind::Drop(DropMode::Burst(_)) => {
                    if a.burst_left > 0 {
                        a.burst_left -= 1;
                        copies = 0;
                    }
                }
                FaultKind::Delay { delay_us } => hold = Some(now_us + delay_us),
                FaultKind::Duplicate { probability } => {
                    if Self::chance(&mut self.rng, probability) {
                        copies = copies.max(1) * 2;
                    }
                }
                FaultKind::Reorder => reorder = true,
                FaultKind::Corrupt { probability } => {
                    let n = f.data().len();
                    if n > 0 && Self::chance(&mut self.rng, probability) {
                        let bit = (self.rng.next_u64() % (n as u64 * 8)) as usize;
                        f.data_mut()[bit / 8] ^= 1 << (bit % 8);
                        self.counts.corrupted += 1;
                    }
                }
                FaultKind::Freeze => {
                    if a.frozen.is_none() {
                        a.frozen = self.last_seen.iter().find(|(id, _)| *id == f.id()).map(|(_, fr)| *fr).or(Some(f));
                    }
                    if let Some(fr) = a.frozen {
                        f = fr;
                        self.counts.frozen += 1;
                    }
                }
                FaultKind::Misaddress { as_message } => {
                    if let Some(m) = Frame::new(as_message.id, f.data()) {
                        f = m;
                        self.counts.misaddressed += 1;
                    }
                }
                FaultKind::Silence | FaultKind::Babble { .. } | FaultKind::Masquerade => {}
            }
        }
        if copies == 0 {
            self.counts.dropped += 1;
            return;
        }
        if copies > 1 {
            self.counts.duplicated += copies as u64 - 1;
        }
        if let Some(t) = hold {
            self.counts.delayed += 1;
            let held = if inbound { &mut self.held_in } else { &mut self.held_out };
            for _ in 0..copies {
                held.push((t, f));
            }
            return;
        }
        // Reorder swaps two frames of the same message (the receiver's sequence is per message):
        // one is held until the next of its id has gone out.
        let held = if inbound { &mut self.reorder_in } else { &mut self.reorder_out };
        let prev = held.iter().position(|h| h.id() == f.id()).map(|i| held.swap_remove(i));
        if reorder && prev.is_none() {
            held.push(f);
            self.counts.reordered += 1;
            return;
        }
        for _ in 0..copies {
            out.push(f);
        }
        if let Some(prev) = prev {
            out.push(prev);
        }
    }

    /// PLANT → ECU frames of this step through the faults, plus released delayed frames and
    /// what third nodes send towards the controller (babble, masquerade on plant ids), into `out`.
    pub fn outbound(&mut self, now_us: u64, frames: &[Frame], out: &mut Vec<Frame>) {
        if self.faults.is_empty() {
            out.extend_from_slice(frames);
            return;
        }
        release(&mut self.held_out, now_us, out);
        for f in frames {
            if f.id() == PlantStep::ID {
                out.push(*f);
                continue;
            }
            let before = self.last_seen.iter().any(|(id, _)| *id == f.id());
            self.apply(now_us, *f, false, out);
            if !before || !self.freezing(now_us, f.id()) {
                self.remember(f);
            }
        }
        self.third_node(now_us, false, out);
    }

    fn freezing(&self, now_us: u64, id: Id) -> bool {
        self.faults.iter().any(|a| a.fault.kind == FaultKind::Freeze && a.id.is_none_or(|x| x == id) && a.open(now_us))
    }

    /// ECU → PLANT frames as received, through the faults, plus what third nodes send towards
    /// the plant (babble, masquerade on controller ids), into `out`.
    pub fn inbound(&mut self, now_us: u64, frames: &[Frame], out: &mut Vec<Frame>) {
        if self.faults.is_empty() {
            out.extend_from_slice(frames);
            return;
        }
        release(&mut self.held_in, now_us, out);
        for f in frames {
            let before = self.last_seen.iter().any(|(id, _)| *id == f.id());
            if is_plant(f.id()) {
                out.push(*f);
                continue;
            }
            self.apply(now_us, *f, true, out);
            if !before || !self.freezing(now_us, f.id()) {
                self.remember(f);
            }
        }
        self.third_node(now_us, true, out);
    }

    /// Babble and masquerade frames of this step, towards the plant (`inbound`) or the controller.
    fn third_node(&mut self, now_us: u64, inbound: bool, out: &mut Vec<Frame>) {
        for i in 0..self.faults.len() {
            let a = &self.faults[i];
            let Some(spec) = a.fault.message else { continue };
            if !a.open(now_us) || (Node::of(spec) == Some(Node::Ecu)) != inbound {
                continue;
            }
            let dlc = usize::from(spec.dlc);
            match a.fault.kind {
                FaultKind::Babble { rate_per_ms } => {
                    for _ in 0..rate_per_ms {
                        let bytes = self.rng.next_u64().to_le_bytes();
                        if let Some(f) = Frame::new(spec.id, &bytes[..dlc.min(8)]) {
                            out.push(f);
                            self.counts.babbled += 1;
                        }
                    }
                }
                FaultKind::Masquerade if now_us >= a.next_forge_us => {
                    // The counter the genuine sender's next frame will carry, so the forgery passes
                    // the receiver's CRC and sequence checks; the genuine frame then arrives
                    // "repeated".
                    let counter = self
                        .last_seen
                        .iter()
                        .find(|(id, _)| *id == spec.id)
                        .map_or(0, |(_, f)| dbc::e2e::next_counter(f.data().get(1).map_or(0, |b| b & 0x0F)));
                    let mut bytes = self.rng.next_u64().to_le_bytes();
                    let data = &mut bytes[..dlc.min(8)];
                    if spec.e2e {
                        dbc::e2e::protect(spec.raw_id() as u16, data, counter);
                    }
                    if let Some(f) = Frame::new(spec.id, data) {
                        out.push(f);
                        self.counts.masqueraded += 1;
                    }
                    self.faults[i].next_forge_us = now_us + u64::from(spec.cycle_time_ms.max(1)) * 1000;
                }
                _ => {}
            }
        }
    }
}

fn release(held: &mut Vec<(u64, Frame)>, now_us: u64, out: &mut Vec<Frame>) {
    let mut i = 0;
    while i < held.len() {
        if held[i].0 <= now_us {
            out.push(held.remove(i).1);
        } else {
            i += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dbc::e2e::E2eCheck;
    use dbc::messages::MESSAGES;
    use dbc::messages::{EcuBrake, EcuFast, PlantChassis, PlantFast};

    fn spec(kind: FaultKind, message: &str) -> Fault {
        Fault {
            kind,
            message: MESSAGES.iter().copied().find(|m| m.name == message),
            from_s: 0.001,
            until_s: Some(0.005),
            start: None,
            stop: None,
            for_us: None,
        }
    }

    fn fast(c: u8) -> Frame {
        let mut m = PlantFast::new();
        m.set_hall_sector_raw(1).unwrap();
        m.protect(c);
        Frame::new(PlantFast::ID, m.bytes()).unwrap()
    }

    fn run(inj: &mut Injector, steps: u8) -> Vec<(u64, Frame)> {
        let mut all = Vec::new();
        for k in 0..steps {
            let mut out = Vec::new();
            inj.outbound(u64::from(k) * 1000, &[fast(k % 15)], &mut out);
            all.extend(out.into_iter().map(|f| (u64::from(k), f)));
        }
        all
    }

    #[test]
    fn the_same_seed_gives_the_same_faults() {
        let mut s = spec(FaultKind::Drop(DropMode::Probability(0.5)), "PlantFast");
        s.until_s = None;
        let a = run(&mut Injector::new(&[s], 7, 1_000_000), 200);
        let b = run(&mut Injector::new(&[s], 7, 1_000_000), 200);
        let c = run(&mut Injector::new(&[s], 8, 1_000_000), 200);
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert!(a.len() > 80 && a.len() < 120, "about half dropped: {}", a.len());
    }

    #[test]
    fn corrupt_flips_one_bit_that_the_crc_catches() {
        let mut inj = Injector::new(&[spec(FaultKind::Corrupt { probability: 1.0 }, "PlantFast")], 1, 1_000_000);
        let out = run(&mut inj, 8);
        let bad: Vec<_> = out
            .iter()
            .filter(|(_, f)| PlantFast::from_bytes(f.data()).unwrap().check_e2e() == dbc::e2e::E2eCheck::WrongCrc)
            .collect();
        assert_eq!(bad.len(), 4, "steps 1..4 corrupted");
        assert_eq!(inj.counts().corrupted, 4);
    }

    #[test]
    fn freeze_repeats_the_last_payload_with_its_stale_counter() {
        let mut inj = Injector::new(&[spec(FaultKind::Freeze, "PlantFast")], 1, 1_000_000);
        let out = run(&mut inj, 7);
        let counters: Vec<u8> = out.iter().map(|(_, f)| f.data()[1] & 0x0F).collect();
        assert_eq!(counters, vec![0, 0, 0, 0, 0, 5, 6]);
    }

    #[test]
    fn delay_holds_frames_and_reorder_swaps_neighbours() {
        let s = spec(FaultKind::Delay { delay_us: 2500 }, "PlantFast");
        let out = run(&mut Injector::new(&[s], 1, 1_000_000), 8);
        let order: Vec<(u64, u8)> = out.iter().map(|(k, f)| (*k, f.data()[1] & 0x0F)).collect();
        // Held 2.5 ms: step 1's frame is released at step 4, step 2's at 5 (before step 5's own,
        // which is outside the window).
        assert_eq!(order[..4], [(0, 0), (4, 1), (5, 2), (5, 5)]);
        let out = run(&mut Injector::new(&[spec(FaultKind::Reorder, "PlantFast")], 1, 1_000_000), 5);
        let order: Vec<u8> = out.iter().map(|(_, f)| f.data()[1] & 0x0F).collect();
        assert_eq!(order, vec![0, 2, 1, 4, 3]);
    }

    #[test]
    fn silence_drops_controller_frames_only_and_plant_step_is_never_touched() {
        let mut s = spec(FaultKind::Silence, "*");
        s.from_s = 0.0;
        let mut inj = Injector::new(&[s], 1, 1_000_000);
        let mut out = Vec::new();
        let ecu = Frame::new(EcuFast::ID, &[0; 8]).unwrap();
        inj.inbound(1000, &[ecu, fast(0)], &mut out);
        assert_eq!(out, vec![fast(0)]);
        let mut b = spec(FaultKind::BusOff, "*");
        b.from_s = 0.0;
        let mut inj = Injector::new(&[b], 1, 1_000_000);
        let tick = firmware_link::lockstep::tick_frame(1, false, 0);
        let mut out = Vec::new();
        inj.outbound(1000, &[fast(0), tick], &mut out);
        assert_eq!(out, vec![tick]);
    }

    #[test]
    fn babble_floods_the_named_id() {
        let s = spec(FaultKind::Babble { rate_per_ms: 5 }, "PlantFast");
        let mut inj = Injector::new(&[s], 1, 1_000_000);
        let out = run(&mut inj, 6);
        assert_eq!(out.len(), 6 + 4 * 5);
        assert_eq!(inj.counts().babbled, 20);
    }

    #[test]
    fn probability_applies_to_duplicate_and_corrupt() {
        let mut d = spec(FaultKind::Duplicate { probability: 0.3 }, "PlantFast");
        d.until_s = None;
        let out = run(&mut Injector::new(&[d], 5, 1_000_000), 200);
        let extra = out.len() - 200;
        assert!((30..90).contains(&extra), "about 30 % of 199 duplicated: {extra}");
        let mut c = spec(FaultKind::Corrupt { probability: 0.0 }, "PlantFast");
        c.until_s = None;
        let mut inj = Injector::new(&[c], 5, 1_000_000);
        run(&mut inj, 50);
        assert_eq!(inj.counts().corrupted, 0, "probability 0 corrupts nothing");
    }

    #[test]
    fn masquerade_forges_frames_that_pass_the_crc_with_the_next_counter() {
        let mut s = spec(FaultKind::Masquerade, "PlantFast");
        s.until_s = None;
        let mut inj = Injector::new(&[s], 9, 1_000_000);
        let out = run(&mut inj, 4);
        // Steps 1..3: the genuine frame, then the forgery carrying the counter the next genuine
        // frame will have.
        let forged: Vec<&Frame> = out.iter().map(|(_, f)| f).skip(1).skip(1).step_by(2).collect();
        assert_eq!(inj.counts().masqueraded, 3);
        for (k, f) in forged.iter().enumerate() {
            match PlantFast::from_bytes(f.data()).unwrap().check_e2e() {
                E2eCheck::Ok { counter } => assert_eq!(counter as usize, k + 2),
                other => panic!("forgery must pass E2E: {other:?}"),
            }
        }
    }

    #[test]
    fn misaddress_sends_the_payload_under_the_other_id_where_its_crc_fails() {
        let brake = MESSAGES.iter().copied().find(|m| m.name == "EcuBrake").unwrap();
        let mut s = spec(FaultKind::Misaddress { as_message: brake }, "EcuFast");
        s.from_s = 0.0;
        let mut inj = Injector::new(&[s], 1, 1_000_000);
        let mut m = EcuFast::new();
        m.protect(3);
        let genuine = Frame::from_message(&m);
        let mut out = Vec::new();
        inj.inbound(1000, &[genuine], &mut out);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].id(), EcuBrake::ID);
        assert_eq!(out[0].data(), genuine.data());
        assert_ne!(
            dbc::e2e::check(EcuBrake::RAW_ID as u16, out[0].data()),
            dbc::e2e::check(EcuFast::RAW_ID as u16, genuine.data())
        );
    }

    #[test]
    fn babble_and_masquerade_on_controller_ids_reach_the_plant() {
        let mut s = spec(FaultKind::Babble { rate_per_ms: 2 }, "EcuBrake");
        s.from_s = 0.0;
        let mut inj = Injector::new(&[s], 1, 1_000_000);
        let mut out = Vec::new();
        inj.outbound(1000, &[fast(0)], &mut out);
        assert_eq!(out, vec![fast(0)], "nothing towards the controller");
        inj.inbound(1000, &[], &mut out);
        assert_eq!(out.len(), 3);
        assert!(out[1..].iter().all(|f| f.id() == EcuBrake::ID));
        let _ = PlantChassis::ID;
    }
}
