//! The controller as a CAN node, sans-IO: frames and time in, frames out.
//!
//! This is the ECU side's adapter, the one place that maps the controller's quantities onto the
//! DBC's signals, and the template for wrapping other firmware logic for vcan: decode PLANT → ECU
//! frames through the supervisor (a failed frame never updates the inputs), run the controller,
//! and encode ECU → PLANT frames on their cycle times with counter and CRC.
//!
//! Free-running ([`EcuNode::tick`], every 1 ms on the node's own clock): EcuFast every step,
//! EcuBrake every 10 ms, EcuStatus every 20 ms. Lockstep ([`EcuNode::on_frame`] returns the step of
//! a PlantStep tick, then [`EcuNode::lockstep_step`]): one controller step per plant step, the slow
//! frames on their step multiples, and EcuFast last, carrying the step's low byte as StepEcho.
//!
//! `no_std` and no allocation: this crate and what it links (the codec, the controller, the link
//! crate without its `std` feature) are the whole of what a controller board runs, so the host
//! build (`regen-ecu`, behind the `host` feature), the in-process node of the bench and a board's
//! firmware all wrap the same node.
#![no_std]
#![deny(missing_docs)]

use controller::{Controller, Health, Inputs, Mode, Outputs, Params, State, Strategy};
use dbc::e2e;
use dbc::messages::{
    self, EcuBrake, EcuFast, EcuFastMode, EcuStatus, EcuStatusControllerState, EcuStatusStrategy, PlantBattery,
    PlantBms, PlantChassis, PlantDriver, PlantFast, PlantStatus, PlantStep,
};

use dbc::spec::MessageSpec;
pub use firmware_link::frame::Frame;
use firmware_link::supervision::{ErrorCounters, SlotId, Supervisor, SupervisorConfig, Validity};

/// Control period of the node, µs (the EcuFast cycle time).
pub const STEP_US: u64 = EcuFast::CYCLE_TIME_MS as u64 * 1000;

/// Frames one step can produce (EcuBrake, EcuStatus, EcuFast).
pub type StepFrames = heapless_frames::Frames;

/// A tiny fixed-capacity frame list, so a step does not allocate.
pub mod heapless_frames {
    use firmware_link::frame::Frame;

    /// Up to four frames.
    #[derive(Clone, Copy, Debug, Default)]
    pub struct Frames {
        buf: [Option<Frame>; 4],
        len: usize,
    }

    impl Frames {
        /// Appends a frame (ignored past capacity, which the node never reaches).
        pub fn push(&mut self, f: Frame) {
            if self.len < self.buf.len() {
                self.buf[self.len] = Some(f);
                self.len += 1;
            }
        }

        /// The frames in send order.
        pub fn iter(&self) -> impl Iterator<Item = &Frame> {
            self.buf[..self.len].iter().flatten()
        }

        /// How many.
        pub fn len(&self) -> usize {
            self.len
        }

        /// None at all.
        pub fn is_empty(&self) -> bool {
            self.len == 0
        }
    }
}

fn health(v: Validity) -> Health {
    match v {
        Validity::Valid => Health::Ok,
        Validity::Invalid => Health::Invalid,
        Validity::NeverReceived | Validity::Timeout => Health::Stale,
    }
}

/// The ECU node.
#[derive(Clone, Debug)]
pub struct EcuNode {
    controller: Controller,
    supervisor: Supervisor,
    /// PlantFast, PlantChassis, PlantDriver, PlantBattery, PlantBms in the supervisor, looked up
    /// once: their validity is the controller's input health every step.
    health_slots: [Option<SlotId>; 5],
    inputs: Inputs,
    counters: [u8; 3],
    time_us: u64,
    steps: u64,
    version_mismatch: bool,
    last_outputs: Outputs,
    encode_errors: u64,
    next_step_us: u64,
    step_us: u64,
}

