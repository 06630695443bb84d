//! The plant's adapter: the one place that knows both plant quantities and CAN signals.
//!
//! Outbound, it turns the plant's sensors, the driver's pedals and the run state into the DBC's
//! PLANT → ECU frames, each on its cycle time with its own alive counter and CRC. Inbound, it runs
//! the ECU → PLANT frames through a receive supervisor and maps the last valid commands onto an
//! [`Actuation`]. When the controller's commands are stale or invalid (the controller is silent,
//! killed, or its frames are corrupt), the plant falls back to its safe state: inverter off and the
//! friction brakes following the pedal on the ideal split, as a hydraulic backup would.

use dbc::codec::CodecError;
use dbc::messages::{
    self, EcuBrake, EcuFast, EcuFastMode, EcuStatus, PlantBattery, PlantBms, PlantChassis, PlantDriver, PlantFast,
    PlantStatus, PlantStatusPlantMode, PlantStatusRunState,
};
use firmware_link::frame::Frame;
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
    publish: Publishers,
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
    lockstep: bool,
    controlled: bool,
    last_fast_us: Option<u64>,
    version_ok: bool,
    peer_major: u8,
}

/// The plant's cyclic messages, each with its counter and its schedule from the DBC.
#[derive(Debug)]
struct Publishers {
    fast: Publisher,
    chassis: Publisher,
    driver: Publisher,
    battery: Publisher,
    bms: Publisher,
    status: Publisher,
}

impl Publishers {
    const fn new() -> Self {
        Self {
            fast: Publisher::of(&PlantFast::SPEC),
            chassis: Publisher::of(&PlantChassis::SPEC),
            driver: Publisher::of(&PlantDriver::SPEC),
            battery: Publisher::of(&PlantBattery::SPEC),
            bms: Publisher::of(&PlantBms::SPEC),
            status: Publisher::of(&PlantStatus::SPEC),
        }
    }
}

impl PlantAdapter {
    /// A new adapter; `lockstep` goes into PlantStatus.
    pub fn new(lockstep: bool) -> Self {
        let ecu: Vec<&'static dbc::spec::MessageSpec> =
            messages::MESSAGES.iter().copied().filter(|m| m.sender == "ECU").collect();
        let supervisor = Supervisor::new(&ecu, SupervisorConfig::default());
        Self {
            publish: Publishers::new(),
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
            lockstep,
            controlled: false,
            last_fast_us: None,
            version_ok: true,
            peer_major: messages::MESSAGE_SET_VERSION.0,
        }
    }

    fn saturate(&mut self, r: Result<(), CodecError>) {
        if r.is_err() {
            self.encode_saturated += 1;
        }
    }

    /// PLANT → ECU frames due at `now_us`, appended to `out` in id order.
    pub fn outbound(&mut self, now_us: u64, s: &Sensors, pedals: &Pedals, run: RunState, out: &mut Vec<Frame>) {
        // Each on its cycle's grid, not from the step that sent it (firmware_link::publish), in
        // id order.
        if self.publish.fast.due(now_us) {
            let mut m = PlantFast::new();
            let _ = m.set_hall_sector_raw(s.hall_sector.clamp(1, 6));
            let r = [
                m.set_motor_speed_rpm_saturating(s.motor_speed_rpm).map(|_| ()),
                m.set_armature_current_a_saturating(s.armature_current_a).map(|_| ()),
                m.set_dc_link_voltage_v_saturating(s.dc_link_voltage_v).map(|_| ()),
                m.set_back_emf_v_saturating(s.back_emf_v).map(|_| ()),
            ];
            r.into_iter().for_each(|r| self.saturate(r));
            out.push(self.publish.fast.frame(m));
        }
        if self.publish.chassis.due(now_us) {
            let mut m = PlantChassis::new();
            let r = [
                m.set_wheel_speed_front_radps_saturating(s.wheel_speed_front_radps).map(|_| ()),
                m.set_wheel_speed_rear_radps_saturating(s.wheel_speed_rear_radps).map(|_| ()),
                m.set_long_accel_mps2_saturating(s.long_accel_mps2).map(|_| ()),
            ];
            r.into_iter().for_each(|r| self.saturate(r));
            out.push(self.publish.chassis.frame(m));
        }
        if self.publish.driver.due(now_us) {
            let mut m = PlantDriver::new();
            let r = [
                m.set_brake_pedal_pct_saturating(pedals.brake_pct).map(|_| ()),
                m.set_accel_pedal_pct_saturating(pedals.accel_pct).map(|_| ()),
            ];
            r.into_iter().for_each(|r| self.saturate(r));
            out.push(self.publish.driver.frame(m));
        }
        if self.publish.battery.due(now_us) {
            let mut m = PlantBattery::new();
            let r = [
                m.set_soc_saturating(s.soc).map(|_| ()),
                m.set_pack_voltage_v_saturating(s.pack_voltage_v).map(|_| ()),
                m.set_pack_current_a_saturating(s.pack_current_a).map(|_| ()),
            ];
            r.into_iter().for_each(|r| self.saturate(r));
            out.push(self.publish.battery.frame(m));
        }
        if self.publish.bms.due(now_us) {
            let mut m = PlantBms::new();
            let r = [
                m.set_max_charge_current_a_saturating(s.max_charge_current_a).map(|_| ()),
                m.set_max_discharge_current_a_saturating(s.max_discharge_current_a).map(|_| ()),
                m.set_pack_temperature_degc_saturating(s.pack_temperature_degc).map(|_| ()),
            ];
            r.into_iter().for_each(|r| self.saturate(r));
            out.push(self.publish.bms.frame(m));
        }
        if self.publish.status.due(now_us) {
            let mut m = PlantStatus::new();
            m.set_plant_mode(if self.lockstep {
                PlantStatusPlantMode::Lockstep
            } else {
                PlantStatusPlantMode::Realtime
            });
            m.set_run_state(match run {
                RunState::Running => PlantStatusRunState::Running,
                RunState::Finished => PlantStatusRunState::Finished,
            });
            // The plant's own fallback is visible to the controller: while it is set the plant
            // ignores EcuFast and EcuBrake and brakes on friction alone.
            m.set_plant_safe_state(self.safe);
            let _ = m.set_msg_set_major_raw(messages::MESSAGE_SET_VERSION.0);
            let _ = m.set_msg_set_minor_raw(messages::MESSAGE_SET_VERSION.1);
            let r = m.set_sim_time_s_saturating(now_us as f64 * 1e-6).map(|_| ());
            self.saturate(r);
            out.push(self.publish.status.frame(m));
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

    /// Plant values outside the DBC ranges that were saturated on the way out.
    pub fn encode_saturated(&self) -> u64 {
        self.encode_saturated
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

    use super::*;

    /// The PlantSafeState flag of the PlantStatus frame published at `now_us`.
    fn published_safe_flag(a: &mut PlantAdapter, now_us: u64) -> bool {
        let mut out = Vec::new();
        a.outbound(now_us, &Sensors::default(), &Pedals::default(), RunState::Running, &mut out);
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
        let mut a = PlantAdapter::new(true);
        // PlantStatus's phase is 8 ms into its 100 ms cycle (GenMsgStartDelayTime).
        assert!(published_safe_flag(&mut a, 8_000));
        assert!(a.safe_state());
    }

    #[test]
    fn plant_status_tells_the_controller_when_the_plant_ignores_its_commands() {
        let p = PlantParams::default();
        let mut a = PlantAdapter::new(true);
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
