//! The plant's adapter: the one place that knows both plant quantities and CAN signals.
//!
//! Outbound, it turns the plant's sensors, the driver's pedals and the run state into the DBC's
//! PLANT → ECU frames, each on its cycle time with its own alive counter and CRC. What goes where
//! is a bus map's (crate::busmap): regen.dbc's own, `dbc/regen.map.toml`, by default. The map is
//! resolved once into a table of messages and signals, each signal with its layout, its range and
//! its conversion from the sensor's unit (×1 where the units agree, as everywhere in regen.dbc),
//! so a step's encoding is a loop over the due messages' rows. Inbound, it runs
//! the ECU → PLANT frames through a receive supervisor and maps the last valid commands onto an
//! [`Actuation`]. When the controller's commands are stale or invalid (the controller is silent,
//! killed, or its frames are corrupt), the plant falls back to its safe state: inverter off and the
//! friction brakes following the pedal on the ideal split, as a hydraulic backup would.

use crate::plan::Mode;
use dbc::e2e::Profile;
use dbc::messages::{self, EcuBrake, EcuFast, EcuFastMode, EcuStatus};
use dbc::spec::Layout;
use firmware_link::frame::{Frame, Id};
use firmware_link::publish::Publisher;
use firmware_link::supervision::{ErrorCounters, SlotId, Supervisor, SupervisorConfig, Validity};
use plant::cycles::ideal_split_n;
use plant::driver::Pedals;
use plant::{Actuation, MotorMode, PlantParams, Sensors};

/// What the plant publishes about the run (PlantStatus.RunState; the DBC's Init and Aborted are
/// never sent: the plant publishes only while it steps, and a run that aborts stops publishing).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RunState {
    /// Running.
    Running,
    /// The last step.
    Finished,
}

/// The controller's state as its heartbeat reports it: the DBC's value table (one source).
pub use dbc::messages::EcuStatusControllerState as ControllerState;
/// The controller's fault bits (EcuStatus.FaultBits), named by the DBC's `BitNames`.
pub use dbc::messages::EcuStatusFaultBits as FaultBits;

/// The controller saw a link problem: its inputs are stale or invalid.
pub fn link_fault(bits: FaultBits) -> bool {
    bits.contains(FaultBits::INPUTS_STALE) || bits.contains(FaultBits::INPUTS_INVALID)
}

/// The controller's status as last received.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerReport {
    /// State (Init until heard; a raw value outside the table is taken as Fault).
    pub state: ControllerState,
    /// Fault bits.
    pub faults: FaultBits,
    /// Fuzzy ratio.
    pub fuzzy_ratio: f64,
    /// Regen current command, A (from EcuFast).
    pub regen_current_cmd_a: f64,
    /// Whether an EcuStatus has been received at all (the heartbeat).
    pub heard: bool,
    state_raw: u8,
    fault_raw: u8,
    strategy_raw: u8,
    can_bus_raw: u8,
}

impl Default for ControllerReport {
    fn default() -> Self {
        Self {
            state: ControllerState::Init,
            faults: FaultBits::EMPTY,
            fuzzy_ratio: 0.0,
            regen_current_cmd_a: 0.0,
            heard: false,
            state_raw: 0,
            fault_raw: 0,
            strategy_raw: 0,
            can_bus_raw: 0,
        }
    }
}

impl ControllerReport {
    /// EcuStatus.Strategy as last heard (0 Paper, 1 FrictionOnly, 2 ConstantCurrent, 3
    /// LimitsOnly, 4 External: a controller with a law of its own), `None` before the heartbeat.
    pub fn strategy_raw(&self) -> Option<u8> {
        self.heard.then_some(self.strategy_raw)
    }

    /// The controller reports its safe state.
    pub fn safe_state(&self) -> bool {
        self.heard && self.state == ControllerState::SafeState
    }

    /// The DBC's raw ControllerState (for signals.csv).
    pub fn state_code(&self) -> u8 {
        self.state_raw
    }

    /// The DBC's raw FaultBits (for signals.csv).
    pub fn fault_code(&self) -> u8 {
        self.fault_raw
    }

    /// EcuStatus.CanBusState: 0 error-active, 1 warning, 2 error-passive, 3 bus-off.
    pub fn can_bus_code(&self) -> u8 {
        self.can_bus_raw
    }
}