impl EcuNode {
    /// A node running `strategy` with the default calibration.
    pub fn new(strategy: Strategy) -> Self {
        Self::with_params(Params::default(), strategy, SupervisorConfig::default())
    }

    /// A node with a calibration and a supervisor configuration.
    pub fn with_params(params: Params, strategy: Strategy, cfg: SupervisorConfig) -> Self {
        // What the plant sends (its step tick aside), in a fixed table.
        let mut plant_msgs: [&'static MessageSpec; messages::MESSAGE_COUNT] =
            [&PlantFast::SPEC; messages::MESSAGE_COUNT];
        let mut n = 0;
        for (slot, m) in plant_msgs
            .iter_mut()
            .zip(messages::MESSAGES.iter().filter(|m| m.sender == "PLANT" && m.id != PlantStep::ID))
        {
            *slot = m;
            n += 1;
        }
        let supervisor = Supervisor::new(&plant_msgs[..n], cfg);
        let health_slots = [PlantFast::ID, PlantChassis::ID, PlantDriver::ID, PlantBattery::ID, PlantBms::ID]
            .map(|id| supervisor.slot_id(id));
        Self {
            controller: Controller::new(params, strategy),
            supervisor,
            health_slots,
            inputs: Inputs::default(),
            counters: [0; 3],
            time_us: 0,
            steps: 0,
            version_mismatch: false,
            last_outputs: Outputs::default(),
            encode_errors: 0,
            next_step_us: 0,
            step_us: STEP_US,
        }
    }

    /// Sets the control period (the plant's step below 1 kHz: 2, 4, 5, 8 or 10 ms). Every
    /// integrator, filter and rate of the controller runs on it, so a node that assumed 1 ms
    /// while the plant stepped 4 ms would see every deceleration four times too large (the bench
    /// found exactly that: friction released at 250 Hz). Frames keep their DBC cycle times in
    /// whole steps (EcuBrake every ⌊10 ms / step⌋ steps).
    pub fn with_step_us(mut self, step_us: u64) -> Self {
        self.step_us = step_us.max(1);
        self
    }

    /// The control period, µs.
    pub fn step_us(&self) -> u64 {
        self.step_us
    }

    /// Receive-supervision counters.
    pub fn link_counters(&self) -> ErrorCounters {
        self.supervisor.totals()
    }

    /// Outputs of the last step.
    pub fn last_outputs(&self) -> &Outputs {
        &self.last_outputs
    }

    /// Controller steps run.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Commands that did not fit the DBC ranges and were saturated (a controller bug if non-zero).
    pub fn encode_errors(&self) -> u64 {
        self.encode_errors
    }

    /// Takes one received frame. Returns `Some(step)` for a valid PlantStep tick (lockstep).
    pub fn on_frame(&mut self, now_us: u64, frame: &Frame) -> Option<u32> {
        let (id, data) = (frame.id(), frame.data());
        if id == PlantStep::ID {
            let m = PlantStep::from_bytes(data).ok()?;
            return matches!(m.check_e2e(), e2e::E2eCheck::Ok { .. }).then(|| m.step_raw());
        }
        if !self.supervisor.on_frame(now_us, id, data).usable() {
            return None;
        }
        let i = &mut self.inputs;
        match id {
            PlantFast::ID => {
                if let Ok(m) = PlantFast::from_bytes(data) {
                    i.motor_speed_rpm = m.motor_speed_rpm() as f32;
                    i.armature_current_a = m.armature_current_a() as f32;
                    i.dc_link_voltage_v = m.dc_link_voltage_v() as f32;
                    i.back_emf_v = m.back_emf_v() as f32;
                }
            }
            PlantChassis::ID => {
                if let Ok(m) = PlantChassis::from_bytes(data) {
                    i.wheel_speed_front_radps = m.wheel_speed_front_radps() as f32;
                    i.wheel_speed_rear_radps = m.wheel_speed_rear_radps() as f32;
                    i.long_accel_mps2 = m.long_accel_mps2() as f32;
                }
            }
            PlantDriver::ID => {
                if let Ok(m) = PlantDriver::from_bytes(data) {
                    i.brake_pedal_pct = m.brake_pedal_pct() as f32;
                    i.accel_pedal_pct = m.accel_pedal_pct() as f32;
                }
            }
            PlantBattery::ID => {
                if let Ok(m) = PlantBattery::from_bytes(data) {
                    i.soc = m.soc() as f32;
                    i.pack_voltage_v = m.pack_voltage_v() as f32;
                    i.pack_current_a = m.pack_current_a() as f32;
                }
            }
            PlantBms::ID => {
                if let Ok(m) = PlantBms::from_bytes(data) {
                    i.max_charge_current_a = m.max_charge_current_a() as f32;
                    i.max_discharge_current_a = m.max_discharge_current_a() as f32;
                    i.pack_temperature_degc = m.pack_temperature_degc() as f32;
                }
            }
            PlantStatus::ID => {
                if let Ok(m) = PlantStatus::from_bytes(data) {
                    // A minor version only adds signals in bits every older reader ignores
                    // (docs/board-contract.md), so only the major version must match.
                    self.version_mismatch = m.msg_set_major_raw() != messages::MESSAGE_SET_VERSION.0;
                }
            }
            _ => {}
        }
        None
    }

    fn run(&mut self, now_us: u64, dt_s: f32) -> Outputs {
        self.time_us = now_us;
        self.supervisor.poll(now_us);
        let [motor, chassis, driver, battery, bms] = self.health_slots.map(|i| health(self.supervisor.validity_at(i)));
        self.inputs.health = controller::InputHealth { motor, chassis, driver, battery, bms };
        let mut out = self.controller.step(&self.inputs, dt_s);
        if self.version_mismatch {
            out.fault_bits |= controller::fault::VERSION_MISMATCH;
        }
        self.steps += 1;
        self.last_outputs = out;
        out
    }

    fn next_counter(&mut self, k: usize) -> u8 {
        let c = self.counters[k];
        self.counters[k] = e2e::next_counter(c);
        c
    }

    fn fast_frame(&mut self, out: &Outputs, echo: u8) -> Frame {
        let mut m = EcuFast::new();
        m.set_mode(match out.mode {
            Mode::Off => EcuFastMode::Off,
            Mode::Drive => EcuFastMode::Drive,
            Mode::Regen => EcuFastMode::Regen,
        });
        let mut bad = 0;
        bad += u64::from(m.set_boost_duty_saturating(f64::from(out.boost_duty)).is_err());
        bad += u64::from(m.set_regen_current_cmd_a_saturating(f64::from(out.regen_current_cmd_a)).is_err());
        bad += u64::from(m.set_drive_torque_req_nm_saturating(f64::from(out.drive_torque_nm)).is_err());
        let _ = m.set_step_echo_raw(echo);
        let c = self.next_counter(0);
        m.protect(c);
        self.encode_errors += bad;
        Frame::from_message(&m)
    }

    fn brake_frame(&mut self, out: &Outputs) -> Frame {
        let mut m = EcuBrake::new();
        m.set_slip_ctrl_front(out.slip_control_front).set_slip_ctrl_rear(out.slip_control_rear);
        let mut bad = 0;
        bad += u64::from(m.set_friction_torque_front_nm_saturating(f64::from(out.friction_torque_front_nm)).is_err());
        bad += u64::from(m.set_friction_torque_rear_nm_saturating(f64::from(out.friction_torque_rear_nm)).is_err());
        let c = self.next_counter(1);
        m.protect(c);
        self.encode_errors += bad;
        Frame::from_message(&m)
    }

    fn status_frame(&mut self, out: &Outputs) -> Frame {
        let mut m = EcuStatus::new();
        m.set_controller_state(match out.state {
            State::Init => EcuStatusControllerState::Init,
            State::Standby => EcuStatusControllerState::Standby,
            State::Drive => EcuStatusControllerState::Drive,
            State::Regen => EcuStatusControllerState::Regen,
            State::Blended => EcuStatusControllerState::Blended,
            State::SafeState => EcuStatusControllerState::SafeState,
            State::Fault => EcuStatusControllerState::Fault,
        });
        m.set_strategy(match out.strategy {
            Strategy::Paper => EcuStatusStrategy::Paper,
            Strategy::FrictionOnly => EcuStatusStrategy::FrictionOnly,
            Strategy::ConstantCurrent => EcuStatusStrategy::ConstantCurrent,
            Strategy::LimitsOnly => EcuStatusStrategy::LimitsOnly,
        });
        let _ = m.set_fault_bits_raw(out.fault_bits);
        let _ = m.set_msg_set_major_raw(messages::MESSAGE_SET_VERSION.0);
        let mut bad = 0;
        bad += u64::from(m.set_fuzzy_ratio_saturating(f64::from(out.fuzzy_ratio)).is_err());
        bad += u64::from(m.set_regen_force_n_saturating(f64::from(out.regen_force_n)).is_err());
        let c = self.next_counter(2);
        m.protect(c);
        self.encode_errors += bad;
        Frame::from_message(&m)
    }

    fn emit(&mut self, out: &Outputs, step: u64, echo: u8, frames: &mut StepFrames) {
        let brake_every = u64::from(EcuBrake::CYCLE_TIME_MS) * 1000 / self.step_us;
        let status_every = u64::from(EcuStatus::CYCLE_TIME_MS) * 1000 / self.step_us;
        if step.is_multiple_of(brake_every.max(1)) {
            frames.push(self.brake_frame(out));
        }
        if step.is_multiple_of(status_every.max(1)) {
            frames.push(self.status_frame(out));
        }
        frames.push(self.fast_frame(out, echo));
    }

    /// A heartbeat before the first lockstep step: EcuStatus in its Init state, so that the
    /// plant knows the node is on the bus before it sends step 0 (the lockstep start-up
    /// handshake). Counts as the node's status frame (its counter advances).
    pub fn heartbeat(&mut self) -> Frame {
        let out = Outputs { strategy: self.controller.strategy(), ..Outputs::default() };
        self.status_frame(&out)
    }

    /// Free-running: one step at `now_us` on the node's own clock.
    pub fn tick(&mut self, now_us: u64) -> StepFrames {
        let step = self.steps;
        let out = self.run(now_us, self.step_us as f32 * 1e-6);
        let mut frames = StepFrames::default();
        self.emit(&out, step, 0, &mut frames);
        frames
    }

    /// The simulated time frames received now belong to in lockstep: those after tick k − 1 are
    /// step k's inputs. A lockstep node must stamp frames with this, not a wall clock, or its
    /// supervisor would compare two clocks.
    pub fn lockstep_clock_us(&self) -> u64 {
        self.next_step_us
    }

    /// Lockstep, one frame at a time — what every host of the node does (the in-process bus,
    /// SocketCAN, regen-ecu, a board): feeds the frame, and when it is a valid PlantStep runs that
    /// step and returns its frames to send. Frames before a tick are that step's inputs.
    pub fn receive(&mut self, frame: &Frame) -> Option<StepFrames> {
        let k = self.on_frame(self.lockstep_clock_us(), frame)?;
        Some(self.lockstep_step(k))
    }

    /// Lockstep: the controller's step `k` (simulated time k × the step), with EcuFast last.
    pub fn lockstep_step(&mut self, k: u32) -> StepFrames {
        self.next_step_us = (u64::from(k) + 1) * self.step_us;
        let out = self.run(u64::from(k) * self.step_us, self.step_us as f32 * 1e-6);
        let mut frames = StepFrames::default();
        self.emit(&out, u64::from(k), (k & 0xFF) as u8, &mut frames);
        frames
    }
}