/// The plant-side adapter.
#[derive(Debug)]
pub struct PlantAdapter {
    /// The messages the plant sends, in id order, each with its rows of `tx_signals`.
    tx: Vec<TxMessage>,
    tx_signals: Vec<TxSignal>,
    tick_counter: u8,
    supervisor: Supervisor,
    /// EcuFast, EcuBrake and EcuStatus in the supervisor (their validity decides every step's
    /// actuation), looked up once.
    command_slots: [Option<SlotId>; 3],
    fast: Option<EcuFast>,
    brake: Option<EcuBrake>,
    report: ControllerReport,
    safe: bool,
    safe_since_us: Option<u64>,
    encode_saturated: u64,
    mode: Mode,
    controlled: bool,
    last_fast_us: Option<u64>,
    version_ok: bool,
    peer_major: u8,
}

/// One message the adapter sends: its schedule and counter, its protection, its rows.
#[derive(Debug)]
struct TxMessage {
    id: Id,
    dlc: usize,
    publisher: Publisher,
    profile: Profile,
    rows: std::ops::Range<usize>,
}

/// One signal the adapter writes, resolved from the map: physical = source × `k` + `c`, clamped
/// into the DBC's range and rounded into the signal's bits as the generated codec does.
#[derive(Clone, Copy, Debug)]
struct TxSignal {
    layout: Layout,
    min: f64,
    max: f64,
    raw_min: i64,
    raw_max: i64,
    k: f64,
    c: f64,
    source: Source,
    /// Where the raw value goes in the frame as a 64-bit word: its mask and shift, in the
    /// little-endian word (Intel) or the big-endian one (Motorola), as `dbc::bits` computes them.
    mask: u64,
    shift: u32,
    big_endian: bool,
}

impl TxSignal {
    /// The raw value of a reading, as the generated saturating setters encode: NaN is refused
    /// (`None`, counted), the rest clamped into the carried range (counted when it had to be) and
    /// rounded half away from zero.
    #[inline]
    fn encode(&self, reading: f64, saturated: &mut u64) -> Option<i64> {
        if reading.is_nan() {
            *saturated += 1;
            return None;
        }
        let phys = reading * self.k + self.c;
        if phys < self.min || phys > self.max {
            *saturated += 1;
        }
        Some(dbc::codec::round(self.layout.raw_of(phys.clamp(self.min, self.max))).clamp(self.raw_min, self.raw_max))
    }
}

/// Where a row's value comes from.
#[derive(Clone, Copy, Debug)]
enum Source {
    /// A sensor or pedal reading, in its own unit.
    Plant(fn(&Sensors, &Pedals) -> f64),
    /// Simulated time, s.
    Time,
    /// The body's speed, m/s.
    Speed,
    /// A fixed value (the bench's message-set version).
    Fixed(f64),
    /// A state of the bench's, written as the raw value the map gives it: `[when false, when true]`.
    State(StateOf, [i64; 2]),
}

/// The bench's states a map can put on the bus.
#[derive(Clone, Copy, Debug)]
enum StateOf {
    /// The plant ignores the controller (true: "safe").
    SafeState,
    /// The last step (true: "finished").
    Finished,
    /// Lockstep (true: "lockstep").
    Lockstep,
}

/// The adapter's table for the messages a map sends, `Err` naming a quantity the adapter cannot
/// produce.
fn tx_table(map: &crate::busmap::BusMap) -> Result<(Vec<TxMessage>, Vec<TxSignal>), String> {
    use crate::busmap::Bridge;
    let mut messages = Vec::new();
    let mut rows = Vec::new();
    let mut names: Vec<&str> = map.send.iter().map(|r| r.message.as_str()).collect();
    names.dedup();
    for name in names {
        let Some(m) = map.dbc.message_by_name(name) else { continue };
        let (Some(id), true) = (m.can_id(), m.size <= 8) else {
            return Err(format!("{name}: not a classical CAN frame"));
        };
        let first = rows.len();
        for r in map.send.iter().filter(|r| r.message == name) {
            let Some(sig) = m.signal(&r.signal) else { continue };
            let state = |on: &str, off: &str| -> [i64; 2] {
                let raw = |n: &str| r.states.iter().find(|(s, _)| s == n).map_or(0, |(_, v)| *v);
                [raw(off), raw(on)]
            };
            let (source, k, c) = match r.quantity.name {
                "plant_safe_state" => (Source::State(StateOf::SafeState, state("safe", "obeying")), 1.0, 0.0),
                "run_state" => (Source::State(StateOf::Finished, state("finished", "running")), 1.0, 0.0),
                "plant_mode" => (Source::State(StateOf::Lockstep, state("lockstep", "realtime")), 1.0, 0.0),
                "message_set_major" => (Source::Fixed(f64::from(messages::MESSAGE_SET_VERSION.0)), 1.0, 0.0),
                "message_set_minor" => (Source::Fixed(f64::from(messages::MESSAGE_SET_VERSION.1)), 1.0, 0.0),
                "sim_time" => {
                    let (k, c) = linear(1.0, 0.0, r);
                    (Source::Time, k, c)
                }
                "vehicle_speed" => {
                    let (k, c) = linear(1.0, 0.0, r);
                    (Source::Speed, k, c)
                }
                q => {
                    let Some((unit, get)) = crate::busmap::quantity::native(q) else {
                        return Err(format!("{}.{}: the adapter has no source for {q}", r.message, r.signal));
                    };
                    let bridged = match r.bridge {
                        Bridge::None => 1.0,
                        Bridge::WheelRadius(m) => m,
                        Bridge::TorquePerBar(_) => return Err(format!("{q}: a pressure is a command, not a reading")),
                    };
                    let (k, c) = linear(unit.scale * bridged, unit.offset * bridged, r);
                    (Source::Plant(get), k, c)
                }
            };
            let l = sig.layout;
            let (min, max) = crate::busmap::carried_range(sig);
            let Some(shift) = l.word_shift() else {
                return Err(format!("{}.{}: leaves the frame", r.message, r.signal));
            };
            rows.push(TxSignal {
                mask: if l.len >= 64 { u64::MAX } else { (1u64 << l.len) - 1 },
                shift,
                big_endian: l.byte_order == dbc::spec::ByteOrder::BigEndian,
                layout: l,
                min,
                max,
                raw_min: l.raw_min().max(i128::from(i64::MIN)) as i64,
                raw_max: l.raw_max().min(i128::from(i64::MAX)) as i64,
                k,
                c,
                source,
            });
        }
        let cycle = map.cycle_ms.get(name).copied().unwrap_or(0);
        let cyclic = matches!(m.send_type, dbc::spec::SendType::Cyclic) || map.cycle_set.iter().any(|n| n == name);
        messages.push(TxMessage {
            id,
            dlc: m.size,
            publisher: Publisher::cyclic(if cyclic { cycle } else { 0 }, m.start_delay_ms),
            profile: map.protection.get(name).copied().unwrap_or(Profile::None),
            rows: first..rows.len(),
        });
    }
    messages.sort_by_key(|m| m.id);
    Ok((messages, rows))
}

/// `(k, c)` of physical = reading × k + c for a reading in a unit of `scale` and `offset` (plant
/// = reading × scale + offset), the rule's signal unit and its sign. Where the units agree this is
/// exactly (1, 0).
fn linear(scale: f64, offset: f64, r: &crate::busmap::Rule) -> (f64, f64) {
    (r.sign * (scale / r.unit.scale), r.sign * ((offset - r.unit.offset) / r.unit.scale))
}

impl PlantAdapter {
    /// A new adapter for regen.dbc; the mode goes into PlantStatus.
    pub fn new(mode: Mode) -> Self {
        match Self::with_map(crate::busmap::regen(), mode) {
            Ok(a) => a,
            // bench/tests/busmap.rs builds this table and compares its frames with regen.dbc's.
            Err(e) => unreachable!("regen.dbc's map has a source for every quantity: {e}"),
        }
    }

    /// An adapter that sends what `map` maps (its commands are still regen.dbc's: the inbound
    /// side is not table driven yet); `Err` names a quantity it has no source for.
    pub fn with_map(map: &crate::busmap::BusMap, mode: Mode) -> Result<Self, String> {
        let (tx, tx_signals) = tx_table(map)?;
        let supervisor = Supervisor::new(messages::Node::Ecu.transmits(), SupervisorConfig::default());
        Ok(Self {
            tx,
            tx_signals,
            tick_counter: 0,
            command_slots: [EcuFast::ID, EcuBrake::ID, EcuStatus::ID].map(|id| supervisor.slot_id(id)),
            supervisor,
            fast: None,
            brake: None,
            report: ControllerReport::default(),
            // The plant starts in its safe state: it obeys no command before EcuFast, EcuBrake
            // and the heartbeat are all valid, and step 0's PlantStatus says so.
            safe: true,
            safe_since_us: None,
            encode_saturated: 0,
            mode,
            controlled: false,
            last_fast_us: None,
            version_ok: true,
            peer_major: messages::MESSAGE_SET_VERSION.0,
        })
    }

    /// PLANT → ECU frames due at `now_us`, appended to `out` in id order; `speed_mps` is the
    /// body's speed (a map may send it, as an ESC does).
    pub fn outbound(
        &mut self,
        now_us: u64,
        s: &Sensors,
        pedals: &Pedals,
        speed_mps: f64,
        run: RunState,
        out: &mut Vec<Frame>,
    ) {
        // Each on its cycle's grid, not from the step that sent it (firmware_link::publish).
        let states = [self.safe, run == RunState::Finished, self.mode.is_lockstep()];
        let time_s = now_us as f64 * 1e-6;
        for m in &mut self.tx {
            if !m.publisher.due(now_us) {
                continue;
            }
            // The frame as two 64-bit words, Intel signals in the little-endian one and Motorola
            // in the big-endian one (a signal's bits are its own: DBCs are checked for overlap).
            let (mut le, mut be) = (0u64, 0u64);
            for row in &self.tx_signals[m.rows.clone()] {
                let raw = match row.source {
                    Source::State(which, raws) => Some(raws[usize::from(states[which as usize])]),
                    Source::Plant(get) => row.encode(get(s, pedals), &mut self.encode_saturated),
                    Source::Time => row.encode(time_s, &mut self.encode_saturated),
                    Source::Speed => row.encode(speed_mps, &mut self.encode_saturated),
                    Source::Fixed(v) => row.encode(v, &mut self.encode_saturated),
                };
                let Some(raw) = raw else { continue };
                let bits = (raw as u64 & row.mask) << row.shift;
                if row.big_endian {
                    be |= bits;
                } else {
                    le |= bits;
                }
            }
            let mut buf = le.to_le_bytes();
            for (b, x) in buf.iter_mut().zip(be.to_be_bytes()) {
                *b |= x;
            }
            if let Some(f) = m.publisher.frame_of(m.id, &mut buf[..m.dlc], &m.profile) {
                out.push(f);
            }
        }
    }

    /// The lockstep tick of step `k` (PlantStep, with its own alive counter and CRC).
    pub fn tick(&mut self, k: u32, last: bool) -> Frame {
        let f = firmware_link::lockstep::tick_frame(k, last, self.tick_counter);
        self.tick_counter = dbc::e2e::next_counter(self.tick_counter);
        f
    }

    /// Takes one ECU → PLANT frame (after receive-side faults).
    pub fn inbound(&mut self, now_us: u64, f: &Frame) {
        if !self.supervisor.on_link_frame(now_us, f).usable() {
            return;
        }
        match f.id() {
            EcuFast::ID => {
                if let Ok(m) = EcuFast::from_bytes(f.data()) {
                    self.report.regen_current_cmd_a = m.regen_current_cmd_a();
                    self.last_fast_us = Some(now_us);
                    self.fast = Some(m);
                }
            }
            EcuBrake::ID => self.brake = EcuBrake::from_bytes(f.data()).ok(),
            EcuStatus::ID => {
                if let Ok(m) = EcuStatus::from_bytes(f.data()) {
                    let bits = m.fault_bits_raw();
                    self.report = ControllerReport {
                        state: m.controller_state().unwrap_or(ControllerState::Fault),
                        faults: m.fault_bits_named(),
                        fuzzy_ratio: m.fuzzy_ratio(),
                        regen_current_cmd_a: self.report.regen_current_cmd_a,
                        heard: true,
                        state_raw: m.controller_state_raw(),
                        fault_raw: bits,
                        strategy_raw: m.strategy_raw(),
                        can_bus_raw: m.can_bus_state_raw(),
                    };
                    self.version_ok = m.msg_set_major_raw() == messages::MESSAGE_SET_VERSION.0;
                    self.peer_major = m.msg_set_major_raw();
                }
            }
            _ => {}
        }
    }

    /// The actuation for the next plant step: the controller's last valid commands, or the safe
    /// state if they are not valid now.
    pub fn actuation(&mut self, now_us: u64, pedals: &Pedals, p: &PlantParams) -> Actuation {
        self.supervisor.poll(now_us);
        let ok = |v: Validity| v == Validity::Valid;
        // The heartbeat is supervised like the commands: once heard, a frozen (repeated counter)
        // or lost EcuStatus means the controller cannot vouch for its commands.
        let [fast, brake, heartbeat] = self.command_slots.map(|i| self.supervisor.validity_at(i));
        // Every command message, the heartbeat included, must be valid (message set 2.0: a
        // controller sends all three on its first step, so there is no start-up exemption).
        let valid = ok(fast) && ok(brake) && ok(heartbeat);
        match (valid, self.fast, self.brake) {
            (true, Some(f), Some(b)) => {
                self.safe = false;
                self.controlled = true;
                Actuation {
                    mode: match f.mode() {
                        Ok(EcuFastMode::Drive) => MotorMode::Drive,
                        Ok(EcuFastMode::Regen) => MotorMode::Regen,
                        _ => MotorMode::Off,
                    },
                    boost_duty: f.boost_duty(),
                    drive_torque_nm: f.drive_torque_req_nm(),
                    friction_torque_front_nm: b.friction_torque_front_nm(),
                    friction_torque_rear_nm: b.friction_torque_rear_nm(),
                }
            }
            _ => {
                // Before the controller has ever been heard this is the start-up state, not a fault.
                if !self.safe && self.controlled {
                    self.safe_since_us = Some(now_us);
                }
                self.safe = true;
                let z = pedals.brake_pct / 100.0;
                let (f, r) = ideal_split_n(&p.vehicle, z);
                let radius = p.vehicle.wheel_radius_m;
                Actuation {
                    mode: MotorMode::Off,
                    friction_torque_front_nm: f * radius,
                    friction_torque_rear_nm: r * radius,
                    ..Actuation::default()
                }
            }
        }
    }

    /// Whether the plant is in its safe state now.
    pub fn safe_state(&self) -> bool {
        self.safe
    }

    /// When the plant last entered its safe state after having been controlled.
    pub fn safe_since_us(&self) -> Option<u64> {
        self.safe_since_us
    }

    /// The controller's last status.
    pub fn report(&self) -> &ControllerReport {
        &self.report
    }

    /// Receive counters of ECU → PLANT frames.
    pub fn link_counters(&self) -> ErrorCounters {
        self.supervisor.totals()
    }

    /// When the newest EcuFast arrived, µs.
    pub fn last_command_us(&self) -> Option<u64> {
        self.last_fast_us
    }

    /// `Err(controller's major version)` if the heartbeat carries another message set's major
    /// version than ours (Ok until heard).
    pub fn message_set(&self) -> Result<(), u8> {
        if self.version_ok { Ok(()) } else { Err(self.peer_major) }
    }

    /// Plant values the way out refused (NaN) or had to clamp into their signal's DBC range.
    pub fn encode_saturated(&self) -> u64 {
        self.encode_saturated
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

    use super::*;
    use dbc::messages::PlantStatus;

    /// The PlantSafeState flag of the PlantStatus frame published at `now_us`.
    fn published_safe_flag(a: &mut PlantAdapter, now_us: u64) -> bool {
        let mut out = Vec::new();
        a.outbound(now_us, &Sensors::default(), &Pedals::default(), 0.0, RunState::Running, &mut out);
        let f = out.iter().find(|f| f.id() == PlantStatus::ID).unwrap();
        PlantStatus::from_bytes(f.data()).unwrap().plant_safe_state()
    }

    fn commands(a: &mut PlantAdapter, now_us: u64, counter: u8) {
        let mut m = EcuFast::new();
        m.protect(counter);
        a.inbound(now_us, &Frame::from_message(&m));
        let mut m = EcuBrake::new();
        m.protect(counter);
        a.inbound(now_us, &Frame::from_message(&m));
        let mut m = EcuStatus::new();
        m.protect(counter);
        a.inbound(now_us, &Frame::from_message(&m));
    }

    #[test]
    fn step_zeros_plant_status_says_safe_state_before_any_command() {
        // Regression (issue 29): the adapter publishes step 0's PlantStatus before the first
        // actuation, and it said 0 there, against the contract ("1 until the first valid
        // commands").
        let mut a = PlantAdapter::new(Mode::Lockstep);
        // PlantStatus's phase is 8 ms into its 100 ms cycle (GenMsgStartDelayTime).
        assert!(published_safe_flag(&mut a, 8_000));
        assert!(a.safe_state());
    }

    #[test]
    fn plant_status_tells_the_controller_when_the_plant_ignores_its_commands() {
        let p = PlantParams::default();
        let mut a = PlantAdapter::new(Mode::Lockstep);
        // Start-up: nothing heard, the plant brakes on its own.
        a.actuation(0, &Pedals::default(), &p);
        assert!(published_safe_flag(&mut a, 8_000));
        // Valid commands: the plant obeys them.
        let mut c = 0;
        for t in 0..3 {
            commands(&mut a, t * 1000, c);
            c = dbc::e2e::next_counter(c);
        }
        a.actuation(3000, &Pedals::default(), &p);
        assert!(!a.safe_state());
        assert!(!published_safe_flag(&mut a, 108_000));
        // Silence past every timeout: the safe state, and the flag says so.
        a.actuation(1_000_000, &Pedals::default(), &p);
        assert!(a.safe_state());
        assert!(published_safe_flag(&mut a, 1_008_000));
    }
}
